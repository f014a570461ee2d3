// The `fetch-push` and `fetch-slide` envs on Bullet: the env contract, sampling, the gripper
// stand-in, the built-in rewards, and scripted controllers proving both tasks solvable.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/batch_env.h"
#include "kernels/reward_kernel.h"
#include "robots/fetch_env.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

constexpr float kDt = 0.04f;

struct ObsView {  // the 28-d observation, by meaning
  const float* o;
  btVector3 grip() const { return btVector3(o[0], o[1], o[2]); }
  btVector3 object() const { return btVector3(o[3], o[4], o[5]); }
  btVector3 goal() const { return btVector3(o[25], o[26], o[27]); }
  btVector3 grip_vel() const { return btVector3(o[20], o[21], o[22]) / kDt; }
  btVector3 object_vel() const { return btVector3(o[14], o[15], o[16]) / kDt + grip_vel(); }
};

// Action (3 used entries) that moves the grip toward `target` within one step.
void move_toward(const btVector3& grip, const btVector3& target, float* a) {
  btVector3 d = (target - grip) / kFetchActionScale;
  for (int k = 0; k < 3; ++k) a[k] = std::clamp(static_cast<float>(d[k]), -1.0f, 1.0f);
  a[3] = 0;
}

btVector3 flat(const btVector3& v) {
  return btVector3(v.x(), v.y(), 0);
}

// Scripted pusher: lift, go behind the block on the goal-block line, lower, push along the line.
void push_policy(const float* obs, const FetchTask& task, float* a) {
  ObsView v{obs};
  const btScalar low_z = task.initial_grip.z(), lift_z = low_z + 0.07f;
  btVector3 p = v.grip(), o = v.object(), to_goal = flat(v.goal() - o);
  btScalar dist = to_goal.length();
  if (dist < 0.01f) {  // there: hold still (the block does not slide on friction 1)
    move_toward(p, p, a);
    return;
  }
  btVector3 u = to_goal / dist;
  btVector3 rel = flat(p - o);
  btScalar along = rel.dot(u);
  btVector3 lateral = rel - along * u;
  bool low = p.z() < low_z + 0.015f;
  if (low && along < -0.02f && lateral.length() < 0.015f) {  // behind the block: push
    btVector3 step = u * std::min<btScalar>(dist, 0.04f) - lateral;
    move_toward(p, btVector3(p.x() + step.x(), p.y() + step.y(), low_z), a);
    return;
  }
  btVector3 pre = o - u * 0.065f;
  pre.setZ(0);
  if (flat(p - pre).length() < 0.01f) {  // above the pre-push point: lower
    move_toward(p, btVector3(pre.x(), pre.y(), low_z), a);
  } else if (p.z() < lift_z - 0.01f && rel.length() < 0.1f) {  // near the block: lift first
    move_toward(p, btVector3(p.x(), p.y(), lift_z), a);
  } else {
    move_toward(p, btVector3(pre.x(), pre.y(), lift_z), a);
  }
}

// Scripted strike: line the gripper up behind the puck on the goal-puck line, touching it with
// the vertical edge of the finger box whose two faces look along the line (a flat face would push
// the puck along the face's normal, an axis, instead), hit it at the speed that lets friction
// stop it at the goal (v^2 = 2 * deceleration * distance), then stop the gripper and let it slide.
void strike_policy(const float* obs, const FetchTask& task, float deceleration, float* a) {
  ObsView v{obs};
  const btScalar low_z = task.initial_grip.z(), lift_z = low_z + 0.06f;
  btVector3 p = v.grip(), o = v.object(), to_goal = flat(v.goal() - o);
  btScalar dist = to_goal.length();
  btScalar puck_speed = flat(v.object_vel()).length();
  if (dist < 0.02f || puck_speed > 0.05f) {  // there, or struck: hold still
    move_toward(p, p, a);
    return;
  }
  btVector3 u = to_goal / dist;
  btVector3 edge(u.x() >= 0 ? 0.0135f : -0.0135f, u.y() >= 0 ? 0.023f : -0.023f, 0);
  btVector3 rel = flat(p + edge - o);  // striking edge relative to the puck
  btScalar along = rel.dot(u);
  btVector3 lateral = rel - along * u;
  bool low = p.z() < low_z + 0.015f;
  if (low && along < -0.02f && lateral.length() < 0.004f) {  // lined up: strike
    btScalar speed = std::sqrt(2 * deceleration * dist);
    btVector3 step = u * (speed * kDt) - lateral;
    move_toward(p, btVector3(p.x() + step.x(), p.y() + step.y(), low_z), a);
    return;
  }
  btVector3 pre = o - u * (task.object_radius + 0.01f) - edge;  // gripper centre, 1 cm gap
  pre.setZ(0);
  if (flat(p - pre).length() < 0.003f) {
    move_toward(p, btVector3(pre.x(), pre.y(), low_z), a);
  } else if (p.z() < lift_z - 0.01f && flat(p - o).length() < 0.1f) {
    move_toward(p, btVector3(p.x(), p.y(), lift_z), a);
  } else {
    move_toward(p, btVector3(pre.x(), pre.y(), lift_z), a);
  }
}

