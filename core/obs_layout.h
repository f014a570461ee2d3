// ObsLayout: the one declaration of an env's policy observation — named fields with widths, in
// order — and ObsRow, which writes one observation by field.
//
// Every env declares its observation once (like its Schema). obs_dim, the offsets HER relabels
// (EnvSpec::goal names its achieved and desired fields), the env's write_obs and every test that
// reads an observation derive from it by name or by the env's field enum, so no offset is ever
// written by hand.
//
// Invariants: field names are unique C identifiers; widths are >= 1; field i occupies
// [offset(i), offset(i) + width(i)) and the fields tile [0, dim()) in declaration order.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace curricullm {

struct ObsField {
  std::string name;  // C identifier, e.g. "desired_goal"
  int width = 1;
  std::string description;  // one line (what `curricullm envs` prints)
};

class ObsLayout {
 public:
  ObsLayout() = default;
  // Throws std::invalid_argument naming the field when an invariant is broken.
  explicit ObsLayout(std::vector<ObsField> fields);

  const std::vector<ObsField>& fields() const { return fields_; }
  int num_fields() const { return static_cast<int>(fields_.size()); }
  int dim() const { return dim_; }
  int offset(int field) const { return offsets_[field]; }
  int width(int field) const { return fields_[field].width; }
  // Index of the field called `name`, or -1.
  int find(std::string_view name) const;
  // Offset of the field called `name`; throws std::out_of_range naming it and the fields.
  int offset_of(std::string_view name) const;

 private:
  std::vector<ObsField> fields_;
  std::vector<int> offsets_;
  int dim_ = 0;
};

// An observation field tagged with the index env code uses for it (an enum value).
struct IndexedObsField {
  int index;
  ObsField field;
};
// The layout whose field i is the one tagged i (see indexed_schema): throws std::logic_error
// naming `env` unless the tags are exactly 0 .. count-1, each once.
ObsLayout indexed_obs_layout(const std::string& env, int count,
                             const std::vector<IndexedObsField>& fields);

// One observation row written field by field.
class ObsRow {
 public:
  ObsRow(const ObsLayout& layout, float* obs) : layout_(layout), obs_(obs) {}
  void set(int field, int component, float value) {
    obs_[layout_.offset(field) + component] = value;
  }
  void set(int field, float value) { set(field, 0, value); }
  void set(int field, const float* values) {
    float* out = obs_ + layout_.offset(field);
    for (int k = 0; k < layout_.width(field); ++k) out[k] = values[k];
  }
  // Replaces NaN/Inf entries by 0: a policy is never handed a non-finite input.
  void zero_nonfinite();

 private:
  const ObsLayout& layout_;
  float* obs_;
};

}  // namespace curricullm
