// The `humanoid-velocity` env on Bullet: actuation, standing, terminations, commands, safety
// terms, metrics, the human reward and determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <vector>

#include "core/batch_env.h"
#include "kernels/reward_kernel.h"
#include "robots/humanoid_env.h"
#include "robots/humanoid_spec.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

constexpr float kPi = static_cast<float>(M_PI);
constexpr int kJoints = kHumanoidJoints;
const std::string kBerkeleyUrdf =
    std::string(CURRICULLM_SOURCE_DIR) + "/../shared/reference/berkeley_humanoid.urdf";

// A PD stiff enough to hold the robot up without a policy (every joint kp 100 N m/rad), with
// enough solver iterations for such stiff rows, and a gentler reset (20% of the official widths).
HumanoidConfig holding_config() {
  HumanoidConfig c;
  for (HumanoidActuator& a : c.actuators) a.kp = 150, a.kd = 10, a.effort = 100;
  c.solver_iterations = 30;
  c.reset_noise = 0.2f;
  return c;
}

std::unique_ptr<BatchEnv> humanoid_batch(int n, ThreadPool& pool, uint64_t seed, int block,
                                         const HumanoidConfig& config = {}) {
  return std::make_unique<BatchEnv>(std::make_unique<HumanoidEnv>(n, nullptr, config), pool,
                                    BatchConfig{seed, block});
}

HumanoidEnv& env_of(BatchEnv& batch) {
  return static_cast<HumanoidEnv&>(batch.instances());
}

// Steps `steps` times with zero action; true for env i if it never finished an episode and ends
// upright with the torso above 0.4 m.
std::vector<bool> stands_with_zero_action(BatchEnv& batch, int steps) {
  const int n = batch.num_envs();
  std::vector<float> zero(static_cast<size_t>(n) * kJoints, 0.0f);
  std::vector<bool> ok(n, true);
  for (int s = 0; s < steps; ++s) {
    batch.step(zero);
    for (int i = 0; i < n; ++i) ok[i] = ok[i] && !batch.done(i);
  }
  for (int i = 0; i < n; ++i) {
    const HumanoidState& st = env_of(batch).state(i);
    ok[i] = ok[i] && st.position.z() > 0.4f && st.projected_gravity.z() < -0.9f;
  }
  return ok;
}

TEST(Humanoid, HoldingPdKeepsZeroActionRobotsStanding) {
  ThreadPool pool(2);
  auto batch = humanoid_batch(100, pool, 11, 10, holding_config());
  batch->reset();
  std::vector<bool> ok = stands_with_zero_action(*batch, 100);  // 2 s
  int standing = static_cast<int>(std::count(ok.begin(), ok.end(), true));
  EXPECT_GE(standing, 95);
}

TEST(Humanoid, OfficialPdCannotHoldTheRobotWithoutAPolicy) {
  // With the paper's gains (knee kp 15, ankle kp 1) the weight bends the knees and the robot
  // topples within about a second, even from rest: standing is the policy's job.
  ThreadPool pool(2);
  HumanoidConfig at_rest;
  at_rest.reset_noise = 0;
  auto batch = humanoid_batch(8, pool, 3, 8, at_rest);
  batch->reset();
  std::vector<float> zero(8 * kJoints, 0.0f);
  for (int s = 0; s < 10; ++s) batch->step(zero);
  for (int i = 0; i < 8; ++i) {
    const HumanoidState& st = env_of(*batch).state(i);
    EXPECT_GT(st.q[6] - kHumanoidDefaultPose[6], 0.2f) << "left knee of env " << i;
    // The knee holds the weight with a PD torque of about kp * deflection (kp 15).
    EXPECT_LT(st.torque[6], -3.0f);
  }
  std::vector<bool> ok = stands_with_zero_action(*batch, 90);
  for (int i = 0; i < 8; ++i) {
    EXPECT_FALSE(ok[i]) << "env " << i;
    EXPECT_EQ(humanoid_velocity_spec().cause_name(batch->last_episode(i).cause), "torso_contact");
  }
}

