// JsonLine: builds the flat one-line JSON objects that `--json` commands print last.
// Keys keep insertion order; doubles print with full precision; non-finite numbers become null.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace curricullm {

class JsonLine {
 public:
  JsonLine& add(const std::string& key, const std::string& value);
  JsonLine& add(const std::string& key, const char* value) { return add(key, std::string(value)); }
  JsonLine& add(const std::string& key, double value);
  JsonLine& add(const std::string& key, int64_t value);
  JsonLine& add(const std::string& key, int value) { return add(key, static_cast<int64_t>(value)); }
  JsonLine& add(const std::string& key, bool value);
  // Adds a pre-serialised JSON value (object or array) verbatim.
  JsonLine& add_raw(const std::string& key, const std::string& json);
  std::string str() const;

 private:
  std::vector<std::pair<std::string, std::string>> fields_;
};

// JSON string literal (quoted and escaped).
std::string json_quote(const std::string& s);

}  // namespace curricullm
