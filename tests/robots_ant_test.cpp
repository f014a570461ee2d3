// The `ant` env on Bullet: sanity of the physics and of the env contract.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "core/batch_env.h"
#include "kernels/reward_kernel.h"
#include "robots/ant_env.h"
#include "robots/registry.h"
#include "tests/support/thrown_text.h"

namespace curricullm {
namespace {

TEST(AntBody, MassMatchesMujoco) {
  // ant_facts.md section 3.4: 0.910880 kg from density 5.
  EXPECT_NEAR(AntBody::total_mass(), 0.910880f, 1e-4f);
}

TEST(Ant, ZeroActionSettlesInsideHealthyRange) {
  // MuJoCo's Ant comes to rest at z = 0.3725 m with every ankle on its 30 deg limit
  // (ant_facts.md section 4); ours must settle to that pose too, and stop moving.
  ThreadPool pool(1);
  BatchEnv batch(make_env("ant", 4), pool, BatchConfig{3, 4});
  batch.reset();
  std::vector<float> zero(4 * 8, 0.0f);
  for (int s = 0; s < 200; ++s) {  // 10 s
    batch.step(zero);
    for (int i = 0; i < 4; ++i) ASSERT_FALSE(batch.terminated()[i]) << "step " << s << " env " << i;
  }
  const Schema& schema = ant_spec().schema;
  int height = schema.column_of("base_height"), lin_vel = schema.column_of("base_lin_vel");
  int joint_pos = schema.column_of("joint_pos"), joint_vel = schema.column_of("joint_vel");
  float vel_scale = schema.variables()[schema.find("joint_vel")].scale(0);
  // With the drive rows (10 PGS iterations) the ankles give way on landing and the ant rests as
  // MuJoCo's does. The armature model (the same equations solved exactly, kArmature) is carried
  // onto steeper legs by the rotors' momentum at landing, where friction holds them: as MuJoCo's
  // 0.55 m at 1 s, but it sinks toward the 30 deg pose far more slowly (0.60 m at 10 s).
  const bool armature = kDefaultAntJointRows == JointRows::kArmature;
  for (int i = 0; i < 4; ++i) {
    float z = batch.state().at(height, i);
    EXPECT_GT(z, 0.30f) << i;
    EXPECT_LT(z, armature ? 0.65f : 0.45f) << i;
    for (int k = 0; k < 3; ++k) EXPECT_LT(std::fabs(batch.state().at(lin_vel + k, i)), 0.02f);
    for (int j = 1; j < 8; j += 2) {  // ankles near their 30 deg limit, or inside [30, 70] deg
      float ankle = std::fabs(batch.state().at(joint_pos + j, i));
      if (armature)
        EXPECT_TRUE(ankle > 29 * M_PI / 180 && ankle < 71 * M_PI / 180) << j << ": " << ankle;
      else
        EXPECT_NEAR(ankle, 30 * M_PI / 180, 0.1) << j;
    }
    float speed = 0;
    for (int j = 0; j < 8; ++j) speed += std::fabs(batch.state().at(joint_vel + j, i) / vel_scale);
    // (the armature model is still sinking, as MuJoCo's is at 10 s: 0.13-0.24 rad/s in all)
    EXPECT_LT(speed, armature ? 0.3f : 0.1f)
        << "joint speeds still sum to " << speed << " rad/s in env " << i;
  }
}

// Bit-for-bit equality of two states (memcmp: a float that differs in its last bit differs).
bool same_bits(const AntState& a, const AntState& b) {
  auto eq = [](const auto& x, const auto& y) { return std::memcmp(&x, &y, sizeof(x)) == 0; };
  return eq(a.position, b.position) && eq(a.orientation, b.orientation) &&
         eq(a.lin_vel_world, b.lin_vel_world) && eq(a.ang_vel_world, b.ang_vel_world) &&
         eq(a.joint_pos, b.joint_pos) && eq(a.joint_vel, b.joint_vel);
}

TEST(AntBody, OneBodyJointRowsMoveTheAntAsBulletsOwnRows) {
  // The drives and limits build their rows with the body on one side only (robots/bullet_world.h);
  // under random torques, with falls and resets, contacts and limit hits, the ant must follow
  // Bullet's own two-sided rows to the last bit.
  BulletWorld one_world(kAntErp), two_world(kAntErp);
  one_world.add_static(&shared_floor_shape(), btTransform::getIdentity(), 1);
  two_world.add_static(&shared_floor_shape(), btTransform::getIdentity(), 1);
  AntBody one(one_world, JointRows::kOneBody), two(two_world, JointRows::kBulletTwoBody);
  Rng reset_one(1, 0), reset_two(1, 0), actions(7, 0);
  one.reset(reset_one, 0, 0, 0.1f);
  two.reset(reset_two, 0, 0, 0.1f);
  int resets = 0, steps_at_a_limit = 0, steps_with_contacts = 0;
  for (int step = 0; step < 3000; ++step) {
    float action[kAntJoints];
    for (float& a : action) a = actions.uniform(-1, 1);
    one.step(action);
    two.step(action);
    AntState a = one.read(), b = two.read();
    ASSERT_TRUE(same_bits(a, b)) << "step " << step << ": z " << a.position.z() << " vs "
                                 << b.position.z();
    if (std::fabs(std::fabs(a.joint_pos[1]) - float(30 * M_PI / 180)) < 0.01f) ++steps_at_a_limit;
    btDispatcher* dispatcher = one_world.world().getDispatcher();
    for (int m = 0; m < dispatcher->getNumManifolds(); ++m)
      if (dispatcher->getManifoldByIndexInternal(m)->getNumContacts() > 0) {
        ++steps_with_contacts;
        break;
      }
    if (a.position.z() < kAntHealthyZMin || a.projected_gravity.z() > 0 || step % 600 == 599) {
      one.reset(reset_one, 0, 0, 0.1f);
      two.reset(reset_two, 0, 0, 0.1f);
      ++resets;
    }
  }
  // The comparison covered what the rows are for.
  EXPECT_GE(resets, 5);
  EXPECT_GT(steps_at_a_limit, 100);
  EXPECT_GT(steps_with_contacts, 1000);
}

TEST(Ant, PositiveHipTorqueTurnsTheHipPositive) {
  AntEnv env(1);
  Rng rng(1, 0);
  env.reset(0, rng, ant_spec().target_ranges());
  float before = env.body(0).read().joint_pos[0];  // hip_1
  float action[8] = {};
  action[2] = 0.5f;  // action 2 drives hip_1 (Gymnasium's action order)
  env.step(0, action, rng, ant_spec().target_ranges());  // 0.05 s, before the +30 deg limit
  AntState after = env.body(0).read();
  EXPECT_GT(after.joint_pos[0] - before, 0.05f);
  EXPECT_GT(after.joint_vel[0], 0.0f);
  EXPECT_FLOAT_EQ(after.torque[0], 75.0f);
  // The other hips were not driven and moved far less.
  EXPECT_LT(std::fabs(after.joint_pos[2]), std::fabs(after.joint_pos[0]));
}

TEST(Ant, FlippedAntTerminatesAsUnhealthy) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("ant", 2), pool, BatchConfig{1, 2});
  batch.reset();
  auto& env = static_cast<AntEnv&>(batch.instances());
  // Env 1 upside down, 0.4 m up (a healthy height: only the orientation test catches it).
  env.body(1).set_pose(btQuaternion(btVector3(1, 0, 0), float(M_PI)), 0.4f);
  batch.step(std::vector<float>(16, 0.0f));
  EXPECT_FALSE(batch.terminated()[0]);
  EXPECT_TRUE(batch.terminated()[1]);
  EXPECT_EQ(ant_spec().cause_name(batch.last_episode(1).cause), "unhealthy");
  EXPECT_EQ(batch.last_episode(1).length, 1);
  // Its metrics summarise the one step: |command_xy - velocity_xy| is a finite speed.
  ASSERT_EQ(ant_spec().metric_names.size(), 2u);
  EXPECT_TRUE(std::isfinite(batch.last_metrics(1)[0]));
  EXPECT_GE(batch.last_metrics(1)[0], 0.0f);
}

