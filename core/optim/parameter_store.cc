#include "core/optim/parameter_store.h"

#include <algorithm>

#include "core/error.h"

namespace sg {
namespace {

std::string Where(const std::string& operation, const std::string& name) {
  return "ParameterStore::" + operation + " '" + name + "'";
}

std::string Shape(int64_t rows, int64_t cols) {
  return std::to_string(rows) + " x " + std::to_string(cols);
}

}  // namespace

int ParameterStore::AddFilled(const std::string& name, int rows, int cols, double fill) {
  return Add(
      name, rows, cols,
      std::vector<double>(rows >= 0 && cols >= 0 ? static_cast<size_t>(rows) * cols : 0, fill));
}

int ParameterStore::Add(const std::string& name, int rows, int cols,
                        const std::vector<double>& values) {
  if (name.empty()) throw Error("ParameterStore::Add", "empty tensor name");
  if (Has(name)) throw Error(Where("Add", name), "a tensor of that name exists already");
  if (rows < 0 || cols < 0) throw Error(Where("Add", name), "negative shape " + Shape(rows, cols));
  if (values.size() != static_cast<size_t>(rows) * cols)
    throw Error(Where("Add", name),
                std::to_string(values.size()) + " values for shape " + Shape(rows, cols));
  auto tensor = std::make_unique<Tensor>();
  tensor->name = name;
  tensor->rows = rows;
  tensor->cols = cols;
  tensor->values = values;
  tensors_.push_back(std::move(tensor));
  const int index = static_cast<int>(tensors_.size()) - 1;
  index_[name] = index;
  ++layout_version_;
  return index;
}

int ParameterStore::Index(const std::string& name) const {
  const auto it = index_.find(name);
  if (it == index_.end()) {
    std::string valid;
    for (const auto& t : tensors_) valid += (valid.empty() ? "" : ", ") + t->name;
    throw Error("ParameterStore", "unknown tensor '" + name +
                                      "' (tensors: " + (valid.empty() ? "none" : valid) + ")");
  }
  return it->second;
}

TensorView ParameterStore::Get(int index) const {
  if (index < 0 || index >= NumTensors())
    throw Error("ParameterStore", "tensor index " + std::to_string(index) + " out of range [0, " +
                                      std::to_string(NumTensors()) + ")");
  Tensor& t = *tensors_[index];
  return {t.values.data(), t.rows, t.cols};
}

const std::string& ParameterStore::Name(int index) const {
  Get(index);  // range check
  return tensors_[index]->name;
}

std::vector<std::string> ParameterStore::Names() const {
  std::vector<std::string> names;
  for (const auto& t : tensors_) names.push_back(t->name);
  return names;
}

int64_t ParameterStore::TotalSize() const {
  int64_t total = 0;
  for (const auto& t : tensors_) total += static_cast<int64_t>(t->values.size());
  return total;
}

ParameterStore::Tensor& ParameterStore::At(const std::string& name) {
  return *tensors_[Index(name)];  // Index throws for unknown names, listing the tensors
}

void ParameterStore::KeepRows(const std::string& name, const std::vector<int>& kept) {
  Tensor& t = At(name);
  std::vector<char> seen(t.rows, 0);
  for (const int row : kept) {
    if (row < 0 || row >= t.rows)
      throw Error(Where("KeepRows", name), "row " + std::to_string(row) + " out of range [0, " +
                                               std::to_string(t.rows) + ")");
    if (seen[row]) throw Error(Where("KeepRows", name), "row " + std::to_string(row) + " repeated");
    seen[row] = 1;
  }
  const auto gather = [&kept](const std::vector<double>& from, int cols) {
    std::vector<double> to(kept.size() * static_cast<size_t>(cols));
    for (size_t i = 0; i < kept.size(); ++i)
      std::copy_n(from.begin() + static_cast<int64_t>(kept[i]) * cols, cols,
                  to.begin() + static_cast<int64_t>(i) * cols);
    return to;
  };
  t.values = gather(t.values, t.cols);
  for (auto& [key, companion] : t.companions)
    companion.values = gather(companion.values, companion.cols);
  t.rows = static_cast<int>(kept.size());
  ++layout_version_;
}

void ParameterStore::AppendRows(const std::string& name, const double* values, int n) {
  Tensor& t = At(name);
  if (n < 0) throw Error(Where("AppendRows", name), "negative row count " + std::to_string(n));
  if (n > 0 && values == nullptr && t.cols > 0)
    throw Error(Where("AppendRows", name), "no values for " + std::to_string(n) + " rows");
  // Fresh vectors (not insert) so that every append moves the storage, as the header promises.
  std::vector<double> grown(t.values.size() + static_cast<size_t>(n) * t.cols);
  std::copy(t.values.begin(), t.values.end(), grown.begin());
  if (n > 0 && t.cols > 0)
    std::copy_n(values, static_cast<size_t>(n) * t.cols, grown.begin() + t.values.size());
  t.values = std::move(grown);
  for (auto& [key, companion] : t.companions) {
    std::vector<double> zeros(companion.values.size() + static_cast<size_t>(n) * companion.cols);
    std::copy(companion.values.begin(), companion.values.end(), zeros.begin());
    companion.values = std::move(zeros);
  }
  t.rows += n;
  ++layout_version_;
}

void ParameterStore::AppendRows(const std::string& name, const std::vector<double>& values) {
  const int cols = At(name).cols;
  if (cols == 0 ? !values.empty() : values.size() % cols != 0)
    throw Error(Where("AppendRows", name), std::to_string(values.size()) +
                                               " values are not whole rows of " +
                                               std::to_string(cols) + " columns");
  AppendRows(name, values.data(), cols == 0 ? 0 : static_cast<int>(values.size() / cols));
}

double* ParameterStore::Companion(int index, const std::string& key, int cols) {
  Get(index);  // range check
  Tensor& t = *tensors_[index];
  if (cols < 0) cols = t.cols;
  auto it = t.companions.find(key);
  if (it == t.companions.end()) {
    CompanionArray& c = t.companions[key];
    c.cols = cols;
    c.values.assign(static_cast<size_t>(t.rows) * cols, 0.0);
    return c.values.data();
  }
  if (it->second.cols != cols)
    throw Error(Where("Companion", t.name), "companion '" + key + "' has " +
                                                std::to_string(it->second.cols) + " columns, not " +
                                                std::to_string(cols));
  return it->second.values.data();
}

const double* ParameterStore::FindCompanion(int index, const std::string& key) const {
  Get(index);
  const Tensor& t = *tensors_[index];
  const auto it = t.companions.find(key);
  return it == t.companions.end() ? nullptr : it->second.values.data();
}

std::vector<std::pair<std::string, int>> ParameterStore::Companions(int index) const {
  Get(index);
  std::vector<std::pair<std::string, int>> keys;
  for (const auto& [key, c] : tensors_[index]->companions) keys.emplace_back(key, c.cols);
  return keys;
}

}  // namespace sg
