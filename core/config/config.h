// Run configuration: YAML with a schema (type, range or choices, default, one-line doc per key),
// dotted keys ("stage1.lambda_ins"), `--set key=value` overrides, and the resolved config saved
// with every run. Unknown keys, wrong types and out-of-range values are errors naming the key and
// file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace sg {

enum class ConfigType { kBool, kInt, kDouble, kString, kIntList, kDoubleList, kStringList };

struct ConfigKey {
  std::string key;  // dotted, e.g. "stage2.num_superg"
  ConfigType type = ConfigType::kDouble;
  std::string default_value;  // YAML text, e.g. "1000", "[0.8, 0.2]", "learned"
  double min = -1e300;        // inclusive range for numbers (and every element of number lists)
  double max = 1e300;
  std::vector<std::string> choices;  // allowed strings (empty: any); for string lists, per element
  int list_size = 0;                 // exact element count of a list (0: any length)
  std::string doc;                   // one line: meaning and where the default comes from
};

class ConfigSchema {
 public:
  void Add(ConfigKey key);  // duplicate keys are an error
  const ConfigKey* Find(const std::string& key) const;
  const std::vector<ConfigKey>& keys() const { return keys_; }
  // The keys under a section prefix ("stage1"), or all keys for "".
  std::vector<std::string> KeysUnder(const std::string& prefix) const;
  // True when `prefix` names a section (some key lies under it); "" is the root section.
  bool IsSection(const std::string& prefix) const;

  // The project's schema with the paper's and peers' defaults (the one place they live).
  static const ConfigSchema& Default();

 private:
  std::vector<ConfigKey> keys_;
};

class Config {
 public:
  // Every key at its default.
  explicit Config(const ConfigSchema& schema = ConfigSchema::Default());

  // Defaults, then the values of a YAML file (nested maps, leaves are values of the schema's
  // types).
  static Config FromFile(const std::filesystem::path& path,
                         const ConfigSchema& schema = ConfigSchema::Default());
  static Config FromYamlText(const std::string& text, const std::string& where,
                             const ConfigSchema& schema = ConfigSchema::Default());

  // Sets one key from YAML text; `where` names the source (a file or "--set") in errors.
  void Set(const std::string& key, const std::string& yaml_value, const std::string& where);
  // Applies "key=value" overrides in order (the values of repeated --set options).
  void ApplyOverrides(const std::vector<std::string>& assignments);

  bool GetBool(const std::string& key) const;
  int64_t GetInt(const std::string& key) const;
  double GetDouble(const std::string& key) const;  // also accepts int keys
  std::string GetString(const std::string& key) const;
  std::vector<int64_t> GetIntList(const std::string& key) const;
  std::vector<double> GetDoubleList(const std::string& key) const;
  std::vector<std::string> GetStringList(const std::string& key) const;
  // The canonical YAML text of a key's value (e.g. for tables of ablation variants).
  const std::string& GetYaml(const std::string& key) const;

  // Same schema and the same value for every key.
  bool operator==(const Config& other) const;
  bool operator!=(const Config& other) const { return !(*this == other); }

  // Canonical YAML of every key (nested, schema order), re-readable by FromYamlText.
  std::string ToYaml() const;
  void Save(const std::filesystem::path& path) const;  // atomic

  const ConfigSchema& schema() const { return *schema_; }

 private:
  const ConfigKey& KeyOrThrow(const std::string& key, ConfigType wanted) const;
  const ConfigSchema* schema_;
  std::map<std::string, std::string> values_;  // key -> canonical YAML scalar or flow sequence
};

}  // namespace sg
