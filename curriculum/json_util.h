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
#include <utility>
#include <vector>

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
// A value as compact JSON text (no whitespace), e.g. for an error message.
std::string json_compact(const rapidjson::Value& value);

// One field list for a JSON record's writer and reader (as learners/checkpoint.h's
// CheckpointFields): a record's fields function names each key once, with the value a file
// written before the key existed stands for (`fallback`). Writing appends the keys in the list's
// order to an open object and never changes the values; reading takes each key from `object`
// (the json_get_* rules: missing -> fallback, wrong type -> error naming `where`).
class JsonFields {
 public:
  explicit JsonFields(rapidjson::PrettyWriter<rapidjson::StringBuffer>& w) : writer_(&w) {}
  JsonFields(const rapidjson::Value& object, std::string where)
      : reader_(&object), where_(std::move(where)) {}
  bool reading() const { return reader_ != nullptr; }
  const std::string& where() const { return where_; }
  void text(const char* key, std::string& v, const std::string& fallback);
  void integer(const char* key, int& v, int fallback);
  void integer(const char* key, int64_t& v, int64_t fallback);
  void real(const char* key, double& v, double fallback);
  // An unsigned 64-bit integer (seeds); reading a negative or fractional number is an error.
  void unsigned_integer(const char* key, uint64_t& v, uint64_t fallback);
  void boolean(const char* key, bool& v, bool fallback);
  // An optional array of strings (a missing key reads as none).
  void texts(const char* key, std::vector<std::string>& v);
  // A required array of objects, each walked by `fields(JsonFields&, T&)`: writing writes
  // `items` in order; reading replaces `items` with one T per element of the file's array.
  template <class T, class Fields>
  void objects(const char* key, std::vector<T>& items, Fields fields) {
    if (!reader_) {
      writer_->Key(key);
      writer_->StartArray();
      for (T& item : items) {
        writer_->StartObject();
        fields(*this, item);
        writer_->EndObject();
      }
      writer_->EndArray();
      return;
    }
    const rapidjson::Value& array = json_require(*reader_, key, where_);
    if (!array.IsArray()) throw std::runtime_error(where_ + ": \"" + key + "\" is not an array");
    items.clear();
    for (const rapidjson::Value& element : array.GetArray()) {
      JsonFields inner(element, where_);
      items.emplace_back();
      fields(inner, items.back());
    }
  }

  // A required [mean, std] pair of numbers (any record with double members mean and std).
  template <class MeanStd>
  void mean_std(const char* key, MeanStd& m) {
    pair(key, m.mean, m.std);
  }
  // A required array of [mean, std] pairs.
  template <class MeanStd>
  void mean_std_array(const char* key, std::vector<MeanStd>& items) {
    if (!reader_) {
      writer_->Key(key);
      writer_->StartArray();
      for (MeanStd& m : items) write_pair(m.mean, m.std);
      writer_->EndArray();
      return;
    }
    const rapidjson::Value& array = json_require(*reader_, key, where_);
    if (!array.IsArray()) throw std::runtime_error(where_ + ": \"" + key + "\" is not an array");
    items.assign(array.Size(), MeanStd{});
    for (rapidjson::SizeType i = 0; i < array.Size(); ++i)
      read_pair(array[i], key, items[i].mean, items[i].std);
  }
  // An optional object of named values ({"timeout": 0.5, ...}): writing writes one member per
  // item, keyed `name(item)`, in order; reading replaces `items` with one per member in the
  // file's order (a missing key reads as none). `value(f, key, item)` walks the item's value as
  // one field of `f` (f.real(key, ...), f.mean_std(key, ...)); reading also sets `name(item)`.
  template <class T, class Name, class Value>
  void keyed(const char* key, std::vector<T>& items, Name name, Value value) {
    if (!reader_) {
      writer_->Key(key);
      writer_->StartObject();
      for (T& item : items) value(*this, name(item).c_str(), item);
      writer_->EndObject();
      return;
    }
    items.clear();
    if (!reader_->IsObject()) json_require(*reader_, key, where_);  // the error naming it
    auto it = reader_->FindMember(key);
    if (it == reader_->MemberEnd()) return;
    const rapidjson::Value& object = it->value;
    if (!object.IsObject()) throw std::runtime_error(where_ + ": \"" + key + "\" is not an object");
    JsonFields members(object, where_);
    for (const auto& m : object.GetObject()) {
      items.emplace_back();
      name(items.back()) = std::string(m.name.GetString(), m.name.GetStringLength());
      value(members, name(items.back()).c_str(), items.back());
    }
  }

 private:
  void pair(const char* key, double& a, double& b);
  void write_pair(double a, double b);
  void read_pair(const rapidjson::Value& v, const char* key, double& a, double& b) const;

  rapidjson::PrettyWriter<rapidjson::StringBuffer>* writer_ = nullptr;
  const rapidjson::Value* reader_ = nullptr;
  std::string where_;
};

}  // namespace curricullm