TEST(Humanoid, PdDrivesAJointTowardItsTargetWithinItsEffort) {
  HumanoidConfig config;
  config.reset_noise = 0;
  // LR_KFE: so stiff, and with so heavy a rotor, that it pushes at its 30 N m bound all step.
  config.actuators[7].kp = 1000;
  config.actuators[7].armature = 10;
  HumanoidEnv env(1, nullptr, config);
  Rng rng(1, 0);
  GoalRanges goals = humanoid_velocity_spec().target_ranges();
  env.reset(0, rng, goals);
  // In the air (free fall: no contact, gravity moves every part alike).
  env.place_base(0, btQuaternion::getIdentity(), btVector3(0, 0, 2));
  float action[kJoints] = {};
  action[6] = 1.0f;  // LL_KFE target: default + 0.5
  action[7] = 1.0f;  // LR_KFE, stiff
  const float target = kHumanoidDefaultPose[6] + 0.5f;
  float before = env.state(0).q[6];
  env.step(0, action, rng, goals);
  const HumanoidState& s1 = env.state(0);
  EXPECT_GT(s1.torque[6], 0.0f);
  EXPECT_GT(s1.qd[6], 0.0f);
  // The PD is clipped to the 30 N m effort; the knee's friction (<= 0.8 N m + 0.02 v) comes off.
  EXPECT_LE(s1.torque[7], 30.0f);
  EXPECT_GT(s1.torque[7], 29.0f);
  for (int s = 0; s < 9; ++s) env.step(0, action, rng, goals);  // 0.2 s in all
  const HumanoidState& s10 = env.state(0);
  EXPECT_LT(std::fabs(s10.q[6] - target), 0.3f * std::fabs(before - target));
  EXPECT_LE(s10.torque[7], 30.0f);
  EXPECT_GT(s10.torque[7], 29.0f);
  EXPECT_GT(s10.q[7], kHumanoidDefaultPose[7]);
  // Undriven joints stay near their targets (the default pose).
  for (int k : {0, 1, 4, 5}) EXPECT_LT(std::fabs(s10.q[k] - kHumanoidDefaultPose[k]), 0.05f) << k;
}

// LL_FFE in the air under a constant action (a = 1 in env 0, 6 in env 1): the actuator's output
// after the first step and how far the joint moves in 0.1 s.
struct AnkleResponse {
  float torque[2];
  float moved[2];
};
AnkleResponse ankle_response(JointFriction friction) {
  ThreadPool pool(1);
  HumanoidConfig config;
  config.reset_noise = 0;
  config.friction = friction;
  auto batch = humanoid_batch(2, pool, 5, 2, config);
  batch->reset();
  for (int i = 0; i < 2; ++i)  // in the air: no contact, gravity moves every part alike
    env_of(*batch).place_base(i, btQuaternion::getIdentity(), btVector3(3.0f * i, 0, 2));
  std::vector<float> actions(2 * kJoints, 0.0f);
  actions[8] = 1.0f;            // env 0, LL_FFE: 0.5 N m
  actions[kJoints + 8] = 6.0f;  // env 1, LL_FFE: 3 N m
  AnkleResponse r{};
  float start[2];
  for (int i = 0; i < 2; ++i) start[i] = env_of(*batch).state(i).q[8];
  batch->step(actions);
  for (int i = 0; i < 2; ++i) r.torque[i] = env_of(*batch).state(i).torque[8];
  for (int s = 1; s < 5; ++s) batch->step(actions);  // 0.1 s in all
  for (int i = 0; i < 2; ++i) r.moved[i] = env_of(*batch).state(i).q[8] - start[i];
  return r;
}