struct ScriptedResult {
  int successes = 0, episodes = 0;
};

template <typename Policy>
ScriptedResult run_scripted(const std::string& env, int episodes, uint64_t seed, Policy policy) {
  ThreadPool pool(2);
  BatchEnv batch(make_env(env, episodes), pool, BatchConfig{seed, 16});
  batch.reset();
  std::vector<float> actions(static_cast<size_t>(episodes) * 4);
  for (int s = 0; s < batch.spec().max_episode_steps; ++s) {
    for (int i = 0; i < episodes; ++i)
      policy(batch.obs() + static_cast<size_t>(i) * batch.obs_dim(), actions.data() + 4 * i);
    batch.step(actions);
  }
  ScriptedResult r;
  for (int i = 0; i < episodes; ++i) {
    EXPECT_TRUE(batch.truncated()[i]) << "env " << i;
    EXPECT_EQ(batch.last_episode(i).length, 50);
    r.successes += batch.last_episode(i).success;
    ++r.episodes;
  }
  return r;
}

TEST(FetchPush, ScriptedPusherSucceedsInAtLeast80Percent) {
  ScriptedResult r = run_scripted("fetch-push", 100, 7, [](const float* obs, float* a) {
    push_policy(obs, fetch_push_task(), a);
  });
  std::printf("fetch-push scripted pusher: %d / %d\n", r.successes, r.episodes);
  EXPECT_GE(r.successes, 80);
}

TEST(FetchSlide, ScriptedStrikeSucceedsInAtLeast30Percent) {
  ScriptedResult r = run_scripted("fetch-slide", 100, 7, [](const float* obs, float* a) {
    strike_policy(obs, fetch_slide_task(), 0.981f, a);
  });
  std::printf("fetch-slide scripted strike: %d / %d\n", r.successes, r.episodes);
  EXPECT_GE(r.successes, 30);
}

TEST(Fetch, SpecsDeclareGoalsSchemaAndGoalSpace) {
  for (const EnvSpec* spec : {&fetch_push_spec(), &fetch_slide_spec()}) {
    SCOPED_TRACE(spec->name);
    EXPECT_EQ(spec->obs_dim(), 28);
    EXPECT_EQ(spec->action_dim, 4);
    EXPECT_EQ(spec->max_episode_steps, 50);
    EXPECT_FLOAT_EQ(spec->control_dt, 0.04f);
    EXPECT_EQ(spec->physics_substeps, 20);
    const Schema& schema = spec->schema;
    EXPECT_EQ(schema.find("end_effector_position"), 0);
    EXPECT_EQ(schema.find("block_position"), 1);
    EXPECT_EQ(schema.find("end_effector_linear_velocity"), 3);
    EXPECT_EQ(schema.find("goal_position"), 4);
    const GoalConditioning& g = spec->goal;
    EXPECT_EQ(g.dim, 3);
    EXPECT_EQ(schema.variables()[g.achieved_variable].name, "block_position");
    EXPECT_EQ(schema.variables()[g.desired_variable].name, "goal_position");
    for (int v : {g.achieved_variable, g.desired_variable}) {
      EXPECT_EQ(schema.variables()[v].width, 3);
      EXPECT_FLOAT_EQ(schema.variables()[v].scale(0), 1.0f);
    }
    EXPECT_EQ(goal_obs_offsets(*spec).achieved, spec->obs.offset_of("object_pos"));
    EXPECT_EQ(goal_obs_offsets(*spec).achieved, 3);
    EXPECT_EQ(goal_obs_offsets(*spec).desired, 25);
    EXPECT_FALSE(g.success_inclusive);  // Gymnasium-Robotics: d < 0.05
    EXPECT_FLOAT_EQ(g.success_distance, 0.05f);
    EXPECT_FLOAT_EQ(g.sparse_success_reward, 0.0f);
    EXPECT_FLOAT_EQ(g.sparse_failure_reward, -1.0f);
    ASSERT_EQ(spec->goal_space.size(), 1u);
    EXPECT_EQ(spec->goal_space[0].name, "target_range");
    EXPECT_FLOAT_EQ(spec->goal_space[0].outer_lo, 0.0f);
    EXPECT_EQ(spec->metric_names, (std::vector<std::string>{"final_distance", "min_distance",
                                                            "success", "object_moved"}));
    EXPECT_NE(find_env_spec(spec->name).name, "");
  }
  // The paper's target ranges are the outer bounds.
  EXPECT_FLOAT_EQ(fetch_push_spec().goal_space[0].target_hi, 0.15f);
  EXPECT_FLOAT_EQ(fetch_push_spec().goal_space[0].outer_hi, 0.15f);
  EXPECT_FLOAT_EQ(fetch_slide_spec().goal_space[0].target_hi, 0.3f);
  EXPECT_FLOAT_EQ(fetch_slide_spec().goal_space[0].outer_hi, 0.3f);
  // The official names of the block velocity differ per task.
  EXPECT_EQ(fetch_push_spec().schema.find("block_relative_linear_velocity"), 2);
  EXPECT_EQ(fetch_slide_spec().schema.find("block_linear_velocity"), 2);
  EXPECT_EQ(fetch_push_spec().human_reward, "fetch_push_dense");
  EXPECT_EQ(fetch_slide_spec().human_reward, "fetch_slide_dense");
}

