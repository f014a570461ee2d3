#include "core/env.h"

#include <cmath>
#include <stdexcept>

namespace curricullm {

double GoalConditioning::distance(const float* achieved, const float* desired) const {
  double d2 = 0;
  for (int c = 0; c < dim; ++c) {
    double d = static_cast<double>(achieved[c]) - desired[c];
    d2 += d * d;
  }
  return std::sqrt(d2);
}

GoalObsOffsets goal_obs_offsets(const EnvSpec& spec) {
  if (spec.goal.dim <= 0) throw std::logic_error("env '" + spec.name + "' is not goal-conditioned");
  GoalObsOffsets o;
  for (auto [name, out] : {std::pair{&spec.goal.achieved_obs_field, &o.achieved},
                           std::pair{&spec.goal.desired_obs_field, &o.desired}}) {
    const int f = spec.obs.find(*name);
    if (f < 0 || spec.obs.width(f) != spec.goal.dim)
      throw std::logic_error("env '" + spec.name + "': goal field '" + *name +
                             "' is not an observation field of width " +
                             std::to_string(spec.goal.dim));
    *out = spec.obs.offset(f);
  }
  return o;
}

GoalRanges EnvSpec::target_ranges() const {
  GoalRanges r;
  for (const GoalDimension& g : goal_space)
    r.lo.push_back(g.target_lo), r.hi.push_back(g.target_hi);
  return r;
}

GoalRanges EnvSpec::human_ranges() const {
  return human_goals.lo.empty() ? target_ranges() : human_goals;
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

std::vector<std::string> indexed_metric_names(const std::string& env, int count,
                                              const std::vector<IndexedMetric>& metrics) {
  std::vector<std::string> names;
  for (const EpisodeMetric& m : place_at_tags(env, "episode metric", count, metrics,
                                              &IndexedMetric::metric, &EpisodeMetric::name))
    names.push_back(m.name);
  return names;
}

int metric_index(const EnvSpec& spec, const std::string& name) {
  for (size_t k = 0; k < spec.metric_names.size(); ++k)
    if (spec.metric_names[k] == name) return static_cast<int>(k);
  throw std::logic_error(spec.name + ": no episode metric '" + name + "'");
}

}  // namespace curricullm
