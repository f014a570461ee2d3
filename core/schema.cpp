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

Schema::Schema(std::vector<Variable> variables) : variables_(std::move(variables)) {
  for (size_t i = 0; i < variables_.size(); ++i) {
    const Variable& v = variables_[i];
    if (!is_c_identifier(v.name))
      throw std::invalid_argument("schema: variable name '" + v.name + "' is not a C identifier");
    if (v.width < 1 || v.width > 64)
      throw std::invalid_argument("schema: variable '" + v.name + "' has width " +
                                  std::to_string(v.width) + " (must be 1..64)");
    if (v.scales.size() != 1 && v.scales.size() != static_cast<size_t>(v.width))
      throw std::invalid_argument("schema: variable '" + v.name + "' has " +
                                  std::to_string(v.scales.size()) + " scales for width " +
                                  std::to_string(v.width) + " (must be 1 or the width)");
    for (float scale : v.scales)
      if (!std::isfinite(scale) || scale <= 0.0f)
        throw std::invalid_argument("schema: variable '" + v.name + "' has scale " +
                                    std::to_string(scale) + " (must be finite and > 0)");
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
  for (const Variable& v : variables_) {
    h = fnv1a64(v.name, h);
    h = fnv1a64(std::to_string(v.width), h);
    for (float scale : v.scales) {
      uint32_t bits;
      std::memcpy(&bits, &scale, sizeof bits);
      h = fnv1a64(std::to_string(bits), h);
    }
  }
  return h;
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