TEST(Fetch, EulerAnglesFollowGymnasium) {
  btVector3 zero = fetch_euler(btMatrix3x3::getIdentity());
  EXPECT_FLOAT_EQ(zero.x(), 0.0f);
  EXPECT_FLOAT_EQ(zero.y(), 0.0f);
  EXPECT_FLOAT_EQ(zero.z(), 0.0f);
  // Single-axis rotations give that axis' angle.
  for (int axis = 0; axis < 3; ++axis) {
    btVector3 dir(0, 0, 0);
    dir[axis] = 1;
    btVector3 e = fetch_euler(btMatrix3x3(btQuaternion(dir, 0.3f)));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], k == axis ? 0.3f : 0.0f, 1e-6f) << axis;
  }
}

void expect_sampling_inside(const std::string& name, const FetchTask& t, const GoalRanges& goals,
                            int episodes) {
  auto envs = make_env(name, 1);
  auto& env = static_cast<FetchEnv&>(*envs);
  Rng rng(11, 0);
  const btVector3 g = t.initial_grip;
  float max_goal_offset = 0, min_obj = 1, max_obj = 0;
  for (int ep = 0; ep < episodes; ++ep) {
    env.reset(0, rng, goals);
    FetchState s = env.state(0);
    float r = env.episode_target_range(0);
    ASSERT_GE(r, goals.lo[0]);
    ASSERT_LE(r, goals.hi[0]);
    btVector3 off = s.object - g;
    float obj_xy = std::hypot(off.x(), off.y());
    ASSERT_GE(obj_xy, 0.1f) << ep;
    ASSERT_LE(std::fabs(off.x()), t.obj_range + 1e-6f);
    ASSERT_LE(std::fabs(off.y()), t.obj_range + 1e-6f);
    min_obj = std::min(min_obj, obj_xy), max_obj = std::max(max_obj, obj_xy);
    ASSERT_FLOAT_EQ(s.object.z(), t.height_offset());
    btVector3 goal_off = s.goal - g - t.target_offset;
    ASSERT_LE(std::fabs(goal_off.x()), r + 1e-6f) << ep;
    ASSERT_LE(std::fabs(goal_off.y()), r + 1e-6f) << ep;
    ASSERT_FLOAT_EQ(s.goal.z(), t.height_offset());
    max_goal_offset = std::max<float>(max_goal_offset,
                                      std::max(std::fabs(goal_off.x()), std::fabs(goal_off.y())));
    // The goal lies on the table.
    ASSERT_LE(std::fabs(s.goal.x() - t.table_centre.x()), t.table_half_extents.x());
    ASSERT_LE(std::fabs(s.goal.y() - t.table_centre.y()), t.table_half_extents.y());
    // The gripper starts at g, at rest.
    ASSERT_NEAR((s.grip - g).length(), 0.0f, 1e-5f);
  }
  // The ranges are used in full, not just respected.
  EXPECT_GT(max_goal_offset, 0.9f * goals.hi[0]);
  EXPECT_LT(min_obj, 0.11f);
  EXPECT_GT(max_obj, t.obj_range);
}