TEST(Humanoid, AnkleActionsPastOneOvercomeTheAnklesStaticFriction) {
  // The ankles' PD (kp 1 N m/rad, scale 0.5) at |a| = 1 gives 0.5 N m, under their 1 N m
  // static friction. Isaac Lab passes actions unclipped, so the batch must too (EnvSpec::
  // action_bound), or the ankles could not push past it.
  EXPECT_EQ(humanoid_velocity_spec().action_bound, 100.0f);
  // The continuous model (kImplicit): the actuator's output is the PD minus friction (at most
  // 0.5 N m at a = 1, about 2 at a = 6); under the static friction the ankle creeps at the
  // tanh's slope; past it, it moves.
  const AnkleResponse implicit = ankle_response(JointFriction::kImplicit);
  EXPECT_LT(implicit.torque[0], 0.5f);
  EXPECT_GT(implicit.torque[1], 1.5f);
  EXPECT_GT(implicit.moved[0], 0.0f);
  EXPECT_LT(implicit.moved[0], 0.02f);
  EXPECT_GT(implicit.moved[1], 0.5f);
  // Isaac Lab's explicit friction (the default): its substep-to-substep chatter lets the ankle
  // under its static friction move several times as far; past it, both move alike. (Measured:
  // 0.0053 / 0.718 rad implicit, 0.0228 / 0.796 rad explicit at a = 1 / 6.)
  const AnkleResponse explicit_ = ankle_response(JointFriction::kExplicit);
  EXPECT_GT(explicit_.moved[0], 3 * implicit.moved[0]);
  EXPECT_GT(explicit_.moved[1], 0.5f);
  EXPECT_LT(std::fabs(explicit_.moved[1] - implicit.moved[1]), 0.2f * implicit.moved[1]);
}

TEST(Humanoid, KnockedOverRobotTerminatesByTorsoContact) {
  ThreadPool pool(1);
  auto batch = humanoid_batch(2, pool, 1, 2);
  batch->reset();
  // Env 1 lies on its side: torso turned 90 deg about x, its box (half width 0.125 m) touching
  // the ground.
  env_of(*batch).place_base(1, btQuaternion(btVector3(1, 0, 0), kPi / 2), btVector3(0, 0, 0.1f));
  batch->step(std::vector<float>(2 * kJoints, 0.0f));
  EXPECT_FALSE(batch->terminated()[0])
      << humanoid_velocity_spec().cause_name(batch->last_episode(0).cause);
  ASSERT_TRUE(batch->terminated()[1]);
  const EpisodeRecord& r = batch->last_episode(1);
  EXPECT_EQ(humanoid_velocity_spec().cause_name(r.cause), "torso_contact");
  EXPECT_EQ(r.length, 1);
  ASSERT_EQ(humanoid_velocity_spec().metric_names.size(), 2u);
  EXPECT_EQ(batch->last_metrics(1)[1], 1.0f);  // failure: shorter than 2 s
  // The state of the terminating step (what the reward kernel sees) says it is over.
  HumanoidEnv env(1);
  Rng rng(1, 0);
  GoalRanges goals = humanoid_velocity_spec().target_ranges();
  env.reset(0, rng, goals);
  env.place_base(0, btQuaternion(btVector3(1, 0, 0), kPi / 2), btVector3(0, 0, 0.1f));
  float zero[kJoints] = {};
  env.step(0, zero, rng, goals);
  const Schema& schema = humanoid_velocity_spec().schema;
  ColumnStore cols(schema.num_columns(), 1);
  StateRow row(cols, schema, 0);
  env.write_state(0, row);
  EXPECT_EQ(cols.at(schema.column_of("is_alive"), 0), 0.0f);
  EXPECT_EQ(env.status(0).cause, kFirstEnvCause);  // torso_contact
  EXPECT_TRUE(env.state(0).torso_contact);
}

