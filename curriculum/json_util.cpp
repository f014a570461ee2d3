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

void json_parse(rapidjson::Document& doc, const std::string& text, const std::string& where) {
  doc.Parse<rapidjson::kParseFullPrecisionFlag>(text.c_str(), text.size());
  if (doc.HasParseError())
    throw std::runtime_error(where + ": not valid JSON (" +
                             rapidjson::GetParseError_En(doc.GetParseError()) + " at offset " +
                             std::to_string(doc.GetErrorOffset()) + ")");
}

}  // namespace curricullm
