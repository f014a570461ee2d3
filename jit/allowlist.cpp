// The external functions JIT code may call (see compiler.h).
#include <algorithm>

#include "jit/compiler.h"

namespace curricullm::jit {

namespace {

std::vector<std::string> make_allow_list() {
  // Scalar C library functions the reward API maps to (plus those LLVM may form from them:
  // sincosf from sinf+cosf, exp2f/exp10f from powf of a constant base, rounding functions).
  std::vector<std::string> names = {
      "fabsf", "sqrtf", "expf", "logf", "sinf", "cosf", "powf", "fminf", "fmaxf", "exp2f", "exp10f",
      "log2f", "log10f", "sincosf", "floorf", "ceilf", "roundf", "truncf", "copysignf",
      // Block copies and clears the compiler emits for local arrays (user code has no pointers).
      "memcpy", "memset", "memmove"};
  // libmvec (glibc x86_64 vector ABI): b = SSE 4 lanes, d = AVX2 8 lanes, e = AVX-512 16 lanes.
  const char* isa_lanes[][2] = {{"b", "4"}, {"d", "8"}, {"e", "16"}};
  for (const char* fn : {"expf", "logf", "sinf", "cosf"})
    for (auto& il : isa_lanes)
      names.push_back(std::string("_ZGV") + il[0] + "N" + il[1] + "v_" + fn);
  for (auto& il : isa_lanes) names.push_back(std::string("_ZGV") + il[0] + "N" + il[1] + "vv_powf");
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace

const std::vector<std::string>& allowed_external_functions() {
  static const std::vector<std::string> names = make_allow_list();
  return names;
}

bool is_allowed_external_function(const std::string& name) {
  const std::vector<std::string>& names = allowed_external_functions();
  return std::binary_search(names.begin(), names.end(), name);
}

}  // namespace curricullm::jit
