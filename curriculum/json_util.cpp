#include "curriculum/json_util.h"

#include <rapidjson/encodedstream.h>
#include <rapidjson/error/en.h>
#include <rapidjson/memorystream.h>
#include <rapidjson/reader.h>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdlib>

namespace curricullm {

namespace {

std::runtime_error wrong_type(const std::string& where, const char* key, const char* type) {
  return std::runtime_error(where + ": \"" + key + "\" is not " + type);
}

const char* type_name(const rapidjson::Value& v) {
  if (v.IsNull()) return "null";
  if (v.IsBool()) return "true or false";
  if (v.IsArray()) return "an array";
  if (v.IsString()) return "a string";
  if (v.IsNumber()) return "a number";
  return "an object";
}

// FindMember on anything but an object is undefined in RapidJSON (an assertion, compiled out):
// a file with an array or number where an object belongs is an error naming the key.
rapidjson::Value::ConstMemberIterator find_member(const rapidjson::Value& object, const char* key,
                                                  const std::string& where) {
  if (!object.IsObject())
    throw std::runtime_error(where + ": expected an object with \"" + key + "\", got " +
                             type_name(object));
  return object.FindMember(key);
}

}  // namespace

std::string json_get_string(const rapidjson::Value& object, const char* key,
                            const std::string& where, const std::string& fallback) {
  auto it = find_member(object, key, where);
  if (it == object.MemberEnd() || it->value.IsNull()) return fallback;
  if (!it->value.IsString()) throw wrong_type(where, key, "a string");
  return std::string(it->value.GetString(), it->value.GetStringLength());
}

int64_t json_get_int(const rapidjson::Value& object, const char* key, const std::string& where,
                     int64_t fallback) {
  auto it = find_member(object, key, where);
  if (it == object.MemberEnd() || it->value.IsNull()) return fallback;
  if (it->value.IsInt64()) return it->value.GetInt64();
  if (it->value.IsUint64()) return static_cast<int64_t>(it->value.GetUint64());
  throw wrong_type(where, key, "an integer");
}

double json_get_double(const rapidjson::Value& object, const char* key, const std::string& where,
                       double fallback) {
  auto it = find_member(object, key, where);
  if (it == object.MemberEnd() || it->value.IsNull()) return fallback;
  if (!it->value.IsNumber()) throw wrong_type(where, key, "a number");
  return it->value.GetDouble();
}

bool json_get_bool(const rapidjson::Value& object, const char* key, const std::string& where,
                   bool fallback) {
  auto it = find_member(object, key, where);
  if (it == object.MemberEnd() || it->value.IsNull()) return fallback;
  if (!it->value.IsBool()) throw wrong_type(where, key, "true or false");
  return it->value.GetBool();
}

const rapidjson::Value& json_require(const rapidjson::Value& object, const char* key,
                                     const std::string& where) {
  auto it = find_member(object, key, where);
  if (it == object.MemberEnd()) throw std::runtime_error(where + ": missing \"" + key + "\"");
  return it->value;
}

namespace {

// A SAX handler that builds `doc` like Document::Parse but converts numbers itself: RapidJSON
// 1.1.0's own conversion has undefined behaviour on inputs a corrupt or hostile file can hold
// (clz(0) for a zero written with an exponent: "0e-70" read as 1.7e+243; a significand of more
// than 19 digits wrapped past 2^64; signed overflow of huge exponents; all found by
// fuzz/fuzz_run_json and fuzz_transcript). The reader is run with kParseNumbersAsStringsFlag,
// which validates the number's syntax and hands over its text; std::from_chars converts it,
// correctly rounded, so every value our writers wrote reads back exactly.
class ExactNumbers {
 public:
  explicit ExactNumbers(rapidjson::Document& doc) : doc_(doc) {}

  bool Null() { return doc_.Null(); }
  bool Bool(bool b) { return doc_.Bool(b); }
  bool Int(int i) { return doc_.Int(i); }
  bool Uint(unsigned i) { return doc_.Uint(i); }
  bool Int64(int64_t i) { return doc_.Int64(i); }
  bool Uint64(uint64_t i) { return doc_.Uint64(i); }
  bool Double(double d) { return doc_.Double(d); }
  bool String(const char* s, rapidjson::SizeType n, bool copy) { return doc_.String(s, n, copy); }
  bool Key(const char* s, rapidjson::SizeType n, bool copy) { return doc_.Key(s, n, copy); }
  bool StartObject() { return doc_.StartObject(); }
  bool EndObject(rapidjson::SizeType n) { return doc_.EndObject(n); }
  bool StartArray() { return doc_.StartArray(); }
  bool EndArray(rapidjson::SizeType n) { return doc_.EndArray(n); }

  // Integers that fit 64 bits stay integers (as RapidJSON keeps them); the rest are doubles.
  bool RawNumber(const char* s, rapidjson::SizeType n, bool) {
    const char* end = s + n;
    if (std::find_if(s, end, [](char c) { return c == '.' || c == 'e' || c == 'E'; }) == end) {
      if (*s == '-') {
        int64_t v = 0;
        auto r = std::from_chars(s, end, v);
        if (r.ec == std::errc() && r.ptr == end) return doc_.Int64(v);
      } else {
        uint64_t v = 0;
        auto r = std::from_chars(s, end, v);
        if (r.ec == std::errc() && r.ptr == end) return doc_.Uint64(v);
      }
    }
    double v = 0;
    auto r = std::from_chars(s, end, v);
    if (r.ec == std::errc::result_out_of_range) {
      // from_chars leaves `v` alone out of range; strtod says which way (±HUGE_VAL or a
      // denormal/zero). The C locale is never changed here, so its '.' is JSON's.
      v = std::strtod(std::string(s, n).c_str(), nullptr);
      if (std::isinf(v)) {
        number_too_big = true;
        return false;
      }
    } else if (r.ec != std::errc() || r.ptr != end) {
      return false;  // not reached: the reader validated the syntax
    }
    return doc_.Double(v);
  }

