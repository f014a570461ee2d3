// Test helper: the text of the std::invalid_argument a call throws, or "(accepted)" when it
// throws nothing, for tests that compare exact error texts. Header-only.
#pragma once

#include <stdexcept>
#include <string>

namespace curricullm::test_support {

template <class Call>
std::string thrown_text(Call&& call) {
  try {
    call();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

}  // namespace curricullm::test_support
