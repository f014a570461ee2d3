#include "core/env.h"

namespace curricullm {

GoalRanges EnvSpec::target_ranges() const {
  GoalRanges r;
  for (const GoalDimension& g : goal_space)
    r.lo.push_back(g.target_lo), r.hi.push_back(g.target_hi);
  return r;
}

GoalRanges EnvSpec::outer_ranges() const {
  GoalRanges r;
  for (const GoalDimension& g : goal_space) r.lo.push_back(g.outer_lo), r.hi.push_back(g.outer_hi);
  return r;
}

std::string EnvSpec::cause_name(int cause) const {
  if (cause == kCauseRunning) return "running";
  if (cause == kCauseTimeout) return "timeout";
  int k = cause - kFirstEnvCause;
  if (k >= 0 && k < static_cast<int>(termination_causes.size())) return termination_causes[k];
  return "cause_" + std::to_string(cause);
}

}  // namespace curricullm
