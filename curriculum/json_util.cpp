#include "curriculum/json_util.h"

#include <rapidjson/error/en.h>

namespace curricullm {

namespace {

std::runtime_error wrong_type(const std::string& where, const char* key, const char* type) {
  return std::runtime_error(where + ": \"" + key + "\" is not " + type);
}

}  // namespace

std::string json_get_string(const rapidjson::Value& object, const char* key,
                            const std::string& where, const std::string& fallback) {
  auto it = object.FindMember(key);
  if (it == object.MemberEnd() || it->value.IsNull()) return fallback;
  if (!it->value.IsString()) throw wrong_type(where, key, "a string");
  return std::string(it->value.GetString(), it->value.GetStringLength());
}

int64_t json_get_int(const rapidjson::Value& object, const char* key, const std::string& where,
                     int64_t fallback) {
  auto it = object.FindMember(key);
  if (it == object.MemberEnd() || it->value.IsNull()) return fallback;
  if (it->value.IsInt64()) return it->value.GetInt64();
  if (it->value.IsUint64()) return static_cast<int64_t>(it->value.GetUint64());
  throw wrong_type(where, key, "an integer");
}

double json_get_double(const rapidjson::Value& object, const char* key, const std::string& where,
                       double fallback) {
  auto it = object.FindMember(key);
  if (it == object.MemberEnd() || it->value.IsNull()) return fallback;
  if (!it->value.IsNumber()) throw wrong_type(where, key, "a number");
  return it->value.GetDouble();
}

bool json_get_bool(const rapidjson::Value& object, const char* key, const std::string& where,
                   bool fallback) {
  auto it = object.FindMember(key);
  if (it == object.MemberEnd() || it->value.IsNull()) return fallback;
  if (!it->value.IsBool()) throw wrong_type(where, key, "true or false");
  return it->value.GetBool();
}

const rapidjson::Value& json_require(const rapidjson::Value& object, const char* key,
                                     const std::string& where) {
  auto it = object.FindMember(key);
  if (it == object.MemberEnd()) throw std::runtime_error(where + ": missing \"" + key + "\"");
  return it->value;
}

namespace {

bool is_digit(char c) {
  return c >= '0' && c <= '9';
}

// End of the JSON number token at `i`, or `i` when the text there is not a valid JSON number.
// `zero` says whether every digit of its significand is 0.
size_t number_end(const std::string& t, size_t i, bool& zero) {
  size_t j = i;
  if (j < t.size() && t[j] == '-') ++j;
  if (j >= t.size() || !is_digit(t[j])) return i;
  zero = t[j] == '0';
  if (t[j] == '0') {
    ++j;
  } else {
    while (j < t.size() && is_digit(t[j])) ++j;
  }
  if (j < t.size() && t[j] == '.') {
    if (++j >= t.size() || !is_digit(t[j])) return i;
    for (; j < t.size() && is_digit(t[j]); ++j) zero = zero && t[j] == '0';
  }
  if (j < t.size() && (t[j] == 'e' || t[j] == 'E')) {
    ++j;
    if (j < t.size() && (t[j] == '+' || t[j] == '-')) ++j;
    if (j >= t.size() || !is_digit(t[j])) return i;
    while (j < t.size() && is_digit(t[j])) ++j;
  }
  return j;
}

// RapidJSON 1.1.0's full-precision strtod normalises a zero significand with clz(0), which is
// undefined, and returns garbage for a zero written with a fraction or an exponent ("0e-70" ->
// 1.7e+243, "0.000000000000000000000000000000" -> 1.5e-238; found by fuzz/fuzz_run_json). Such
// numbers are rewritten as "0.0" or "-0.0" padded with spaces (the same length, so error offsets
// stay right); strings and invalid numbers are left as they are.
std::string zeros_spelled_plainly(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size();) {
    const char c = text[i];
    if (c == '"') {  // skip the string, escapes included
      for (++i; i < text.size() && text[i] != '"'; ++i)
        if (text[i] == '\\') ++i;
      ++i;
      continue;
    }
    if (c != '-' && !is_digit(c)) {
      ++i;
      continue;
    }
    bool zero = false;
    const size_t end = number_end(text, i, zero);
    if (end == i) {
      ++i;
      continue;
    }
    // A zero with a fraction or an exponent is at least as long as "0.0" ("-0.0"), which
    // RapidJSON reads exactly, sign included. When the token runs on into more number characters
    // (invalid JSON, e.g. "0e3e-7"), a "0.0" there would start a new number; "0" keeps the
    // document as invalid as it was.
    const bool runs_on =
        end < text.size() && (is_digit(text[end]) || text[end] == '.' || text[end] == 'e' ||
                              text[end] == 'E' || text[end] == '+' || text[end] == '-');
    const std::string plain = std::string(c == '-' ? "-" : "") + (runs_on ? "0" : "0.0");
    const size_t length = end - i;
    const size_t sign = c == '-' ? 1 : 0;
    if (zero && length > sign + 1) {
      const std::string padded = plain + std::string(length - plain.size(), ' ');
      if (text.compare(i, length, padded) != 0) {
        if (out.empty()) out = text;
        out.replace(i, length, padded);
      }
    }
    i = end;
  }
  return out;
}

}  // namespace

void json_parse(rapidjson::Document& doc, const std::string& text, const std::string& where) {
  const std::string rewritten = zeros_spelled_plainly(text);
  const std::string& input = rewritten.empty() ? text : rewritten;
  doc.Parse<rapidjson::kParseFullPrecisionFlag>(input.c_str(), input.size());
  if (doc.HasParseError())
    throw std::runtime_error(where + ": not valid JSON (" +
                             rapidjson::GetParseError_En(doc.GetParseError()) + " at offset " +
                             std::to_string(doc.GetErrorOffset()) + ")");
}

}  // namespace curricullm