TEST(Ant, CommandsStayInsideGoalRanges) {
  ThreadPool pool(2);
  BatchEnv batch(make_env("ant", 64), pool, BatchConfig{2, 16});
  GoalRanges narrow{{-0.5f, 0.0f, -0.25f}, {0.5f, 0.0f, 0.25f}};
  batch.set_groups({{32, nullptr, {}}, {32, nullptr, narrow}});
  batch.reset();
  int cmd = ant_spec().schema.column_of("command");
  for (int i = 0; i < 64; ++i) {
    const GoalRanges& r = i < 32 ? ant_spec().target_ranges() : narrow;
    for (int k = 0; k < 3; ++k) {
      float c = batch.state().at(cmd + k, i);
      EXPECT_GE(c, r.lo[k]);
      EXPECT_LE(c, r.hi[k]);
    }
  }
}

std::vector<float> ant_rollout(int threads, int block) {
  ThreadPool pool(threads);
  BatchEnv batch(make_env("ant", 64), pool, BatchConfig{17, block});
  batch.set_reward(builtin_reward_kernel("ant_human").fn());
  batch.reset();
  Rng rng(3, 0);
  std::vector<float> actions(64 * 8), out;
  for (int s = 0; s < 200; ++s) {
    for (float& a : actions) a = rng.uniform(-1, 1);
    batch.step(actions);
    out.insert(out.end(), batch.obs(), batch.obs() + 64 * batch.obs_dim());
    out.insert(out.end(), batch.reward(), batch.reward() + 64);
    for (int i = 0; i < 64; ++i) out.push_back(batch.terminated()[i] + 2 * batch.truncated()[i]);
  }
  return out;
}

