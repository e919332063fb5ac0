// Plugin registries: name -> factory, filled by explicit calls from one place per kind
// (losses/plugins/loss_registry.cc, clustering/clustering_registry.cc, ...), never by static
// initialisers, so the whole list of a kind is in one file.
#pragma once

#include <algorithm>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/closest_name.h"
#include "core/error.h"

namespace sg {

template <typename Factory>
class Registry {
 public:
  struct Entry {
    std::string name;
    std::string description;  // one line, shown by `supergseg plugins`
    Factory factory;
  };

  explicit Registry(std::string kind) : kind_(std::move(kind)) {}

  const std::string& kind() const { return kind_; }
  const std::vector<Entry>& entries() const { return entries_; }

  void Add(const std::string& name, const std::string& description, Factory factory) {
    Insert(Entry{name, description, std::move(factory)});
  }

  bool Contains(const std::string& name) const { return Find(name) != nullptr; }

  // The entry for `name`; `where` (a config key or option) is named in the error for an unknown
  // name, which lists the valid ones and suggests the nearest.
  const Entry& Get(const std::string& name, const std::string& where) const {
    if (const Entry* e = Find(name)) return *e;
    std::string reason = "unknown " + kind_ + " '" + name + "' (valid: " + NameList() + ")";
    if (const std::string best = ClosestName(name, Names()); !best.empty())
      reason += "; did you mean '" + best + "'?";
    throw Error(where, reason);
  }

  // The factory for `name` (Get's error for an unknown one).
  const Factory& Require(const std::string& name, const std::string& where) const {
    return Get(name, where).factory;
  }

  std::vector<std::string> Names() const {
    std::vector<std::string> names;
    for (const Entry& e : entries_) names.push_back(e.name);
    return names;
  }

  std::string NameList() const {
    std::string out;
    for (const Entry& e : entries_) out += (out.empty() ? "" : ", ") + e.name;
    return out;
  }

 private:
  const Entry* Find(const std::string& name) const {
    for (const Entry& e : entries_)
      if (e.name == name) return &e;
    return nullptr;
  }
  void Insert(Entry entry) {
    if (Find(entry.name)) throw Error(kind_ + " registry", "'" + entry.name + "' registered twice");
    entries_.push_back(std::move(entry));
  }

  std::string kind_;
  std::vector<Entry> entries_;
};

}  // namespace sg
