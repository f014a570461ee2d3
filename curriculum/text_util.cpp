#include "curriculum/text_util.h"

#include <cctype>
#include <set>
#include <stdexcept>

namespace curricullm {

std::string to_lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(std::move(line));
    start = end + 1;
  }
  return lines;
}

std::string join(const std::vector<std::string>& parts, const std::string& separator) {
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (i) out += separator;
    out += parts[i];
  }
  return out;
}

std::vector<std::string> split(const std::string& text, const std::string& separator) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t end; (end = text.find(separator, start)) != std::string::npos;
       start = end + separator.size())
    parts.push_back(text.substr(start, end - start));
  parts.push_back(text.substr(start));
  return parts;
}

namespace {

void erase_all(std::string& s, const std::string& what, const std::string& with = "") {
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + with.size()))
    s.replace(p, what.size(), with);
}

}  // namespace

std::string strip_markdown(const std::string& line) {
  std::string t = trim(line);
  erase_all(t, "**");
  erase_all(t, "__");
  for (bool changed = true; changed;) {
    changed = false;
    t = trim(t);
    if (t.empty()) break;
    if (t[0] == '>' || t[0] == '#') {
      t.erase(0, t.find_first_not_of(t[0]));
      changed = true;
      continue;
    }
    if ((t[0] == '-' || t[0] == '*' || t[0] == '+') && t.size() > 1 && t[1] == ' ') {
      t.erase(0, 2);
      changed = true;
      continue;
    }
    if (t.rfind("\xE2\x80\xA2", 0) == 0) {  // "•"
      t.erase(0, 3);
      changed = true;
      continue;
    }
    size_t digits = t.find_first_not_of("0123456789");
    if (digits != std::string::npos && digits > 0 && digits + 2 < t.size() &&
        (t[digits] == '.' || t[digits] == ')') && t[digits + 1] == ' ' &&
        std::isalpha(static_cast<unsigned char>(t[digits + 2]))) {
      t.erase(0, digits + 2);
      changed = true;
      continue;
    }
  }
  // Single-character emphasis around a label: "*Name:* x", "_Reason_: x".
  if (!t.empty() && (t[0] == '*' || t[0] == '_') && t.size() > 1 &&
      std::isalpha(static_cast<unsigned char>(t[1])))
    t.erase(0, 1);
  erase_all(t, ":*", ":");
  erase_all(t, ":_", ":");
  erase_all(t, "*:", ":");
  erase_all(t, "_:", ":");
  if (!t.empty() && t.back() == '*') t.pop_back();
  return trim(t);
}

std::string fill_template(const std::string& template_name, const std::string& text,
                          const std::map<std::string, std::string>& values) {
  std::string out;
  std::set<std::string> used;
  size_t pos = 0;
  while (true) {
    size_t open = text.find("{{", pos);
    if (open == std::string::npos) {
      out.append(text, pos, std::string::npos);
      break;
    }
    size_t close = text.find("}}", open + 2);
    if (close == std::string::npos)
      throw std::logic_error("prompt template " + template_name + ": unclosed {{");
    std::string name = text.substr(open + 2, close - open - 2);
    auto it = values.find(name);
    if (it == values.end())
      throw std::logic_error("prompt template " + template_name + ": no value for {{" + name +
                             "}}");
    out.append(text, pos, open - pos);
    out += it->second;
    used.insert(name);
    pos = close + 2;
  }
  for (const auto& [name, value] : values)
    if (!used.count(name))
      throw std::logic_error("prompt template " + template_name + ": {{" + name +
                             "}} is never used");
  return out;
}

}  // namespace curricullm