TEST(FetchPush, ResetSamplingFollowsTheFacts) {
  expect_sampling_inside("fetch-push", fetch_push_task(), fetch_push_spec().target_ranges(), 2000);
  expect_sampling_inside("fetch-push", fetch_push_task(), GoalRanges{{0.02f}, {0.05f}}, 500);
}

TEST(FetchSlide, ResetSamplingFollowsTheFacts) {
  expect_sampling_inside("fetch-slide", fetch_slide_task(), fetch_slide_spec().target_ranges(),
                         2000);
  expect_sampling_inside("fetch-slide", fetch_slide_task(), GoalRanges{{0.0f}, {0.1f}}, 500);
}

TEST(Fetch, GoalsStayInsideEachGroupsRanges) {
  ThreadPool pool(2);
  BatchEnv batch(make_env("fetch-push", 64), pool, BatchConfig{5, 16});
  GoalRanges narrow{{0.03f}, {0.03f}};
  batch.set_groups({{32, nullptr, {}}, {32, nullptr, narrow}});
  batch.reset();
  int goal = fetch_push_spec().schema.column_of("goal_position");
  const btVector3 g = fetch_push_task().initial_grip;
  std::vector<float> zero(64 * 4, 0.0f);
  for (int step = 0; step <= 60; ++step) {  // through one auto-reset
    for (int i = 0; i < 64; ++i) {
      float r = i < 32 ? 0.15f : 0.03f;
      ASSERT_LE(std::fabs(batch.state().at(goal, i) - g.x()), r + 1e-6f) << i;
      ASSERT_LE(std::fabs(batch.state().at(goal + 1, i) - g.y()), r + 1e-6f) << i;
    }
    batch.step(zero);
  }
}

TEST(Fetch, GripperMovesFiveCentimetresPerFullStep) {
  auto envs = make_env("fetch-push", 1);
  auto& env = static_cast<FetchEnv&>(*envs);
  Rng rng(2, 0);
  GoalRanges goals = fetch_push_spec().target_ranges();
  env.reset(0, rng, goals);
  // Keep the object out of the way.
  env.set_object_and_goal(0, btVector3(1.5f, 1.0f, 0), btVector3(1.5f, 1.0f, 0));
  float up[4] = {0, 0, 1, 0};
  env.step(0, up, rng, goals);  // from rest: short by the acceleration lag only
  float z1 = env.state(0).grip.z();
  EXPECT_NEAR(z1 - fetch_push_task().initial_grip.z(), 0.05f, 0.004f);
  env.step(0, up, rng, goals);  // moving: exactly 5 cm
  EXPECT_NEAR(env.state(0).grip.z() - z1, 0.05f, 1e-4f);
  EXPECT_NEAR(env.state(0).grip_vel.z(), 1.25f, 1e-3f);
  // Half actions, any direction: half the distance (after the first step).
  btVector3 before = env.state(0).grip;
  float diag[4] = {-0.5f, 0.5f, 0, 1};  // action[3] (fingers) is ignored
  env.step(0, diag, rng, goals);
  btVector3 mid = env.state(0).grip;
  env.step(0, diag, rng, goals);
  btVector3 after = env.state(0).grip;
  EXPECT_NEAR(after.x() - mid.x(), -0.025f, 2e-4f);
  EXPECT_NEAR(after.y() - mid.y(), 0.025f, 2e-4f);
  EXPECT_LT((mid - before).length(), 0.0354f);
  // Zero action stops it (within the 5 ms acceleration bound).
  float zero[4] = {0, 0, 0, 0};
  env.step(0, zero, rng, goals);
  btVector3 stopped = env.state(0).grip;
  env.step(0, zero, rng, goals);
  EXPECT_NEAR((env.state(0).grip - stopped).length(), 0.0f, 1e-5f);
}