TEST(Humanoid, TrackingTerminationsFireOnTime) {
  // Robots held standing by a stiff PD never move: a 1.5 m/s command drifts out after 3 s
  // (|0 - 1.5 t| > 0.5 t), a 0.4 m/s one does not (0.4 t < 0.5 t); a fixed heading target ends
  // the episode after 5 s exactly where the random start heading is more than 45 deg off.
  ThreadPool pool(2);
  HumanoidConfig config = holding_config();
  config.reset_noise = 0;
  auto batch = humanoid_batch(16, pool, 5, 8, config);
  const float heading = 1.0f;
  batch->set_groups({{8, nullptr, {{1.5f, 0, heading}, {1.5f, 0, heading}}},
                     {8, nullptr, {{0.4f, 0, heading}, {0.4f, 0, heading}}}});
  batch->reset();
  std::vector<float> start_heading(16);
  for (int i = 0; i < 16; ++i) start_heading[i] = env_of(*batch).state(i).heading;
  std::vector<float> zero(16 * kJoints, 0.0f);
  std::vector<int> ended(16, 0);
  for (int s = 1; s <= 260; ++s) {
    batch->step(zero);
    for (int i = 0; i < 16; ++i)
      if (batch->done(i) && !ended[i]) ended[i] = s;
  }
  const EnvSpec& spec = humanoid_velocity_spec();
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(ended[i], 151) << "env " << i;
    EXPECT_EQ(spec.cause_name(batch->last_episode(i).cause), "velocity_tracking");
  }
  int heading_ends = 0;
  for (int i = 8; i < 16; ++i) {
    float off = std::fabs(std::remainder(heading - start_heading[i], 2 * kPi));
    if (std::fabs(off - kPi / 4) < 0.1f) continue;  // too close to call
    if (off > kPi / 4) {
      EXPECT_EQ(ended[i], 251) << "env " << i << " off by " << off;
      EXPECT_EQ(spec.cause_name(batch->last_episode(i).cause), "heading_tracking");
      ++heading_ends;
    } else {
      EXPECT_EQ(ended[i], 0) << "env " << i << " off by " << off;
    }
  }
  EXPECT_GE(heading_ends, 2);  // the seed gives both kinds
}

TEST(Humanoid, CommandsStayInsideGoalRanges) {
  ThreadPool pool(2);
  auto batch = humanoid_batch(32, pool, 2, 16);
  GoalRanges narrow{{-0.5f, 0.25f, -kPi / 4}, {0.5f, 0.5f, kPi / 4}};
  batch->set_groups({{16, nullptr, {}}, {16, nullptr, narrow}});
  batch->reset();
  HumanoidEnv& env = env_of(*batch);
  Rng rng(9, 0);
  std::vector<float> actions(32 * kJoints);
  int resets = 0;
  for (int s = 0; s < 80; ++s) {
    for (float& a : actions) a = rng.uniform(-1, 1);
    batch->step(actions);
    for (int i = 0; i < 32; ++i) {
      resets += batch->done(i);
      const GoalRanges& r = i < 16 ? humanoid_velocity_spec().target_ranges() : narrow;
      const float* c = env.command(i);
      EXPECT_GE(c[0], r.lo[0]);
      EXPECT_LE(c[0], r.hi[0]);
      EXPECT_GE(c[1], r.lo[1]);
      EXPECT_LE(c[1], r.hi[1]);
      EXPECT_GE(env.heading_target(i), r.lo[2]);
      EXPECT_LE(env.heading_target(i), r.hi[2]);
      // Heading mode: yaw rate = clip(0.5 * wrapped heading error, +-0.5).
      float error = std::remainder(env.heading_target(i) - env.state(i).heading, 2 * kPi);
      EXPECT_NEAR(c[2], std::clamp(0.5f * error, -0.5f, 0.5f), 1e-5f);
    }
  }
  EXPECT_GT(resets, 32);  // random actions topple the robots: commands were redrawn
}

