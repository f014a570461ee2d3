#include "core/obs_layout.h"

#include <cmath>
#include <stdexcept>

#include "core/schema.h"

namespace curricullm {

ObsLayout::ObsLayout(std::vector<ObsField> fields) : fields_(std::move(fields)) {
  for (size_t i = 0; i < fields_.size(); ++i) {
    const ObsField& f = fields_[i];
    if (!is_c_identifier(f.name))
      throw std::invalid_argument("observation: field name '" + f.name + "' is not a C identifier");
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
    throw std::out_of_range("observation has no field '" + std::string(name) +
                            "' (fields: " + names + ")");
  }
  return offsets_[i];
}

ObsLayout indexed_obs_layout(const std::string& env, int count,
                             const std::vector<IndexedObsField>& fields) {
  return ObsLayout(place_at_tags(env, "observation field", count, fields, &IndexedObsField::field,
                                 &ObsField::name));
}

void ObsRow::zero_nonfinite() {
  for (int i = 0; i < layout_.dim(); ++i)
    if (!std::isfinite(obs_[i])) obs_[i] = 0.0f;
}

}  // namespace curricullm