TEST(Ant, DeterministicAcrossThreadsAndBlockSizes) {
  std::vector<float> base = ant_rollout(1, 8);
  std::vector<float> two = ant_rollout(2, 8);
  std::vector<float> big = ant_rollout(2, 64);
  ASSERT_EQ(base.size(), two.size());
  EXPECT_TRUE(base == two);
  EXPECT_TRUE(base == big);
}

TEST(Registry, UnknownEnvAndBadCount) {
  try {
    make_env("humanoid-flying", 4);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("unknown env 'humanoid-flying' (known: ant", 0), 0u)
        << e.what();
  }
  try {
    make_env("ant", 0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "env 'ant': num_envs must be >= 1 (got 0)");
  }
}

TEST(Ant, HumanRewardPrefersTracking) {
  // Two envs with identical state except velocity: the one matching its command scores higher.
  const Schema& schema = ant_spec().schema;
  ColumnStore cols(schema.num_columns(), 2);
  int cmd = schema.column_of("command"), vel = schema.column_of("base_lin_vel");
  int alive = schema.column_of("is_alive"), grav = schema.column_of("projected_gravity");
  int joints = schema.column_of("joint_pos");
  for (int i = 0; i < 2; ++i) {
    cols.at(cmd, i) = 0.8f;
    cols.at(alive, i) = 1.0f;
    cols.at(grav + 2, i) = -1.0f;
    for (int leg = 0; leg < 4; ++leg) cols.at(joints + 2 * leg + 1, i) = 0.8727f;  // mid-range
  }
  cols.at(vel, 0) = 0.8f;
  cols.at(vel, 1) = 0.0f;
  float reward[2];
  builtin_reward_kernel("ant_human")(cols, 0, 2, reward);
  EXPECT_FLOAT_EQ(reward[0], 1.0f + 0.5f + 0.25f);
  EXPECT_LT(reward[1], reward[0] - 0.9f);
}

// The soft joint limits: 5 per rad past 90 % of a joint's half range, hips about 0 (+-30 deg),
// ankles about +-50 deg (their 30-70 deg stops on either side), nothing inside.
TEST(Ant, HumanRewardPenalisesJointsPastTheirSoftLimits) {
  const Schema& schema = ant_spec().schema;
  ColumnStore cols(schema.num_columns(), 4);
  int joints = schema.column_of("joint_pos"), alive = schema.column_of("is_alive");
  int grav = schema.column_of("projected_gravity");
  const float ankle_mid = 0.8727f;
  for (int i = 0; i < 4; ++i) {
    cols.at(alive, i) = 1.0f;
    cols.at(grav + 2, i) = -1.0f;
    for (int leg = 0; leg < 4; ++leg)
      cols.at(joints + 2 * leg + 1, i) = leg % 3 == 0 ? ankle_mid : -ankle_mid;
  }
  cols.at(joints + 1, 1) = 1.2217f;   // ankle 1 on its 70 deg stop: 0.0349 rad past 0.9 x 20 deg
  cols.at(joints + 4, 2) = -0.5236f;  // hip 3 on its -30 deg stop: 0.0524 rad past 27 deg
  cols.at(joints + 7, 3) = 0.6f;      // ankle 4 at 34 deg: inside
  float reward[4];
  builtin_reward_kernel("ant_human")(cols, 0, 4, reward);
  // Command 0 and velocity 0: both tracking terms are 1.
  EXPECT_FLOAT_EQ(reward[0], 1.75f);
  EXPECT_NEAR(reward[1], 1.75f - 5 * (1.2217f - ankle_mid - 0.9f * 0.3491f), 1e-5f);
  EXPECT_NEAR(reward[2], 1.75f - 5 * (0.5236f - 0.9f * 0.5236f), 1e-5f);
  EXPECT_FLOAT_EQ(reward[3], 1.75f);
}