TEST(Humanoid, ObservationAndSchemaFollowTheState) {
  ThreadPool pool(1);
  auto batch = humanoid_batch(2, pool, 4, 2);
  batch->reset();
  Rng rng(2, 0);
  std::vector<float> actions(2 * kJoints);
  for (float& a : actions) a = rng.uniform(-1, 1);
  batch->step(actions);
  const HumanoidEnv& env = env_of(*batch);
  const Schema& schema = humanoid_velocity_spec().schema;
  for (int i = 0; i < 2; ++i) {
    if (batch->done(i)) continue;
    const HumanoidState& s = env.state(i);
    const ObsLayout& layout = humanoid_velocity_spec().obs;
    const float* obs = batch->obs() + i * layout.dim();
    const int joint_pos = layout.offset_of("joint_pos");
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(obs[layout.offset_of("base_ang_vel") + k], s.ang_vel_body[k]);
      EXPECT_EQ(obs[layout.offset_of("projected_gravity") + k], s.projected_gravity[k]);
      EXPECT_EQ(obs[layout.offset_of("velocity_commands") + k], env.command(i)[k]);
    }
    for (int j = 0; j < kJoints; ++j) {
      EXPECT_EQ(obs[joint_pos + j], s.q[j] - kHumanoidDefaultPose[j]);
      EXPECT_EQ(obs[layout.offset_of("joint_vel") + j], s.qd[j]);
      EXPECT_EQ(obs[layout.offset_of("actions") + j], actions[i * kJoints + j]);
    }
    const ColumnStore& cols = batch->state();
    auto column = [&](const char* name, int k) { return cols.at(schema.column_of(name) + k, i); };
    EXPECT_FLOAT_EQ(column("command", 0), 1.5f * env.command(i)[0]);
    EXPECT_FLOAT_EQ(column("command", 2), 0.3f * env.command(i)[2]);
    EXPECT_FLOAT_EQ(column("base_lin_vel", 1), 1.5f * s.lin_vel_body.y());
    EXPECT_FLOAT_EQ(column("base_ang_vel", 2), 0.3f * s.ang_vel_body.z());
    const btVector3& g = s.projected_gravity;
    EXPECT_FLOAT_EQ(column("nonflat_base_orientation", 0), 5 * (g.x() * g.x() + g.y() * g.y()));
    EXPECT_FLOAT_EQ(column("base_height_diff", 0), s.position.z() - 0.515f);
    EXPECT_FLOAT_EQ(column("torques", 3), 3e-3f * s.torque[3]);
    EXPECT_FLOAT_EQ(column("hip_pos_deviation", 5), 0.3f * obs[joint_pos + 5]);
    EXPECT_FLOAT_EQ(column("knee_pos_deviation", 1), 0.1f * obs[joint_pos + 7]);
    EXPECT_FLOAT_EQ(column("joint_vel", 11), 0.1f * s.qd[11]);
    EXPECT_FLOAT_EQ(column("joint_acc", 0), 0.01f * s.qdd[0]);
    EXPECT_EQ(column("is_alive", 0), 1.0f);
  }
}

TEST(Humanoid, SafetyTermsAndBonus) {
  HumanoidConfig config;
  config.reset_noise = 0;
  config.actuators[2].kp = 100;  // LL_HAA: reaches its target despite friction
  HumanoidEnv env(1, nullptr, config);
  Rng rng(3, 0);
  // |cmd_xy| = 1 m/s, so touchdowns earn air time.
  GoalRanges goals{{1, 0, 0}, {1, 0, 0}};
  env.reset(0, rng, goals);
  // In the air: no contacts. Drive LL_HAA to 0.603 rad, past its soft upper limit
  // (0.95 * 35 deg = 0.580 rad) but inside the hard one (35 deg).
  env.place_base(0, btQuaternion::getIdentity(), btVector3(0, 0, 3));
  float a1[kJoints] = {}, a2[kJoints] = {};
  a1[2] = 1.0f;
  for (int s = 0; s < 10; ++s) env.step(0, a1, rng, goals);
  a2[2] = 1.0f;
  a2[0] = 0.5f;
  env.step(0, a2, rng, goals);
  const HumanoidSafetyTerms& t = env.safety_terms(0);
  EXPECT_FLOAT_EQ(t.action_rate, 0.25f);
  EXPECT_EQ(t.undesired_contacts, 0.0f);
  EXPECT_EQ(t.feet_slide, 0.0f);
  EXPECT_EQ(t.feet_air_time, 0.0f);
  float soft_upper = 0.95f * 35 * kPi / 180;
  float q = env.state(0).q[2];
  EXPECT_GT(q, soft_upper + 0.01f);
  EXPECT_NEAR(t.joint_pos_limits, q - soft_upper, 1e-6f);
  EXPECT_FLOAT_EQ(env.reward_bonus(0), -0.01f * 0.25f - 1.0f * t.joint_pos_limits);

  // Drop from 0.3 m: both feet touch down after ~0.25 s + the time since the reset.
  env.reset(0, rng, goals);
  btVector3 p = env.state(0).position;
  env.place_base(0, btQuaternion::getIdentity(), p + btVector3(0, 0, 0.3f));
  float zero[kJoints] = {};
  float air = 0, air_time_terms = 0;
  int landed_step = -1;
  for (int s = 0; s < 25 && landed_step < 0; ++s) {
    env.step(0, zero, rng, goals);
    air += 0.02f;
    if (env.safety_terms(0).feet_air_time != 0) {
      landed_step = s;
      air_time_terms = env.safety_terms(0).feet_air_time;
    }
  }
  ASSERT_GE(landed_step, 0) << "no touchdown";
  // One or both feet landed, each with (air time - 0.2) s, air time within this step.
  EXPECT_GT(air_time_terms, 0.0f);
  EXPECT_LE(air_time_terms, 2 * (air - 0.2f) + 1e-4f);
  EXPECT_GE(air_time_terms, air - 0.02f - 0.2f - 1e-4f);
  EXPECT_TRUE(env.state(0).foot_contact[0] || env.state(0).foot_contact[1]);
}

