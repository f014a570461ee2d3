// The env description the parser fuzzers parse against: a small schema and a goal space with a
// velocity command and a distance threshold, built here so the fuzzers need no robot.
#pragma once

#include "core/env.h"

namespace curricullm::fuzz {

inline const EnvSpec& fuzz_spec() {
  static const EnvSpec spec = [] {
    EnvSpec s;
    s.name = "fuzz";
    s.schema = Schema({{"command", 3, "m/s", {1.0f}, "commanded velocity"},
                       {"base_lin_vel", 3, "m/s", {1.0f}, "base velocity"},
                       {"torques", 8, "N m", {0.01f}, "joint torques"},
                       {"is_alive", 1, "", {1.0f}, "1 while healthy"}});
    s.goal_space = {{"lin_vel_x", -1, 1, -2, 2, "m/s", "forward command"},
                    {"ang_vel_z", -0.5f, 0.5f, -1, 1, "rad/s", "yaw-rate command"},
                    {"goal_dist_threshold", 15, 15, 3, 15, "m", "start-goal distance"}};
    return s;
  }();
  return spec;
}

}  // namespace curricullm::fuzz
