// Small RapidJSON helpers shared by the curriculum library's readers and writers (transcripts,
// run-directory files, the OpenAI client). Getters take the value's location (`where`, e.g.
// "runs/x/curriculum.json") so a malformed file gives an error that names it.
#pragma once

#include <rapidjson/document.h>
#include <rapidjson/prettywriter.h>
#include <rapidjson/stringbuffer.h>
#include <rapidjson/writer.h>

#include <cstdint>
#include <stdexcept>
#include <string>

namespace curricullm {

template <class W>
void json_key_string(W& w, const char* key, const std::string& value) {
  w.Key(key);
  w.String(value.c_str(), static_cast<rapidjson::SizeType>(value.size()));
}

// Missing key -> `fallback`; present with the wrong type -> std::runtime_error naming `where`.
std::string json_get_string(const rapidjson::Value& object, const char* key,
                            const std::string& where, const std::string& fallback);
int64_t json_get_int(const rapidjson::Value& object, const char* key, const std::string& where,
                     int64_t fallback);
double json_get_double(const rapidjson::Value& object, const char* key, const std::string& where,
                       double fallback);
bool json_get_bool(const rapidjson::Value& object, const char* key, const std::string& where,
                   bool fallback);
// Present and required: throws "<where>: missing "<key>"" when absent.
const rapidjson::Value& json_require(const rapidjson::Value& object, const char* key,
                                     const std::string& where);
// Parses `text` into `doc` (numbers converted exactly, see json_util.cpp); throws
// "<where>: not valid JSON (<reason> at offset N)".
void json_parse(rapidjson::Document& doc, const std::string& text, const std::string& where);
// The same without throwing: "" or "<reason> at offset N"; `doc` is unchanged on an error.
std::string json_try_parse(rapidjson::Document& doc, const std::string& text);

}  // namespace curricullm