TEST(Humanoid, EpisodeMetricsSummariseTheEpisode) {
  HumanoidEnv env(1);
  Rng rng(8, 0);
  GoalRanges goals = humanoid_velocity_spec().target_ranges();
  float zero[kJoints] = {};
  for (int length : {50, 100}) {
    env.reset(0, rng, goals);
    double sum = 0;
    for (int s = 0; s < length; ++s) {
      env.step(0, zero, rng, goals);
      float ex = env.command(0)[0] - env.state(0).lin_vel_body.x();
      float ey = env.command(0)[1] - env.state(0).lin_vel_body.y();
      sum += std::sqrt(ex * ex + ey * ey);
    }
    float metrics[2];
    env.episode_metrics(0, metrics);
    const int tracking = metric_index(env.spec(), "tracking_error");
    const int failure = metric_index(env.spec(), "failure");
    EXPECT_NEAR(metrics[tracking], sum / length, 1e-6) << "tracking error, length " << length;
    EXPECT_GT(metrics[tracking], 0.0f);
    EXPECT_EQ(metrics[failure], length < 100 ? 1.0f : 0.0f) << "failure, length " << length;
  }
  EXPECT_EQ(humanoid_velocity_spec().metric_names,
            (std::vector<std::string>{"tracking_error", "failure"}));
}

TEST(Humanoid, HumanRewardIsTheOfficialBaseTerms) {
  const Schema& schema = humanoid_velocity_spec().schema;
  ColumnStore cols(schema.num_columns(), 1);
  StateRow row(cols, schema, 0);
  const float command[3] = {1.0f, -0.5f, 0.2f}, lin[3] = {0.6f, -0.3f, 0.1f},
              ang[3] = {0.2f, -0.1f, 0.05f};
  row.set(kHumanoidCommand, command);
  row.set(kHumanoidBaseLinVel, lin);
  row.set(kHumanoidBaseAngVel, ang);
  row.set(kHumanoidNonflatBaseOrientation, 0.04f);
  row.set(kHumanoidBaseHeightDiff, -0.02f);
  float torques[12], hips[6] = {0.1f, -0.2f, 0.05f, 0.0f, 0.3f, -0.3f}, knees[2] = {0.2f, -0.1f};
  for (int k = 0; k < 12; ++k) torques[k] = 0.5f * k - 2;
  row.set(kHumanoidTorques, torques);
  row.set(kHumanoidHipPosDeviation, hips);
  row.set(kHumanoidKneePosDeviation, knees);
  row.set(kHumanoidIsAlive, 1.0f);
  double torque_sq = 0;
  for (float t : torques) torque_sq += double(t) * t;
  // Both Table I rows share these terms (facts 7.8 / 7.8b) ...
  const double shared = 1.0 * std::exp(-(0.4 * 0.4 + 0.2 * 0.2) / 0.25)  // track lin
                        + 0.5 * std::exp(-(0.15 * 0.15) / 0.25)          // track yaw
                        - 2.0 * 0.1 * 0.1                                // lin_vel_z
                        - 0.05 * (0.2 * 0.2 + 0.1 * 0.1)                 // ang_vel_xy
                        - 0.1 * (0.1 + 0.2 + 0.05 + 0.0)                 // HR, HAA
                        - 0.01 * (0.2 + 0.1)                             // knees
                        - 5.0 * (0.04 / 5);                              // flat
  // ... and differ in the alive term and the torque weight (the flat config's -2.5e-5).
  float reward = 0, reward_alive = 0;
  builtin_reward_kernel("humanoid_human")(cols, 0, 1, &reward);
  builtin_reward_kernel("humanoid_human_alive")(cols, 0, 1, &reward_alive);
  EXPECT_NEAR(reward, shared - 2.5e-5 * torque_sq, 2e-5);
  EXPECT_NEAR(reward_alive, 1.0 + shared - 1e-5 * torque_sq, 2e-5);
  EXPECT_EQ(humanoid_velocity_spec().human_reward, "humanoid_human");
  EXPECT_EQ(humanoid_velocity_spec().human_task, "velocity");
  // ... on the official task's command ranges (facts 7.8b); other envs train on their targets.
  const GoalRanges human = humanoid_velocity_spec().human_ranges();
  EXPECT_EQ(human.lo, (std::vector<float>{-1, -1, -kPi}));
  EXPECT_EQ(human.hi, (std::vector<float>{1, 1, kPi}));
  EXPECT_EQ(humanoid_velocity_spec().target_ranges().hi, (std::vector<float>{2, 2, kPi}));
  EXPECT_EQ(find_env_spec("ant").human_ranges().hi, find_env_spec("ant").target_ranges().hi);
  EXPECT_EQ(humanoid_velocity_spec().human_alive_reward, "humanoid_human_alive");
}