TEST(Fetch, TableStopsTheGripperAndReachIsBounded) {
  auto envs = make_env("fetch-push", 1);
  auto& env = static_cast<FetchEnv&>(*envs);
  Rng rng(3, 0);
  GoalRanges goals = fetch_push_spec().target_ranges();
  env.reset(0, rng, goals);
  env.set_object_and_goal(0, btVector3(1.5f, 1.0f, 0), btVector3(1.5f, 1.0f, 0));
  const btVector3 g = fetch_push_task().initial_grip;
  float down[4] = {0, 0, -1, 0};
  for (int s = 0; s < 10; ++s) env.step(0, down, rng, goals);
  EXPECT_NEAR(env.state(0).grip.z(), g.z(), 1e-5f);  // fingers stay on the table top
  float away[4] = {-1, -1, 1, 0};
  for (int s = 0; s < 30; ++s) env.step(0, away, rng, goals);
  btVector3 p = env.state(0).grip;
  EXPECT_NEAR(p.x(), g.x() - 0.35f, 1e-3f);
  EXPECT_NEAR(p.y(), g.y() - 0.35f, 1e-3f);
  EXPECT_NEAR(p.z(), g.z() + 0.45f, 1e-3f);
}

TEST(Fetch, ObjectsRestOnTheTable) {
  for (const char* name : {"fetch-push", "fetch-slide"}) {
    SCOPED_TRACE(name);
    ThreadPool pool(1);
    BatchEnv batch(make_env(name, 8), pool, BatchConfig{4, 8});
    batch.reset();
    std::vector<btVector3> start;
    for (int i = 0; i < 8; ++i) start.push_back(ObsView{batch.obs() + i * 28}.object());
    std::vector<float> zero(8 * 4, 0.0f);
    for (int s = 0; s < 49; ++s) batch.step(zero);
    for (int i = 0; i < 8; ++i) {
      ObsView v{batch.obs() + i * 28};
      EXPECT_LT((v.object() - start[i]).length(), 1e-3f) << i;
      EXPECT_LT(v.object_vel().length(), 1e-3f) << i;
    }
  }
}

TEST(Fetch, ObservationStateAndRewardsAgree) {
  for (const char* name : {"fetch-push", "fetch-slide"}) {
    SCOPED_TRACE(name);
    const EnvSpec& spec = find_env_spec(name);
    std::string base = std::string(name) == "fetch-push" ? "fetch_push" : "fetch_slide";
    RewardKernel dense = builtin_reward_kernel(base + "_dense");
    RewardKernel sparse = builtin_reward_kernel(base + "_sparse");
    ThreadPool pool(1);
    const int n = 100;
    BatchEnv batch(make_env(name, n), pool, BatchConfig{9, 32});
    batch.set_reward(dense.fn());
    batch.reset();
    std::vector<float> actions(n * 4), sparse_reward(n);
    Rng rng(5, 0);
    int near = 0;
    for (int step = 0; step < 30; ++step) {
      for (int i = 0; i < n; ++i)
        push_policy(batch.obs() + i * 28, fetch_push_task(), actions.data() + 4 * i);
      if (step % 3 == 0)
        for (float& a : actions) a = rng.uniform(-1, 1);
      batch.step(actions);
      sparse(batch.state(), 0, n, sparse_reward.data());
      const Schema& schema = spec.schema;
      int achieved = schema.first_column(spec.goal.achieved_variable);
      int desired = schema.first_column(spec.goal.desired_variable);
      for (int i = 0; i < n; ++i) {
        const float* obs = batch.obs() + static_cast<size_t>(i) * spec.obs_dim();
        const GoalObsOffsets at = goal_obs_offsets(spec);
        const int grip = spec.obs.offset_of("grip_pos"), rel = spec.obs.offset_of("object_rel_pos");
        float d2 = 0;
        for (int k = 0; k < 3; ++k) {
          float a = batch.state().at(achieved + k, i), d = batch.state().at(desired + k, i);
          ASSERT_EQ(a, obs[at.achieved + k]);                // achieved goal in the obs
          ASSERT_EQ(d, obs[at.desired + k]);                 // desired goal in the obs
          ASSERT_EQ(batch.state().at(k, i), obs[grip + k]);  // end effector
          ASSERT_FLOAT_EQ(obs[rel + k], obs[at.achieved + k] - obs[grip + k]);
          d2 += (a - d) * (a - d);
        }
        for (int k : {9, 10, 23, 24}) ASSERT_EQ(obs[k], 0.0f);
        float d = std::sqrt(d2);
        ASSERT_NEAR(batch.reward()[i], -d, 1e-6f);
        // HER's recomputation from GoalConditioning gives the sparse kernel's value.
        bool hit = d < spec.goal.success_distance;
        ASSERT_EQ(sparse_reward[i],
                  hit ? spec.goal.sparse_success_reward : spec.goal.sparse_failure_reward);
        ASSERT_EQ(static_cast<bool>(batch.success()[i]), hit);
        near += hit;
      }
    }
    EXPECT_GT(near, 0);  // both reward values were exercised
  }
}

