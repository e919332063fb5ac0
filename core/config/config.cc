#include "core/config/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <set>
#include <utility>

#include "core/closest_name.h"
#include "core/error.h"
#include "core/io/file.h"

namespace sg {
namespace {

bool IsList(ConfigType t) {
  return t == ConfigType::kIntList || t == ConfigType::kDoubleList || t == ConfigType::kStringList;
}

ConfigType ElementType(ConfigType t) {
  switch (t) {
    case ConfigType::kIntList:
      return ConfigType::kInt;
    case ConfigType::kDoubleList:
      return ConfigType::kDouble;
    case ConfigType::kStringList:
      return ConfigType::kString;
    default:
      return t;
  }
}

bool IsNumber(ConfigType t) {
  const ConfigType e = ElementType(t);
  return e == ConfigType::kInt || e == ConfigType::kDouble;
}

std::string TypeName(ConfigType t) {
  switch (t) {
    case ConfigType::kBool:
      return "bool";
    case ConfigType::kInt:
      return "int";
    case ConfigType::kDouble:
      return "double";
    case ConfigType::kString:
      return "string";
    case ConfigType::kIntList:
      return "list of int";
    case ConfigType::kDoubleList:
      return "list of double";
    case ConfigType::kStringList:
      return "list of string";
  }
  return "?";
}

// Shortest text that reads back to the same double (std::to_chars guarantees the round trip).
std::string ShortestDouble(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

// Canonical double text: the shortest round-trip digits, in fixed notation for the magnitudes
// people write that way (0.0001, not 1e-04), and always with a '.', so that YAML 1.1 readers
// (PyYAML) also see a float: 1 -> "1.0", 1e-07 -> "1.0e-07".
std::string CanonicalDouble(double v) {
  std::string s;
  if (v == 0.0 || (std::fabs(v) >= 1e-5 && std::fabs(v) < 1e15)) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed);
    s.assign(buf, r.ptr);
  } else {
    s = ShortestDouble(v);
  }
  const size_t e = s.find('e');
  const std::string mantissa = s.substr(0, e);
  if (mantissa.find('.') == std::string::npos)
    s.insert(e == std::string::npos ? s.size() : e, ".0");
  return s;
}

std::string FormatBound(double v) {
  if (v <= -1e300) return "-inf";
  if (v >= 1e300) return "inf";
  if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<int64_t>(v));
  return ShortestDouble(v);
}

std::string RangeText(const ConfigKey& k) {
  return "[" + FormatBound(k.min) + ", " + FormatBound(k.max) + "]";
}

bool HasRange(const ConfigKey& k) { return k.min > -1e300 || k.max < 1e300; }

// Decimal integers only: YAML's 0x10, 0o17 and 1_000 forms are not accepted, nor is 1e3.
bool ParseInt(const std::string& s, int64_t* out) {
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') ++b;
  if (b == e || (*b == '-' && b != s.data())) return false;
  const auto r = std::from_chars(b, e, *out);
  return r.ec == std::errc() && r.ptr == e;
}

// Decimal floating text (no hex, no YAML .inf/.nan); *finite is false for inf, nan or overflow.
bool ParseDouble(const std::string& s, double* out, bool* finite) {
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') ++b;
  if (b == e || (*b == '-' && b != s.data())) return false;
  const std::string lower = [&] {
    std::string l(b, e);
    for (char& c : l) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return l;
  }();
  for (const char* word :
       {"inf", "-inf", ".inf", "-.inf", "infinity", "-infinity", "nan", ".nan"}) {
    if (lower == word) {
      *finite = false;
      return true;
    }
  }
  for (const char* p = b; p != e; ++p) {
    if (!std::isdigit(static_cast<unsigned char>(*p)) && *p != '.' && *p != 'e' && *p != 'E' &&
        *p != '-' && *p != '+') {
      return false;
    }
  }
  const auto r = std::from_chars(b, e, *out);
  if (r.ptr != e) return false;
  if (r.ec == std::errc::result_out_of_range) {
    *finite = false;
    return true;
  }
  if (r.ec != std::errc()) return false;
  *finite = std::isfinite(*out);
  return true;
}

bool IsYamlSpecialWord(const std::string& s) {
  std::string l = s;
  for (char& c : l) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  static const std::set<std::string> kWords = {"true", "false", "yes", "no",   "on",
                                               "off",  "y",     "n",   "null", "~"};
  return kWords.count(l) > 0;
}