// joint_past_limits: how far each joint is past 90 % of its range from the range's middle, 0
// inside; the env writes it for every joint after every step.
TEST(Ant, JointPastLimitsIsTheDistancePastTheSoftLimits) {
  const float deg = static_cast<float>(M_PI / 180);
  const float hip_soft = 0.9f * 30 * deg, ankle_middle = 50 * deg, ankle_soft = 0.9f * 20 * deg;
  EXPECT_FLOAT_EQ(ant_joint_past_soft_limit(0, 0.2f), 0.0f);
  EXPECT_NEAR(ant_joint_past_soft_limit(0, 30 * deg), 30 * deg - hip_soft, 1e-6f);
  EXPECT_NEAR(ant_joint_past_soft_limit(2, -0.6f), 0.6f - hip_soft, 1e-6f);
  EXPECT_NEAR(ant_joint_past_soft_limit(1, 70 * deg), 20 * deg - ankle_soft, 1e-6f);
  EXPECT_NEAR(ant_joint_past_soft_limit(1, 0.4f), ankle_middle - 0.4f - ankle_soft, 1e-6f);
  EXPECT_FLOAT_EQ(ant_joint_past_soft_limit(3, -50 * deg), 0.0f);  // leg 2: [-70, -30] deg
  EXPECT_NEAR(ant_joint_past_soft_limit(3, 0.1f), 0.1f + ankle_middle - ankle_soft, 1e-6f);
  EXPECT_FLOAT_EQ(ant_joint_past_soft_limit(7, 50 * deg), 0.0f);  // leg 4: [30, 70] deg
  ThreadPool pool(1);
  BatchEnv batch(make_env("ant", 4), pool, BatchConfig{5, 4});
  batch.reset();
  const Schema& schema = ant_spec().schema;
  const int joint_pos = schema.column_of("joint_pos"), past = schema.column_of("joint_past_limits");
  Rng rng(2, 0);
  std::vector<float> actions(4 * 8);
  int outside = 0;
  for (int s = 0; s < 40; ++s) {
    for (float& a : actions) a = rng.uniform(-1, 1);
    batch.step(actions);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 8; ++j) {
        const float expected = ant_joint_past_soft_limit(j, batch.state().at(joint_pos + j, i));
        ASSERT_EQ(batch.state().at(past + j, i), expected) << "step " << s << " env " << i;
        outside += expected > 0;
      }
  }
  EXPECT_GT(outside, 0);  // random torques do push joints onto their stops
}

