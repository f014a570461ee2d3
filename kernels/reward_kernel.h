// RewardKernel: a compiled reward over SoA columns, the unit the batch step calls per block.
//
// Wraps a RewardKernelFn (JIT-compiled or ahead of time) with its name and, for JIT kernels, a
// handle that keeps the machine code alive as long as any copy of the kernel exists. Calling it
// writes reward[i] for i in [begin, end) from row i of the columns.
#pragma once

#include <memory>
#include <string>

#include "core/batch_env.h"
#include "core/columns.h"

namespace curricullm {

class RewardKernel {
 public:
  RewardKernel() = default;
  RewardKernel(std::string name, RewardKernelFn fn, std::shared_ptr<const void> code = nullptr)
      : name_(std::move(name)), fn_(fn), code_(std::move(code)) {}

  void operator()(const ColumnStore& state, int64_t begin, int64_t end, float* reward) const {
    fn_(state.column_pointers(), begin, end, reward);
  }
  RewardKernelFn fn() const { return fn_; }
  const std::string& name() const { return name_; }
  explicit operator bool() const { return fn_ != nullptr; }

 private:
  std::string name_;
  RewardKernelFn fn_ = nullptr;
  std::shared_ptr<const void> code_;  // JIT code owner (empty for AOT kernels)
};

// The ahead-of-time built-in kernel `name`; throws std::invalid_argument listing the known ones.
RewardKernel builtin_reward_kernel(const std::string& name);

}  // namespace curricullm
