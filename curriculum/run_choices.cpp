#include "curriculum/run_choices.h"

#include <stdexcept>

#include "core/text.h"

namespace curricullm {

namespace {

std::string expected_names(const std::vector<std::string>& names) {
  std::string out;
  for (size_t k = 0; k < names.size(); ++k)
    out += (k == 0 ? "" : k + 1 == names.size() ? " or " : ", ") + names[k];
  return out;
}

}  // namespace

const std::vector<std::string>& method_names() {
  static const std::vector<std::string> names = {"curricullm",  "zeroshot", "human",
                                                 "human-alive", "sac",      "her"};
  return names;
}

std::string method_name(Method method) {
  return method_names()[static_cast<size_t>(method)];
}

std::optional<Method> parse_method(std::string_view name) {
  if (std::optional<size_t> k = name_position(method_names(), name)) return static_cast<Method>(*k);
  return std::nullopt;
}

Method method_from_flag(const std::string& flag, const std::string& name) {
  if (std::optional<Method> m = parse_method(name)) return *m;
  throw std::invalid_argument("unknown " + flag + " '" + name + "' (expected " +
                              expected_names(method_names()) + ")");
}

const std::vector<std::string>& protocol_names() {
  static const std::vector<std::string> names = {"full", "paper"};  // Protocol's order
  return names;
}

std::optional<Protocol> find_protocol(std::string_view name) {
  if (std::optional<size_t> k = name_position(protocol_names(), name))
    return static_cast<Protocol>(*k);
  return std::nullopt;
}

Protocol parse_protocol(const std::string& name) {
  if (std::optional<Protocol> p = find_protocol(name)) return *p;
  throw std::invalid_argument("--protocol must be full or paper, not '" + name + "'");
}

const char* protocol_name(Protocol protocol) {
  return protocol_names()[static_cast<size_t>(protocol)].c_str();
}

}  // namespace curricullm