#ifdef BT_MULTIBODYLINK_HAS_ARMATURE
// The armature model (JointRows::kArmature) solves the drive rows' own equations exactly: under
// the same random torques, through the drop, landing and limit hits of the first second, it follows
// the drive rows solved with 3000 PGS iterations (their converged motion) closely, while the drive
// rows at the world's 10 iterations drift from it by radians. Measured on 4 seeds: max |dq| over
// the 8 joints and 20 env steps 0.09-0.15 rad against 0.95-1.12 rad.
TEST(AntBody, ArmatureMovesTheAntAsTheConvergedDriveRows) {
  for (int seed = 1; seed <= 4; ++seed) {
    const int iterations[3] = {10, 3000, 10};
    const JointRows rows[3] = {JointRows::kArmature, JointRows::kOneBody, JointRows::kOneBody};
    std::vector<std::unique_ptr<BulletWorld>> worlds;
    std::vector<std::unique_ptr<AntBody>> ants;
    for (int k = 0; k < 3; ++k) {
      worlds.push_back(std::make_unique<BulletWorld>(kAntErp));
      worlds[k]->add_static(&shared_floor_shape(), btTransform::getIdentity(), 1);
      worlds[k]->world().getSolverInfo().m_numIterations = iterations[k];
      ants.push_back(std::make_unique<AntBody>(*worlds[k], rows[k]));
      Rng reset(seed, 0);
      ants[k]->reset(reset, 0, 0, 0.1f);
    }
    Rng actions(seed, 9);
    float armature_error = 0, rows_error = 0;  // max |dq| against the converged rows
    for (int step = 0; step < 20; ++step) {
      float action[kAntJoints];
      for (float& a : action) a = actions.uniform(-1, 1);
      AntState s[3];
      for (int k = 0; k < 3; ++k) ants[k]->step(action), s[k] = ants[k]->read();
      for (int j = 0; j < kAntJoints; ++j) {
        armature_error = std::max(armature_error, std::fabs(s[0].joint_pos[j] - s[1].joint_pos[j]));
        rows_error = std::max(rows_error, std::fabs(s[2].joint_pos[j] - s[1].joint_pos[j]));
      }
    }
    EXPECT_LT(armature_error, 0.2f) << "seed " << seed;
    EXPECT_GT(rows_error, 4 * armature_error) << "seed " << seed;
  }
}
// Without a floor (free fall: no contacts; the ankles start outside their ranges, so limit rows
// act) and with small torques, the drive rows' motion still depends on how far PGS runs: the rotor
// (1 kg m^2) against links of 0.001-0.005 kg m^2 makes their system so ill-conditioned that 1000
// iterations are still visibly off 3000. The armature model has no iterations to depend on and is
// the limit they approach, so "today's" 10-iteration trajectory is a truncation of the model, not
// the model.
TEST(AntBody, DriveRowsInFreeFallApproachTheArmatureModelOnlyWithIterations) {
  for (int seed = 1; seed <= 4; ++seed) {
    const int iterations[4] = {10, 3000, 10, 1000};
    const JointRows rows[4] = {JointRows::kArmature, JointRows::kOneBody, JointRows::kOneBody,
                               JointRows::kOneBody};
    std::vector<std::unique_ptr<BulletWorld>> worlds;
    std::vector<std::unique_ptr<AntBody>> ants;
    for (int k = 0; k < 4; ++k) {
      worlds.push_back(std::make_unique<BulletWorld>(kAntErp));
      worlds[k]->world().getSolverInfo().m_numIterations = iterations[k];
      ants.push_back(std::make_unique<AntBody>(*worlds[k], rows[k]));
      Rng reset(seed, 0);
      ants[k]->reset(reset, 0, 0, 0.1f);
    }
    Rng actions(seed, 9);
    float error[4] = {0, 0, 0, 0};           // max |dq| against the rows at 3000 iterations
    for (int step = 0; step < 20; ++step) {  // 1 s, falling 5 m
      float action[kAntJoints];
      for (float& a : action) a = 0.05f * actions.uniform(-1, 1);
      AntState s[4];
      for (int k = 0; k < 4; ++k) ants[k]->step(action), s[k] = ants[k]->read();
      for (int k = 0; k < 4; ++k)
        for (int j = 0; j < kAntJoints; ++j)
          error[k] = std::max(error[k], std::fabs(s[k].joint_pos[j] - s[1].joint_pos[j]));
    }
    EXPECT_LT(error[0], 0.005f) << "seed " << seed;
    EXPECT_GT(error[2], 0.08f) << "seed " << seed;
    EXPECT_GT(error[3], 10 * error[0]) << "seed " << seed;
  }
}
#else
TEST(AntBody, ArmatureNeedsThePatchedBullet) {
  BulletWorld world(kAntErp);
  EXPECT_EQ(test_support::thrown_text([&] { AntBody ant(world, JointRows::kArmature); }),
            "joint armature: this Bullet has no armature (Debian's package; "
            "scripts/build-bullet-native builds one with scripts/bullet-armature.patch)");
  EXPECT_EQ(kDefaultAntJointRows, JointRows::kOneBody);
}
#endif

}  // namespace
}  // namespace curricullm