TEST(Fetch, EpisodeMetricsSummariseTheEpisode) {
  ThreadPool pool(1);
  const int n = 20;
  BatchEnv batch(make_env("fetch-push", n), pool, BatchConfig{8, 8});
  batch.reset();
  std::vector<btVector3> start;
  for (int i = 0; i < n; ++i) start.push_back(ObsView{batch.obs() + i * 28}.object());
  std::vector<float> actions(n * 4);
  for (int s = 0; s < 50; ++s) {
    for (int i = 0; i < n; ++i)
      push_policy(batch.obs() + i * 28, fetch_push_task(), actions.data() + 4 * i);
    batch.step(actions);
  }
  int successes = 0;
  for (int i = 0; i < n; ++i) {
    ASSERT_TRUE(batch.truncated()[i]);
    ObsView last{batch.final_obs() + i * 28};
    const float* m = batch.last_metrics(i);
    float d = (last.object() - last.goal()).length();
    EXPECT_NEAR(m[0], d, 1e-6f);
    EXPECT_LE(m[1], m[0]);
    EXPECT_EQ(m[2], batch.last_episode(i).success ? 1.0f : 0.0f);
    EXPECT_NEAR(m[3], (last.object() - start[i]).length(), 1e-6f);
    successes += m[2] == 1.0f;
    EXPECT_GT(m[3], 0.0f);  // the pusher moved every block
  }
  EXPECT_GT(successes, n / 2);
}

std::vector<float> fetch_rollout(const std::string& name, int threads, int block) {
  ThreadPool pool(threads);
  const int n = 48;
  BatchEnv batch(make_env(name, n), pool, BatchConfig{21, block});
  batch.set_reward(builtin_reward_kernel(find_env_spec(name).human_reward).fn());
  batch.reset();
  Rng rng(4, 0);
  std::vector<float> actions(n * 4), out;
  for (int s = 0; s < 120; ++s) {  // through two auto-resets
    for (int i = 0; i < n; ++i)
      push_policy(batch.obs() + i * 28, fetch_push_task(), actions.data() + 4 * i);
    for (float& a : actions) a = std::clamp(a + rng.uniform(-0.3f, 0.3f), -1.0f, 1.0f);
    batch.step(actions);
    out.insert(out.end(), batch.obs(), batch.obs() + n * 28);
    out.insert(out.end(), batch.reward(), batch.reward() + n);
    for (int i = 0; i < n; ++i) out.push_back(batch.truncated()[i] + 2 * batch.success()[i]);
  }
  return out;
}

TEST(Fetch, DeterministicAcrossThreadsAndBlockSizes) {
  for (const char* name : {"fetch-push", "fetch-slide"}) {
    SCOPED_TRACE(name);
    std::vector<float> base = fetch_rollout(name, 1, 8);
    std::vector<float> two = fetch_rollout(name, 2, 8);
    std::vector<float> big = fetch_rollout(name, 2, 48);
    ASSERT_EQ(base.size(), two.size());
    EXPECT_TRUE(base == two);
    EXPECT_TRUE(base == big);
  }
}

TEST(Fetch, BadInputIsRejectedWithClearErrors) {
  try {
    make_env("fetch-push", 0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "env 'fetch-push': num_envs must be >= 1 (got 0)");
  }
  try {
    FetchEnv env(fetch_slide_task(), -2);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "fetch-slide: num_envs must be >= 1 (got -2)");
  }
  ThreadPool pool(1);
  BatchEnv batch(make_env("fetch-slide", 2), pool, BatchConfig{1, 2});
  try {
    batch.set_groups({{2, nullptr, GoalRanges{{0.1f, 0.1f}, {0.2f, 0.2f}}}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "BatchEnv::set_groups: group 0 has 2 goal ranges, env 'fetch-slide' has 1");
  }
  batch.reset();
  std::vector<float> actions(8, 0.0f);
  actions[5] = NAN;
  try {
    batch.step(actions);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "BatchEnv::step: action 1 of env 1 is NaN");
  }
}

}  // namespace
}  // namespace curricullm