// The "Human reward" row's env task (facts 7.8b): robots held standing never end by tracking
// (timeout and torso contact only), joint_pos_limits costs nothing, the yaw-rate command runs
// to +-1 rad/s and the command is drawn again every 500 steps.
TEST(Humanoid, VelocityTaskHasOnlyTimeoutAndTorsoContactAndResamplesCommands) {
  ThreadPool pool(2);
  HumanoidConfig config = holding_config();
  config.reset_noise = 0;
  config.task = HumanoidTask::kVelocity;
  config.pushes = false;  // the first push may come at 10 s
  auto batch = humanoid_batch(8, pool, 5, 8, config);
  // The first command is fixed by the first reset's draw; a wide heading range gives yaw rates
  // beyond the curriculum task's 0.5 rad/s.
  const GoalRanges goals{{1.5f, -1.0f, -kPi}, {2.0f, 1.0f, kPi}};
  batch->set_groups({{8, nullptr, goals}});
  batch->reset();
  HumanoidEnv& env = env_of(*batch);
  std::vector<float> zero(8 * kJoints, 0.0f);
  std::vector<std::array<float, 3>> first(8);
  for (int i = 0; i < 8; ++i)
    first[i] = {env.command(i)[0], env.command(i)[1], env.heading_target(i)};
  bool yaw_beyond_half = false;
  for (int s = 1; s <= 501; ++s) {
    batch->step(zero);
    for (int i = 0; i < 8; ++i) {
      ASSERT_FALSE(batch->done(i)) << "env " << i << " ended at step " << s;
      float error = std::remainder(env.heading_target(i) - env.state(i).heading, 2 * kPi);
      EXPECT_NEAR(env.command(i)[2], std::clamp(0.5f * error, -1.0f, 1.0f), 1e-5f);
      yaw_beyond_half = yaw_beyond_half || std::fabs(env.command(i)[2]) > 0.5f;
      const bool same = env.command(i)[0] == first[i][0] && env.command(i)[1] == first[i][1] &&
                        env.heading_target(i) == first[i][2];
      EXPECT_EQ(same, s < 501) << "env " << i << " step " << s;  // redrawn as step 501 starts
    }
  }
  EXPECT_TRUE(yaw_beyond_half);
  // joint_pos_limits: the curriculum task charges the soft-limit excess, the velocity task not.
  for (HumanoidTask task : {HumanoidTask::kCurriculum, HumanoidTask::kVelocity}) {
    HumanoidConfig c;
    c.reset_noise = 0;
    c.actuators[2].kp = 100;
    c.task = task;
    HumanoidEnv one(1, nullptr, c);
    Rng rng(3, 0);
    GoalRanges g{{1, 0, 0}, {1, 0, 0}};
    one.reset(0, rng, g);
    one.place_base(0, btQuaternion::getIdentity(), btVector3(0, 0, 3));
    float a[kJoints] = {};
    a[2] = 1.0f;
    for (int s = 0; s < 11; ++s) one.step(0, a, rng, g);
    const HumanoidSafetyTerms& t = one.safety_terms(0);
    ASSERT_GT(t.joint_pos_limits, 0.01f);
    EXPECT_FLOAT_EQ(one.reward_bonus(0), task == HumanoidTask::kVelocity
                                             ? -0.01f * t.action_rate
                                             : -0.01f * t.action_rate - t.joint_pos_limits);
  }
  EXPECT_NE(make_env("humanoid-velocity", 2, EnvOptions{"", "velocity"}), nullptr);
  auto task_error = [](const std::string& env, const std::string& task) {
    try {
      make_env(env, 1, EnvOptions{"", task});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(task_error("humanoid-velocity", "flat"),
            "env 'humanoid-velocity' has no task 'flat' (other tasks: velocity)");
  EXPECT_EQ(task_error("ant", "velocity"),
            "env 'ant' has no task 'velocity' (it runs its own task only)");
}

std::vector<float> humanoid_rollout(int threads, int block) {
  ThreadPool pool(threads);
  auto batch = humanoid_batch(24, pool, 21, block);
  batch->set_reward(builtin_reward_kernel("humanoid_human").fn());
  batch->reset();
  Rng rng(4, 0);
  std::vector<float> actions(24 * kJoints), out;
  for (int s = 0; s < 80; ++s) {
    for (float& a : actions) a = rng.uniform(-1, 1);
    batch->step(actions);
    out.insert(out.end(), batch->obs(), batch->obs() + 24 * batch->obs_dim());
    out.insert(out.end(), batch->reward(), batch->reward() + 24);
    for (int i = 0; i < 24; ++i) out.push_back(batch->terminated()[i] + 2 * batch->truncated()[i]);
  }
  for (int i = 0; i < 24; ++i) out.push_back(batch->last_metrics(i)[0]);
  return out;
}

TEST(Humanoid, DeterministicAcrossThreadsAndBlockSizes) {
  std::vector<float> base = humanoid_rollout(1, 4);
  std::vector<float> two = humanoid_rollout(2, 4);
  std::vector<float> big = humanoid_rollout(2, 24);
  ASSERT_EQ(base.size(), two.size());
  EXPECT_TRUE(base == two);
  EXPECT_TRUE(base == big);
}

TEST(Humanoid, RobotUrdfOption) {
  // A URDF without the humanoid's joints is refused, naming what is missing.
  std::string arm = std::string(CURRICULLM_SOURCE_DIR) + "/tests/data/test_arm.urdf";
  try {
    make_env("humanoid-velocity", 2, {arm, ""});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "humanoid-velocity: robot 'test_arm' lacks the joint(s) LL_HR, LR_HR, LL_HAA, "
              "LR_HAA, LL_HFE, LR_HFE, LL_KFE, LR_KFE, LL_FFE, LR_FFE, LL_FAA, LR_FAA");
  }
  try {
    make_env("ant", 2, {arm, ""});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "env 'ant' has a built-in robot only (--robot-urdf is not supported)");
  }
  if (!std::ifstream(kBerkeleyUrdf).good())
    GTEST_SKIP() << kBerkeleyUrdf << " is absent (shared/reference is not on this machine)";
  // The original URDF behaves like the built-in model (same physics up to the facts' rounding).
  ThreadPool pool(1);
  BatchEnv from_urdf(make_env("humanoid-velocity", 4, {kBerkeleyUrdf, ""}), pool,
                     BatchConfig{6, 4});
  BatchEnv builtin(make_env("humanoid-velocity", 4), pool, BatchConfig{6, 4});
  from_urdf.reset();
  builtin.reset();
  std::vector<float> zero(4 * kJoints, 0.0f);
  float max_diff = 0;
  for (int s = 0; s < 15; ++s) {
    from_urdf.step(zero);
    builtin.step(zero);
    for (int k = 0; k < 4 * 45; ++k)
      max_diff = std::max(max_diff, std::fabs(from_urdf.obs()[k] - builtin.obs()[k]));
  }
  EXPECT_LT(max_diff, 0.05f);
}

}  // namespace
}  // namespace curricullm
