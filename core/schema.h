// Schema: the one declaration of an env's reward-visible variables.
//
// Every env declares each of its variables once (name, width, unit, normalisation scale, one-line
// description). That single list drives the struct-of-arrays column layout (a width-w variable is
// w float32 columns), the variable list in every LLM prompt, the generated `State` struct the
// reward JIT compiles against, the trajectory statistics table and the log column names.
// No second list of variable names may exist anywhere: derive it from here.
//
// Invariants: names are unique C identifiers; widths are in [1, 64]; scales are finite and > 0,
// and there is either one scale or one per component.
// Columns are numbered in declaration order; variable v occupies columns
// [first_column(v), first_column(v) + width(v)).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace curricullm {

struct Variable {
  std::string name;  // C identifier, e.g. "base_lin_vel"
  int width = 1;     // number of float32 columns
  std::string unit;  // unit of the raw (unnormalised) value, e.g. "m/s"
  // normalised value = raw * scale (what reward code sees); one entry for all components, or
  // one per component (e.g. command: xy x1.5, yaw rate x0.3)
  std::vector<float> scales = {1.0f};
  std::string description;  // one line, used verbatim in prompts

  float scale(int component) const {
    return scales.size() == 1 ? scales[0] : scales[static_cast<size_t>(component)];
  }
};

class Schema {
 public:
  Schema() = default;
  // Throws std::invalid_argument naming the offending variable when an invariant is broken.
  // `storage_scales` (rescaled_schema's views only): per variable, the scales the batch's columns
  // hold when reward code is shown other ones; an empty entry (or none) = the variable's scales.
  explicit Schema(std::vector<Variable> variables,
                  std::vector<std::vector<float>> storage_scales = {});

  const std::vector<Variable>& variables() const { return variables_; }
  int num_variables() const { return static_cast<int>(variables_.size()); }
  int num_columns() const { return num_columns_; }

  // Index of the variable called `name`, or -1.
  int find(std::string_view name) const;
  // First column of variable `index` (0 <= index < num_variables()).
  int first_column(int index) const { return first_columns_[index]; }
  // First column of the variable called `name`; throws std::out_of_range naming it if absent.
  int column_of(std::string_view name) const;
  // "command[2]" for a column inside a wide variable, "is_alive" for a width-1 variable.
  std::string column_name(int column) const;
  // Stable 64-bit hash of names, widths, scales and storage scales (part of JIT cache keys).
  uint64_t fingerprint() const;
  // The scales variable `v`'s columns hold: the env's own declaration, which a view keeps
  // (empty: its `scales`). Envs always store that way, so a view is converted on load and never
  // changes an env.
  const std::vector<float>& storage_scales(int v) const { return storage_scales_[v]; }
  // Inline: StateRow calls it for every value an env writes.
  float storage_scale(int v, int component) const {
    const std::vector<float>& stored = storage_scales_[v];
    if (stored.empty()) return variables_[v].scale(component);
    return stored.size() == 1 ? stored[0] : stored[static_cast<size_t>(component)];
  }
  // Column value x view_factor = the value reward code sees (1 unless a view rescales it).
  float view_factor(int v, int component) const;
  // view_factor of every column, in column order (all 1 unless the schema is a view).
  std::vector<float> view_factors() const;

 private:
  std::vector<Variable> variables_;
  std::vector<std::vector<float>> storage_scales_;  // one entry per variable
  std::vector<int> first_columns_;
  int num_columns_ = 0;
};

// Other normalisation scales for one variable (one entry, or one per component).
struct ScaleOverride {
  std::string variable;
  std::vector<float> scales;
};

// `stored` with the overrides' scales shown to reward code and the stored ones kept as its
// storage scales (columns are unchanged). Throws std::invalid_argument naming the variable when
// it is unknown, named twice, or its scales break the Variable invariants.
Schema rescaled_schema(const Schema& stored, const std::vector<ScaleOverride>& overrides);

// A schema variable tagged with the index env code uses for it (an enum value).
struct IndexedVariable {
  int index;
  Variable variable;
};

// The schema whose variable i is the one tagged i: an env's index enum then is the declaration
// order by construction, instead of a second list that must agree with it. Throws
// std::logic_error naming `env` unless the tags are exactly 0 .. count-1, each once (`count`:
// the enum's kNum... value).
Schema indexed_schema(const std::string& env, int count,
                      const std::vector<IndexedVariable>& variables);

// `what` ("schema variable", "observation field") of `tagged` placed at their tags (`.index`,
// the item in member `item`, its name in `name`); throws std::logic_error naming `env` unless
// the tags are exactly 0 .. count-1, each once. Shared by indexed_schema and indexed_obs_layout.
template <class T, class Tagged>
std::vector<T> place_at_tags(const std::string& env, const char* what, int count,
                             const std::vector<Tagged>& tagged, T Tagged::*item,
                             std::string T::*name) {
  const int n = static_cast<int>(tagged.size());
  if (n != count)
    throw std::logic_error(env + ": " + std::to_string(n) + " " + what + "s for " +
                           std::to_string(count) + " indices");
  std::vector<T> ordered(tagged.size());
  std::vector<bool> seen(tagged.size(), false);
  for (const Tagged& t : tagged) {
    if (t.index < 0 || t.index >= n || seen[t.index])
      throw std::logic_error(env + ": " + what + " '" + (t.*item).*name + "' has index " +
                             std::to_string(t.index) + " (indices must be 0.." +
                             std::to_string(n - 1) + ", each once)");
    seen[t.index] = true;
    ordered[t.index] = t.*item;
  }
  return ordered;
}

// A C identifier (letters, digits, '_', not starting with a digit): schema and observation
// names become C++ member names and CSV column names.
bool is_c_identifier(const std::string& s);

// FNV-1a 64-bit hash of bytes, used for fingerprints and cache keys across the project.
uint64_t fnv1a64(std::string_view bytes, uint64_t seed = 0xcbf29ce484222325ull);

}  // namespace curricullm
