#include "core/obs_layout.h"

#include <cmath>
#include <stdexcept>

namespace curricullm {

namespace {

bool is_identifier(const std::string& s) {
  if (s.empty()) return false;
  auto alpha = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; };
  if (!alpha(s[0])) return false;
  for (char c : s)
    if (!alpha(c) && !(c >= '0' && c <= '9')) return false;
  return true;
}

}  // namespace

ObsLayout::ObsLayout(std::vector<ObsField> fields) : fields_(std::move(fields)) {
  for (size_t i = 0; i < fields_.size(); ++i) {
    const ObsField& f = fields_[i];
    if (!is_identifier(f.name))
      throw std::invalid_argument("observation: field name '" + f.name +
                                  "' is not a C identifier");
    if (f.width < 1)
      throw std::invalid_argument("observation: field '" + f.name + "' has width " +
                                  std::to_string(f.width) + " (must be >= 1)");
    for (size_t j = 0; j < i; ++j)
      if (fields_[j].name == f.name)
        throw std::invalid_argument("observation: field '" + f.name + "' is declared twice");
    offsets_.push_back(dim_);
    dim_ += f.width;
  }
}

int ObsLayout::find(std::string_view name) const {
  for (size_t i = 0; i < fields_.size(); ++i)
    if (fields_[i].name == name) return static_cast<int>(i);
  return -1;
}

int ObsLayout::offset_of(std::string_view name) const {
  int i = find(name);
  if (i < 0) {
    std::string names;
    for (const ObsField& f : fields_) names += (names.empty() ? "" : ", ") + f.name;
    throw std::out_of_range("observation has no field '" + std::string(name) + "' (fields: " +
                            names + ")");
  }
  return offsets_[i];
}

ObsLayout indexed_obs_layout(const std::string& env, int count,
                             const std::vector<IndexedObsField>& fields) {
  const int n = static_cast<int>(fields.size());
  if (n != count)
    throw std::logic_error(env + ": " + std::to_string(n) + " observation fields for " +
                           std::to_string(count) + " indices");
  std::vector<ObsField> ordered(fields.size());
  std::vector<bool> seen(fields.size(), false);
  for (const IndexedObsField& f : fields) {
    if (f.index < 0 || f.index >= n || seen[f.index])
      throw std::logic_error(env + ": observation field '" + f.field.name + "' has index " +
                             std::to_string(f.index) + " (indices must be 0.." +
                             std::to_string(n - 1) + ", each once)");
    seen[f.index] = true;
    ordered[f.index] = f.field;
  }
  return ObsLayout(std::move(ordered));
}

void ObsRow::zero_nonfinite() {
  for (int i = 0; i < layout_.dim(); ++i)
    if (!std::isfinite(obs_[i])) obs_[i] = 0.0f;
}

}  // namespace curricullm