// Plain when the text cannot be mistaken for anything but a string by any YAML reader, otherwise
// double-quoted with the emitter's escaping.
std::string QuoteString(const std::string& s) {
  bool plain = !s.empty() && !IsYamlSpecialWord(s) &&
               (std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_' || s[0] == '/');
  for (char c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '.' && c != '-' &&
        c != '/') {
      plain = false;
    }
  }
  if (plain) return s;
  YAML::Emitter out;
  out << YAML::DoubleQuoted << s;
  return out.c_str();
}

// How a node reads in an error message.
std::string Describe(const YAML::Node& n) {
  if (n.IsMap()) return "a map";
  if (n.IsSequence()) return "a list";
  if (n.IsNull()) return "an empty value";
  if (n.Tag() == "!") return "the quoted string \"" + n.Scalar() + "\"";
  return "'" + n.Scalar() + "'";
}

[[noreturn]] void WrongType(const std::string& name, ConfigType t, const YAML::Node& n,
                            const std::string& where) {
  throw Error(where, name + ": expected " + TypeName(t) + ", got " + Describe(n));
}

void CheckRange(const ConfigKey& k, const std::string& name, double v, const std::string& text,
                const std::string& where) {
  if (v < k.min || v > k.max) {
    throw Error(where, name + ": " + text + " is out of range " + RangeText(k));
  }
}

// Validates one scalar of type `t` (a key's type, or a list's element type) and returns its
// canonical YAML text. `name` is the key, with "[i]" for list elements.
std::string CanonicalScalar(const ConfigKey& k, ConfigType t, const YAML::Node& n,
                            const std::string& name, const std::string& where) {
  if (n.IsMap() || n.IsSequence() || !n.IsDefined()) WrongType(name, t, n, where);
  if (n.IsNull()) {
    if (t != ConfigType::kString) WrongType(name, t, n, where);
  }
  const std::string s = n.IsNull() ? std::string() : n.Scalar();
  // A quoted scalar is a string in YAML; numbers and bools must be written plain.
  const bool quoted = n.Tag() == "!";
  switch (t) {
    case ConfigType::kBool: {
      std::string l = s;
      for (char& c : l) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (!quoted && (l == "true" || l == "yes" || l == "on")) return "true";
      if (!quoted && (l == "false" || l == "no" || l == "off")) return "false";
      WrongType(name, t, n, where);
    }
    case ConfigType::kInt: {
      int64_t v = 0;
      if (quoted || !ParseInt(s, &v)) WrongType(name, t, n, where);
      CheckRange(k, name, static_cast<double>(v), s, where);
      return std::to_string(v);
    }
    case ConfigType::kDouble: {
      double v = 0.0;
      bool finite = true;
      if (quoted || !ParseDouble(s, &v, &finite)) WrongType(name, t, n, where);
      if (!finite) throw Error(where, name + ": '" + s + "' is not a finite number");
      CheckRange(k, name, v, s, where);
      return CanonicalDouble(v);
    }
    case ConfigType::kString: {
      if (!k.choices.empty() &&
          std::find(k.choices.begin(), k.choices.end(), s) == k.choices.end()) {
        std::string list;
        for (const std::string& c : k.choices) list += (list.empty() ? "" : ", ") + c;
        throw Error(where, name + ": '" + s + "' is not one of: " + list);
      }
      return QuoteString(s);
    }
    default:
      break;
  }
  WrongType(name, t, n, where);
}

// Validates a value node against its key and returns the canonical YAML text (scalar or flow list).
std::string Canonicalize(const ConfigKey& k, const YAML::Node& n, const std::string& where) {
  if (!IsList(k.type)) return CanonicalScalar(k, k.type, n, k.key, where);
  if (n.IsNull()) {
    throw Error(where, k.key + ": expected " + TypeName(k.type) +
                           ", got an empty value (write [] for an empty list)");
  }
  if (!n.IsSequence()) WrongType(k.key, k.type, n, where);
  if (k.list_size > 0 && static_cast<int>(n.size()) != k.list_size) {
    throw Error(where, k.key + ": expected " + std::to_string(k.list_size) + " elements, got " +
                           std::to_string(n.size()));
  }
  const ConfigType et = ElementType(k.type);
  std::string out = "[";
  for (size_t i = 0; i < n.size(); ++i) {
    const std::string name = k.key + "[" + std::to_string(i) + "]";
    if (n[i].IsNull()) WrongType(name, et, n[i], where);
    out += (i ? ", " : "") + CanonicalScalar(k, et, n[i], name, where);
  }
  return out + "]";
}

