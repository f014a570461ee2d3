// The `humanoid-velocity` env's static description (Berkeley Humanoid velocity tracking): schema
// with the paper's names and normalisations (../shared/METHOD.md), goal space, target task.
// Kept apart from the robot so reward kernels can be checked against it without physics.
#pragma once

#include "core/env.h"

namespace curricullm {

const EnvSpec& humanoid_velocity_spec();

// Schema variable indices: indexed_schema() puts each variable at its own.
// Episode metric indices (indexed_metric_names): the mean tracking error in m/s and failure
// (an episode shorter than 2 s), the paper's Table I columns.
enum HumanoidMetric { kTrackingErrorMetric, kFailureMetric, kNumHumanoidMetrics };

enum HumanoidVariable {
  kHumanoidCommand,
  kHumanoidBaseLinVel,
  kHumanoidBaseAngVel,
  kHumanoidNonflatBaseOrientation,
  kHumanoidBaseHeightDiff,
  kHumanoidTorques,
  kHumanoidHipPosDeviation,
  kHumanoidKneePosDeviation,
  kHumanoidJointVel,
  kHumanoidJointAcc,
  kHumanoidIsAlive,
  kNumHumanoidVariables
};

// Observation fields (Isaac Lab's policy observation, in its order).
enum HumanoidObsField {
  kHumanoidObsBaseAngVel,
  kHumanoidObsProjectedGravity,
  kHumanoidObsVelocityCommands,
  kHumanoidObsJointPos,
  kHumanoidObsJointVel,
  kHumanoidObsActions,
  kNumHumanoidObsFields
};

}  // namespace curricullm
