#include "kernels/reward_kernel.h"

#include <stdexcept>

#include "kernels/builtin_kernels.h"

namespace curricullm {

RewardKernel builtin_reward_kernel(const std::string& name) {
  const BuiltinKernel* k = find_builtin_kernel(name);
  if (!k) {
    std::string known;
    for (const BuiltinKernel& b : builtin_kernels())
      known += (known.empty() ? "" : ", ") + std::string(b.name);
    throw std::invalid_argument("unknown built-in reward '" + name + "' (known: " + known + ")");
  }
  return RewardKernel(name, k->fn);
}

}  // namespace curricullm