  bool number_too_big = false;

 private:
  rapidjson::Document& doc_;
};

}  // namespace

std::string json_try_parse(rapidjson::Document& doc, const std::string& text) {
  std::string error;
  auto generate = [&](rapidjson::Document& target) {
    ExactNumbers handler(target);
    rapidjson::MemoryStream memory(text.data(), text.size());
    rapidjson::EncodedInputStream<rapidjson::UTF8<>, rapidjson::MemoryStream> input(memory);
    rapidjson::Reader reader;
    reader.Parse<rapidjson::kParseNumbersAsStringsFlag>(input, handler);
    if (!reader.HasParseError()) return true;
    const char* reason = handler.number_too_big
                             ? rapidjson::GetParseError_En(rapidjson::kParseErrorNumberTooBig)
                             : rapidjson::GetParseError_En(reader.GetParseErrorCode());
    error = std::string(reason) + " at offset " + std::to_string(reader.GetErrorOffset());
    return false;
  };
  doc.Populate(generate);
  return error;
}

void json_parse(rapidjson::Document& doc, const std::string& text, const std::string& where) {
  const std::string error = json_try_parse(doc, text);
  if (!error.empty()) throw std::runtime_error(where + ": not valid JSON (" + error + ")");
}

void JsonFields::text(const char* key, std::string& v, const std::string& fallback) {
  if (reader_) {
    v = json_get_string(*reader_, key, where_, fallback);
    return;
  }
  json_key_string(*writer_, key, v);
}

void JsonFields::integer(const char* key, int64_t& v, int64_t fallback) {
  if (reader_) {
    v = json_get_int(*reader_, key, where_, fallback);
    return;
  }
  writer_->Key(key);
  writer_->Int64(v);
}

void JsonFields::integer(const char* key, int& v, int fallback) {
  int64_t wide = v;
  integer(key, wide, fallback);
  if (wide < INT32_MIN || wide > INT32_MAX)
    throw std::runtime_error(where_ + ": \"" + key + "\" is out of range");
  v = static_cast<int>(wide);
}

void JsonFields::real(const char* key, double& v, double fallback) {
  if (reader_) {
    v = json_get_double(*reader_, key, where_, fallback);
    return;
  }
  writer_->Key(key);
  writer_->Double(v);
}

void JsonFields::unsigned_integer(const char* key, uint64_t& v, uint64_t fallback) {
  if (!reader_) {
    writer_->Key(key);
    writer_->Uint64(v);
    return;
  }
  auto it = reader_->FindMember(key);
  if (it == reader_->MemberEnd()) {
    v = fallback;
    return;
  }
  if (!it->value.IsUint64())
    throw std::runtime_error(where_ + ": \"" + key + "\" is not an unsigned integer");
  v = it->value.GetUint64();
}

void JsonFields::boolean(const char* key, bool& v, bool fallback) {
  if (reader_) {
    v = json_get_bool(*reader_, key, where_, fallback);
    return;
  }
  writer_->Key(key);
  writer_->Bool(v);
}

void JsonFields::pair(const char* key, double& a, double& b) {
  if (!reader_) {
    writer_->Key(key);
    write_pair(a, b);
    return;
  }
  read_pair(json_require(*reader_, key, where_), key, a, b);
}

void JsonFields::write_pair(double a, double b) {
  writer_->StartArray();
  writer_->Double(a);
  writer_->Double(b);
  writer_->EndArray();
}

void JsonFields::read_pair(const rapidjson::Value& v, const char* key, double& a, double& b) const {
  if (!v.IsArray() || v.Size() != 2 || !v[0].IsNumber() || !v[1].IsNumber())
    throw std::runtime_error(where_ + ": \"" + key + "\" is not a [mean, std] pair");
  a = v[0].GetDouble();
  b = v[1].GetDouble();
}

void JsonFields::texts(const char* key, std::vector<std::string>& v) {
  if (!reader_) {
    writer_->Key(key);
    writer_->StartArray();
    for (const std::string& s : v)
      writer_->String(s.c_str(), static_cast<rapidjson::SizeType>(s.size()));
    writer_->EndArray();
    return;
  }
  v.clear();
  auto it = find_member(*reader_, key, where_);
  if (it == reader_->MemberEnd()) return;
  if (!it->value.IsArray()) throw wrong_type(where_, key, "an array of strings");
  for (const rapidjson::Value& s : it->value.GetArray()) {
    if (!s.IsString()) throw wrong_type(where_, key, "an array of strings");
    v.emplace_back(s.GetString(), s.GetStringLength());
  }
}

std::string json_compact(const rapidjson::Value& value) {
  rapidjson::StringBuffer buffer;
  rapidjson::Writer<rapidjson::StringBuffer> w(buffer);
  value.Accept(w);
  return std::string(buffer.GetString(), buffer.GetSize());
}

}  // namespace curricullm