YAML::Node LoadValue(const std::string& key, const std::string& text, const std::string& where) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(where, key + ": invalid YAML value '" + text + "': " + e.msg);
  }
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

// The names one level below a section, in schema order.
std::vector<std::string> ChildrenOf(const ConfigSchema& schema, const std::string& section) {
  std::vector<std::string> out;
  const std::string prefix = section.empty() ? "" : section + ".";
  for (const ConfigKey& k : schema.keys()) {
    if (k.key.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rest = k.key.substr(prefix.size());
    const std::string child = rest.substr(0, rest.find('.'));
    if (std::find(out.begin(), out.end(), child) == out.end()) out.push_back(child);
  }
  return out;
}

// The reason for an unknown dotted key: the valid names of the nearest enclosing section, and the
// closest schema key when it is a likely typo or a key put in the wrong section.
std::string UnknownKeyReason(const ConfigSchema& schema, const std::string& key) {
  std::string section = key;
  do {
    const size_t dot = section.rfind('.');
    section = dot == std::string::npos ? "" : section.substr(0, dot);
  } while (!section.empty() && !schema.IsSection(section));

  std::string reason;
  if (section.empty()) {
    const std::string first = key.substr(0, key.find('.'));
    reason = first == key ? "unknown config section '" + key + "'"
                          : "unknown config section '" + first + "' in key '" + key + "'";
    reason += " (valid sections: " + Join(ChildrenOf(schema, "")) + ")";
  } else {
    reason = "unknown config key '" + key + "' (valid in " + section + ": " +
             Join(ChildrenOf(schema, section)) + ")";
  }
  std::vector<std::string> keys;
  for (const ConfigKey& k : schema.keys()) keys.push_back(k.key);
  if (const std::string best = ClosestName(key, keys); !best.empty())
    reason += "; did you mean '" + best + "'?";
  return reason;
}

std::string WhereAt(const std::string& where, const YAML::Mark& mark) {
  if (mark.is_null() || mark.line < 0) return where;
  return where + ":" + std::to_string(mark.line + 1);
}

// Walks a nested map under `prefix`, validating every leaf into `out` (dotted key -> canonical).
void ReadSection(const ConfigSchema& schema, const YAML::Node& map, const std::string& prefix,
                 const std::string& where, std::set<std::string>* seen,
                 std::vector<std::pair<std::string, std::string>>* out) {
  for (const auto& item : map) {
    const std::string at = WhereAt(where, item.first.Mark());
    if (!item.first.IsScalar() || item.first.Scalar().empty()) {
      throw Error(at, "config keys must be non-empty names" +
                          (prefix.empty() ? std::string() : " (in section " + prefix + ")"));
    }
    const std::string name = item.first.Scalar();
    const std::string full = prefix.empty() ? name : prefix + "." + name;
    if (!seen->insert(full).second) throw Error(at, "config key '" + full + "' is given twice");
    if (const ConfigKey* k = schema.Find(full)) {
      out->emplace_back(full, Canonicalize(*k, item.second, at));
    } else if (schema.IsSection(full)) {
      if (item.second.IsNull()) continue;  // an empty section leaves its defaults
      if (!item.second.IsMap()) {
        throw Error(at, "'" + full + "' is a section and must be a map of its keys (" +
                            Join(ChildrenOf(schema, full)) + "), got " + Describe(item.second));
      }
      ReadSection(schema, item.second, full, where, seen, out);
    } else {
      throw Error(at, UnknownKeyReason(schema, full));
    }
  }
}

bool ValidName(const std::string& key) {
  if (key.empty() || key.front() == '.' || key.back() == '.') return false;
  for (size_t i = 0; i < key.size(); ++i) {
    const char c = key[i];
    if (c == '.' ? key[i - 1] == '.' : !(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) {
      return false;
    }
  }
  return true;
}

// A tree of sections in order of first appearance, for nested emission.
struct YamlTree {
  std::string name;
  const ConfigKey* key = nullptr;
  std::vector<YamlTree> children;
};

void EmitTree(const YamlTree& node, const std::map<std::string, std::string>& values, int depth,
              std::string* out) {
  const std::string indent(2 * depth, ' ');
  for (const YamlTree& child : node.children) {
    if (depth == 0 && !out->empty()) *out += "\n";
    if (child.key) {
      std::string doc = child.key->doc;
      std::replace(doc.begin(), doc.end(), '\n', ' ');
      if (!child.key->choices.empty()) doc += " (one of: " + Join(child.key->choices) + ")";
      if (IsNumber(child.key->type) && HasRange(*child.key)) doc += " " + RangeText(*child.key);
      if (!doc.empty()) *out += indent + "# " + doc + "\n";
      *out += indent + child.name + ": " + values.at(child.key->key) + "\n";
    } else {
      *out += indent + child.name + ":\n";
      EmitTree(child, values, depth + 1, out);
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// ConfigSchema

void ConfigSchema::Add(ConfigKey key) {
  const std::string where = "config schema";
  if (!ValidName(key.key)) {
    throw Error(where, "invalid key name '" + key.key + "' (dotted names of [A-Za-z0-9_])");
  }
  if (Find(key.key)) throw Error(where, "duplicate key '" + key.key + "'");
  if (IsSection(key.key)) throw Error(where, "key '" + key.key + "' is already a section");
  for (const ConfigKey& k : keys_) {
    if (key.key.compare(0, k.key.size() + 1, k.key + ".") == 0) {
      throw Error(where, "key '" + key.key + "' lies under the key '" + k.key + "'");
    }
  }
  if (key.min > key.max) throw Error(where, key.key + ": min > max");
  if (!key.choices.empty() && ElementType(key.type) != ConfigType::kString) {
    throw Error(where, key.key + ": choices given for a " + TypeName(key.type));
  }
  if (key.list_size != 0 && !IsList(key.type)) {
    throw Error(where, key.key + ": list_size given for a " + TypeName(key.type));
  }
  // The default must pass the key's own checks; it is kept in canonical form.
  key.default_value = Canonicalize(key, LoadValue(key.key, key.default_value, where),
                                   where + " (default of " + key.key + ")");
  keys_.push_back(std::move(key));
}

const ConfigKey* ConfigSchema::Find(const std::string& key) const {
  for (const ConfigKey& k : keys_) {
    if (k.key == key) return &k;
  }
  return nullptr;
}

std::vector<std::string> ConfigSchema::KeysUnder(const std::string& prefix) const {
  std::vector<std::string> out;
  const std::string p = prefix.empty() ? "" : prefix + ".";
  for (const ConfigKey& k : keys_) {
    if (k.key.compare(0, p.size(), p) == 0) out.push_back(k.key);
  }
  return out;
}

bool ConfigSchema::IsSection(const std::string& prefix) const {
  if (prefix.empty()) return !keys_.empty();
  const std::string p = prefix + ".";
  for (const ConfigKey& k : keys_) {
    if (k.key.compare(0, p.size(), p) == 0) return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Config

Config::Config(const ConfigSchema& schema) : schema_(&schema) {
  for (const ConfigKey& k : schema.keys()) values_[k.key] = k.default_value;
}

Config Config::FromFile(const std::filesystem::path& path, const ConfigSchema& schema) {
  return FromYamlText(ReadFileBytes(path), path.string(), schema);
}

Config Config::FromYamlText(const std::string& text, const std::string& where,
                            const ConfigSchema& schema) {
  Config config(schema);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(WhereAt(where, e.mark), "invalid YAML: " + e.msg);
  }
  if (root.IsNull()) return config;  // empty or comments only: all defaults
  if (!root.IsMap()) {
    throw Error(where, "a config must be a map of sections (" + Join(ChildrenOf(schema, "")) +
                           "), got " + Describe(root));
  }
  std::set<std::string> seen;
  std::vector<std::pair<std::string, std::string>> values;
  ReadSection(schema, root, "", where, &seen, &values);
  for (auto& [key, value] : values) config.values_[key] = std::move(value);
  return config;
}

void Config::Set(const std::string& key, const std::string& yaml_value, const std::string& where) {
  const ConfigKey* k = schema_->Find(key);
  if (!k) {
    if (!key.empty() && schema_->IsSection(key)) {
      throw Error(where, "'" + key + "' is a section, not a key (its keys: " +
                             Join(ChildrenOf(*schema_, key)) + ")");
    }
    throw Error(where, UnknownKeyReason(*schema_, key));
  }
  values_[key] = Canonicalize(*k, LoadValue(key, yaml_value, where), where);
}

void Config::ApplyOverrides(const std::vector<std::string>& assignments) {
  const auto trim = [](const std::string& s) {
    const size_t b = s.find_first_not_of(" \t");
    const size_t e = s.find_last_not_of(" \t");
    return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
  };
  for (const std::string& a : assignments) {
    const size_t eq = a.find('=');
    if (eq == std::string::npos) {
      throw Error("--set", "'" + a + "' is not an assignment (expected key=value)");
    }
    const std::string key = trim(a.substr(0, eq));
    if (key.empty()) throw Error("--set", "'" + a + "' has an empty key (expected key=value)");
    Set(key, a.substr(eq + 1), "--set");
  }
}

const ConfigKey& Config::KeyOrThrow(const std::string& key, ConfigType wanted) const {
  const ConfigKey* k = schema_->Find(key);
  if (!k) throw Error("config", UnknownKeyReason(*schema_, key));
  const bool widened = (wanted == ConfigType::kDouble && k->type == ConfigType::kInt) ||
                       (wanted == ConfigType::kDoubleList && k->type == ConfigType::kIntList);
  if (k->type != wanted && !widened) {
    throw Error("config", key + " is a " + TypeName(k->type) + ", read as " + TypeName(wanted));
  }
  return *k;
}

bool Config::GetBool(const std::string& key) const {
  KeyOrThrow(key, ConfigType::kBool);
  return values_.at(key) == "true";
}

int64_t Config::GetInt(const std::string& key) const {
  KeyOrThrow(key, ConfigType::kInt);
  int64_t v = 0;
  ParseInt(values_.at(key), &v);
  return v;
}

double Config::GetDouble(const std::string& key) const {
  KeyOrThrow(key, ConfigType::kDouble);
  double v = 0.0;
  bool finite = true;
  ParseDouble(values_.at(key), &v, &finite);
  return v;
}

std::string Config::GetString(const std::string& key) const {
  KeyOrThrow(key, ConfigType::kString);
  const std::string& text = values_.at(key);
  if (text.empty() || text[0] != '"') return text;  // plain canonical form
  return YAML::Load(text).as<std::string>();
}

std::vector<int64_t> Config::GetIntList(const std::string& key) const {
  KeyOrThrow(key, ConfigType::kIntList);
  std::vector<int64_t> out;
  for (const YAML::Node& n : YAML::Load(values_.at(key))) {
    int64_t v = 0;
    ParseInt(n.Scalar(), &v);
    out.push_back(v);
  }
  return out;
}

std::vector<double> Config::GetDoubleList(const std::string& key) const {
  KeyOrThrow(key, ConfigType::kDoubleList);
  std::vector<double> out;
  for (const YAML::Node& n : YAML::Load(values_.at(key))) {
    double v = 0.0;
    bool finite = true;
    ParseDouble(n.Scalar(), &v, &finite);
    out.push_back(v);
  }
  return out;
}

std::vector<std::string> Config::GetStringList(const std::string& key) const {
  KeyOrThrow(key, ConfigType::kStringList);
  std::vector<std::string> out;
  for (const YAML::Node& n : YAML::Load(values_.at(key))) out.push_back(n.Scalar());
  return out;
}

const std::string& Config::GetYaml(const std::string& key) const {
  const ConfigKey* k = schema_->Find(key);
  if (!k) throw Error("config", UnknownKeyReason(*schema_, key));
  return values_.at(key);
}

bool Config::operator==(const Config& other) const { return values_ == other.values_; }

std::string Config::ToYaml() const {
  YamlTree root;
  for (const ConfigKey& k : schema_->keys()) {
    YamlTree* node = &root;
    size_t begin = 0;
    while (true) {
      const size_t dot = k.key.find('.', begin);
      const std::string part = k.key.substr(begin, dot == std::string::npos ? dot : dot - begin);
      auto it = std::find_if(node->children.begin(), node->children.end(),
                             [&](const YamlTree& c) { return c.name == part; });
      if (it == node->children.end()) {
        node->children.push_back(YamlTree{part, nullptr, {}});
        it = node->children.end() - 1;
      }
      node = &*it;
      if (dot == std::string::npos) break;
      begin = dot + 1;
    }
    node->key = &k;
  }
  std::string out;
  EmitTree(root, values_, 0, &out);
  return "# SuperGSeg configuration: every key with its resolved value, in schema order.\n\n" + out;
}

void Config::Save(const std::filesystem::path& path) const { WriteFileAtomic(path, ToYaml()); }

}  // namespace sg
