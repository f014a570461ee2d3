#include "core/schema.h"

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace curricullm {

uint64_t fnv1a64(std::string_view bytes, uint64_t seed) {
  uint64_t h = seed;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

namespace {

void check_scales(const Variable& v, const std::vector<float>& scales, const char* what) {
  if (scales.size() != 1 && scales.size() != static_cast<size_t>(v.width))
    throw std::invalid_argument("schema: variable '" + v.name + "' has " +
                                std::to_string(scales.size()) + " " + what + "s for width " +
                                std::to_string(v.width) + " (must be 1 or the width)");
  for (float scale : scales)
    if (!std::isfinite(scale) || scale <= 0.0f)
      throw std::invalid_argument("schema: variable '" + v.name + "' has " + what + " " +
                                  std::to_string(scale) + " (must be finite and > 0)");
}

void hash_floats(const std::vector<float>& values, uint64_t& h) {
  for (float x : values) {
    uint32_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    h = fnv1a64(std::to_string(bits), h);
  }
}

}  // namespace

Schema::Schema(std::vector<Variable> variables, std::vector<std::vector<float>> storage_scales)
    : variables_(std::move(variables)), storage_scales_(std::move(storage_scales)) {
  if (storage_scales_.size() > variables_.size())
    throw std::invalid_argument("schema: storage scales for " +
                                std::to_string(storage_scales_.size()) + " variables, " +
                                std::to_string(variables_.size()) + " declared");
  storage_scales_.resize(variables_.size());
  for (size_t i = 0; i < variables_.size(); ++i) {
    const Variable& v = variables_[i];
    if (!is_c_identifier(v.name))
      throw std::invalid_argument("schema: variable name '" + v.name + "' is not a C identifier");
    if (v.width < 1 || v.width > 64)
      throw std::invalid_argument("schema: variable '" + v.name + "' has width " +
                                  std::to_string(v.width) + " (must be 1..64)");
    check_scales(v, v.scales, "scale");
    if (!storage_scales_[i].empty()) check_scales(v, storage_scales_[i], "storage scale");
    for (size_t j = 0; j < i; ++j)
      if (variables_[j].name == v.name)
        throw std::invalid_argument("schema: variable '" + v.name + "' is declared twice");
    first_columns_.push_back(num_columns_);
    num_columns_ += v.width;
  }
}

int Schema::find(std::string_view name) const {
  for (size_t i = 0; i < variables_.size(); ++i)
    if (variables_[i].name == name) return static_cast<int>(i);
  return -1;
}

int Schema::column_of(std::string_view name) const {
  int index = find(name);
  if (index < 0) throw std::out_of_range("schema: no variable named '" + std::string(name) + "'");
  return first_columns_[index];
}

std::string Schema::column_name(int column) const {
  for (size_t i = 0; i < variables_.size(); ++i) {
    int first = first_columns_[i];
    if (column >= first && column < first + variables_[i].width) {
      if (variables_[i].width == 1) return variables_[i].name;
      return variables_[i].name + "[" + std::to_string(column - first) + "]";
    }
  }
  throw std::out_of_range("schema: column " + std::to_string(column) + " out of range");
}

uint64_t Schema::fingerprint() const {
  uint64_t h = fnv1a64("schema-v1");
  for (size_t i = 0; i < variables_.size(); ++i) {
    const Variable& v = variables_[i];
    h = fnv1a64(v.name, h);
    h = fnv1a64(std::to_string(v.width), h);
    hash_floats(v.scales, h);
    // Only views hash a storage part, so every plain schema keeps its fingerprint.
    if (!storage_scales_[i].empty()) {
      h = fnv1a64("storage", h);
      hash_floats(storage_scales_[i], h);
    }
  }
  return h;
}

float Schema::view_factor(int v, int component) const {
  if (storage_scales_[v].empty()) return 1.0f;
  return variables_[v].scale(component) / storage_scale(v, component);
}

std::vector<float> Schema::view_factors() const {
  std::vector<float> out;
  out.reserve(num_columns_);
  for (int v = 0; v < num_variables(); ++v)
    for (int k = 0; k < variables_[v].width; ++k) out.push_back(view_factor(v, k));
  return out;
}

Schema rescaled_schema(const Schema& stored, const std::vector<ScaleOverride>& overrides) {
  std::vector<Variable> variables = stored.variables();
  std::vector<std::vector<float>> storage(variables.size());
  for (int v = 0; v < stored.num_variables(); ++v) storage[v] = stored.storage_scales(v);
  std::vector<bool> seen(variables.size(), false);
  for (const ScaleOverride& o : overrides) {
    const int index = stored.find(o.variable);
    if (index < 0)
      throw std::invalid_argument("schema: no variable named '" + o.variable + "' to rescale");
    if (seen[index])
      throw std::invalid_argument("schema: variable '" + o.variable + "' is rescaled twice");
    seen[index] = true;
    Variable& v = variables[index];
    if (storage[index].empty()) storage[index] = v.scales;
    v.scales = o.scales;
  }
  return Schema(std::move(variables), std::move(storage));  // checks the new scales
}

Schema indexed_schema(const std::string& env, int count,
                      const std::vector<IndexedVariable>& variables) {
  return Schema(place_at_tags(env, "schema variable", count, variables, &IndexedVariable::variable,
                              &Variable::name));
}

bool is_c_identifier(const std::string& s) {
  if (s.empty()) return false;
  auto alpha = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; };
  if (!alpha(s[0])) return false;
  for (char c : s)
    if (!alpha(c) && !(c >= '0' && c <= '9')) return false;
  return true;
}

}  // namespace curricullm
