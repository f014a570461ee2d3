// The `antmaze-umaze` env on Bullet: maze geometry, goal and reset sampling with
// goal_dist_threshold, walls that hold, the continuing-task contract, rewards and determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/batch_env.h"
#include "kernels/reward_kernel.h"
#include "robots/antmaze_env.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

TEST(AntMaze, SpecDeclaresGoalsSchemaAndGoalSpace) {
  const EnvSpec& s = antmaze_umaze_spec();
  EXPECT_EQ(&find_env_spec("antmaze-umaze"), &s);
  EXPECT_EQ(s.obs_dim(), 31);
  EXPECT_EQ(s.action_dim, 8);
  EXPECT_EQ(s.max_episode_steps, 700);
  EXPECT_FLOAT_EQ(s.control_dt, 0.05f);
  std::vector<std::string> names;
  for (const Variable& v : s.schema.variables())
    names.push_back(v.name + ":" + std::to_string(v.width));
  EXPECT_EQ(names, (std::vector<std::string>{"torso_coordinate:2", "torso_orientation:4",
                                             "torso_velocity:2", "torso_angular_velocity:3",
                                             "goal_pos:2", "goal_distance:1"}));
  EXPECT_EQ(s.goal.dim, 2);
  EXPECT_EQ(s.schema.variables()[s.goal.achieved_variable].name, "torso_coordinate");
  EXPECT_EQ(s.schema.variables()[s.goal.desired_variable].name, "goal_pos");
  EXPECT_EQ(goal_obs_offsets(s).achieved, 27);
  EXPECT_EQ(goal_obs_offsets(s).desired, 29);
  EXPECT_TRUE(s.goal.success_inclusive);  // Gymnasium-Robotics: d <= 0.45
  EXPECT_FLOAT_EQ(s.goal.success_distance, 0.45f);
  EXPECT_FLOAT_EQ(s.goal.sparse_success_reward, 1.0f);
  EXPECT_FLOAT_EQ(s.goal.sparse_failure_reward, 0.0f);
  ASSERT_EQ(s.goal_space.size(), 1u);
  const GoalDimension& g = s.goal_space[0];
  EXPECT_EQ(g.name, "goal_dist_threshold");
  EXPECT_FLOAT_EQ(g.target_lo, kAntMazeUnlimitedDistance);
  EXPECT_FLOAT_EQ(g.target_hi, kAntMazeUnlimitedDistance);
  EXPECT_FLOAT_EQ(g.outer_lo, 3.0f);
  EXPECT_FLOAT_EQ(g.outer_hi, 15.0f);
  EXPECT_EQ(s.termination_causes, std::vector<std::string>{"nonfinite_state"});
  EXPECT_EQ(s.human_reward, "antmaze_umaze_dense");
  EXPECT_EQ(s.metric_names, (std::vector<std::string>{"final_distance", "min_distance", "success",
                                                      "start_goal_distance"}));
}

TEST(AntMaze, MazeGeometryFollowsTheFacts) {
  // ant_facts.md 7.2: the seven open cells and their centres.
  const int open[7][2] = {{1, 1}, {1, 2}, {1, 3}, {2, 3}, {3, 1}, {3, 2}, {3, 3}};
  const float centres[7][2] = {{-4, 4}, {0, 4}, {4, 4}, {4, 0}, {-4, -4}, {0, -4}, {4, -4}};
  int open_count = 0;
  for (int i = 0; i < kUMazeRows; ++i)
    for (int j = 0; j < kUMazeCols; ++j) open_count += !umaze_wall(i, j);
  EXPECT_EQ(open_count, 7);
  for (int c = 0; c < 7; ++c) {
    EXPECT_FALSE(umaze_wall(open[c][0], open[c][1]));
    auto xy = umaze_cell_centre(open[c][0], open[c][1]);
    EXPECT_FLOAT_EQ(xy[0], centres[c][0]);
    EXPECT_FLOAT_EQ(xy[1], centres[c][1]);
    int i, j;
    ASSERT_TRUE(umaze_cell_of(xy[0] + 1.9f, xy[1] - 1.9f, i, j));
    EXPECT_EQ(i, open[c][0]);
    EXPECT_EQ(j, open[c][1]);
  }
  EXPECT_TRUE(umaze_wall(-1, 2));
  EXPECT_FALSE(umaze_open(0, 0));      // the inner wall's cell (2, 2)
  EXPECT_FALSE(umaze_open(10.5f, 0));  // outside the map
  // The wall boxes are exactly the wall cells: disjoint, 18 cells of 4 m x 4 m, 2 m tall.
  const std::vector<WallBox>& boxes = umaze_wall_boxes();
  EXPECT_EQ(boxes.size(), 5u);
  float area = 0;
  for (const WallBox& b : boxes) {
    area += 4 * b.half_extents.x() * b.half_extents.y();
    EXPECT_FLOAT_EQ(b.half_extents.z(), 1.0f);
    EXPECT_FLOAT_EQ(b.centre.z(), 1.0f);
  }
  EXPECT_FLOAT_EQ(area, 18 * 16.0f);
  for (float x = -9.75f; x < 10; x += 0.5f)
    for (float y = -9.75f; y < 10; y += 0.5f) {
      int inside = 0;
      for (const WallBox& b : boxes)
        inside += std::fabs(x - b.centre.x()) < b.half_extents.x() &&
                  std::fabs(y - b.centre.y()) < b.half_extents.y();
      ASSERT_EQ(inside, umaze_open(x, y) ? 0 : 1) << x << ", " << y;
    }
}

float distance2(const std::array<float, 2>& a, const std::array<float, 2>& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1]);
}

TEST(AntMaze, SamplingRespectsTheDistanceThreshold) {
  Rng rng(3, 0);
  for (float threshold : {3.0f, 4.0f, 5.0f, 8.0f}) {
    int max_trials = 0;
    float max_d = 0;
    for (int ep = 0; ep < 2000; ++ep) {
      MazeEpisode e = sample_umaze_episode(rng, threshold, threshold);
      float d = distance2(e.goal, e.start);
      ASSERT_LE(d, threshold) << "threshold " << threshold << " episode " << ep;
      ASSERT_TRUE(umaze_open(e.goal[0], e.goal[1]));
      ASSERT_TRUE(umaze_open(e.start[0], e.start[1]));
      int gi, gj, si, sj;
      umaze_cell_of(e.goal[0], e.goal[1], gi, gj);
      umaze_cell_of(e.start[0], e.start[1], si, sj);
      ASSERT_FALSE(gi == si && gj == sj);  // the goal's own cell is never the start cell
      max_trials = std::max(max_trials, e.trials);
      max_d = std::max(max_d, d);
    }
    EXPECT_LT(max_trials, kAntMazeMaxTrials / 2) << threshold;  // far from the fallback
    EXPECT_GT(max_d, threshold - 0.5f) << threshold;            // the range is used
  }
  // A range: each episode's threshold is drawn from it.
  for (int ep = 0; ep < 1000; ++ep) {
    MazeEpisode e = sample_umaze_episode(rng, 5.0f, 8.0f);
    ASSERT_GE(e.threshold, 5.0f);
    ASSERT_LE(e.threshold, 8.0f);
    ASSERT_LE(distance2(e.goal, e.start), e.threshold);
  }
}

TEST(AntMaze, UnlimitedSamplingIsMazeV4s) {
  Rng rng(4, 0);
  const int n = 7000;
  int goal_cells[kUMazeRows][kUMazeCols] = {};
  float max_d = 0, noise = 0;
  for (int ep = 0; ep < n; ++ep) {
    MazeEpisode e = sample_umaze_episode(rng, kAntMazeUnlimitedDistance, kAntMazeUnlimitedDistance);
    ASSERT_EQ(e.trials, 1);  // no redraws without a limit
    int i, j;
    ASSERT_TRUE(umaze_cell_of(e.goal[0], e.goal[1], i, j));
    goal_cells[i][j] += 1;
    auto c = umaze_cell_centre(i, j);
    ASSERT_LE(std::fabs(e.goal[0] - c[0]), 1.0f);  // +-0.25 * scaling
    ASSERT_LE(std::fabs(e.goal[1] - c[1]), 1.0f);
    noise = std::max(noise, std::fabs(e.goal[0] - c[0]));
    ASSERT_TRUE(umaze_cell_of(e.start[0], e.start[1], i, j));
    auto s = umaze_cell_centre(i, j);
    ASSERT_GT(distance2(s, e.goal), 2.0f);
    max_d = std::max(max_d, distance2(e.goal, e.start));
  }
  EXPECT_GT(noise, 0.95f);
  EXPECT_GT(max_d, 12.0f);  // opposite corners of the U
  for (int i = 0; i < kUMazeRows; ++i)
    for (int j = 0; j < kUMazeCols; ++j) {
      if (umaze_wall(i, j)) {
        EXPECT_EQ(goal_cells[i][j], 0);
      } else {
        EXPECT_NEAR(goal_cells[i][j], n / 7, 120) << i << ", " << j;  // ~4 sigma
      }
    }
}

TEST(AntMaze, ResetPlacesTheAntUprightAtTheStart) {
  ThreadPool pool(2);
  BatchEnv batch(make_env("antmaze-umaze", 64), pool, BatchConfig{2, 16});
  GoalRanges near{{3.0f}, {4.0f}};
  batch.set_groups({{32, nullptr, {}}, {32, nullptr, near}});
  batch.reset();
  auto& env = static_cast<AntMazeEnv&>(batch.instances());
  const Schema& schema = antmaze_umaze_spec().schema;
  int torso = schema.column_of("torso_coordinate"), goal = schema.column_of("goal_pos");
  int quat = schema.column_of("torso_orientation"), dist = schema.column_of("goal_distance");
  for (int i = 0; i < 64; ++i) {
    const MazeEpisode& e = env.episode(i);
    EXPECT_FLOAT_EQ(batch.state().at(torso, i), e.start[0]);
    EXPECT_FLOAT_EQ(batch.state().at(torso + 1, i), e.start[1]);
    EXPECT_FLOAT_EQ(batch.state().at(goal, i), e.goal[0]);
    EXPECT_FLOAT_EQ(batch.state().at(goal + 1, i), e.goal[1]);
    EXPECT_NEAR(batch.state().at(quat, i), 1.0f, 1e-6f);
    EXPECT_NEAR(batch.state().at(dist, i), distance2(e.goal, e.start), 1e-5f);
    EXPECT_FLOAT_EQ(env.ant_state(i).position.z(), 0.75f);
    if (i >= 32) {
      EXPECT_GE(e.threshold, 3.0f);
      EXPECT_LE(distance2(e.goal, e.start), 4.0f);
    } else {
      EXPECT_FLOAT_EQ(e.threshold, kAntMazeUnlimitedDistance);
    }
    const ObsLayout& layout = batch.spec().obs;
    const float* obs = batch.obs() + static_cast<size_t>(i) * layout.dim();
    const GoalObsOffsets at = goal_obs_offsets(batch.spec());
    EXPECT_FLOAT_EQ(obs[layout.offset_of("torso_z")], 0.75f);
    EXPECT_FLOAT_EQ(obs[layout.offset_of("torso_quat")], 1.0f);
    EXPECT_FLOAT_EQ(obs[at.achieved], e.start[0]);
    EXPECT_FLOAT_EQ(obs[at.achieved + 1], e.start[1]);
    EXPECT_FLOAT_EQ(obs[at.desired], e.goal[0]);
    EXPECT_FLOAT_EQ(obs[at.desired + 1], e.goal[1]);
  }
}

// 1000 seeded random-action episodes (700 steps each): the torso never enters a wall cell and
// no episode ends before the time limit (continuing task).
TEST(AntMaze, RandomActionsNeverEnterAWallCell) {
  const int n = 1000;
  ThreadPool pool(2);
  BatchEnv batch(make_env("antmaze-umaze", n), pool, BatchConfig{1000, 32});
  batch.reset();
  auto& env = static_cast<AntMazeEnv&>(batch.instances());
  Rng rng(77, 0);
  std::vector<float> actions(static_cast<size_t>(n) * 8);
  float closest_to_wall = 10;
  for (int s = 0; s < 700; ++s) {
    for (float& a : actions) a = rng.uniform(-1, 1);
    batch.step(actions);
    for (int i = 0; i < n; ++i) {
      const btVector3& p = env.ant_state(i).position;
      ASSERT_TRUE(umaze_open(p.x(), p.y()))
          << "env " << i << " step " << s << " at " << p.x() << ", " << p.y();
      ASSERT_EQ(batch.terminated()[i], 0) << "env " << i << " step " << s;
      ASSERT_EQ(batch.truncated()[i], s == 699 ? 1 : 0);
      for (const WallBox& b : umaze_wall_boxes()) {
        float dx = std::max(
            0.0f, std::fabs(float(p.x()) - float(b.centre.x())) - float(b.half_extents.x()));
        float dy = std::max(
            0.0f, std::fabs(float(p.y()) - float(b.centre.y())) - float(b.half_extents.y()));
        closest_to_wall = std::min(closest_to_wall, std::hypot(dx, dy));
      }
    }
  }
  EXPECT_EQ(batch.episodes_finished(), n);
  EXPECT_EQ(batch.nonfinite_rewards(), 0);
  std::printf("closest torso centre to a wall: %.3f m\n", closest_to_wall);
  EXPECT_GE(closest_to_wall, 0.2f);  // the torso sphere (r 0.25) is held off by the walls
}

// An ant thrown at a wall at 8 m/s bounces off it: the torso never crosses into the wall cell.
TEST(AntMaze, WallsStopAThrownAnt) {
  struct Throw {
    float x, y, vx, vy;
  };
  // Toward the outer top wall, the inner wall (cell (2, 2)) from above, the left wall, and the
  // inner wall's end from the right passage.
  const Throw throws[] = {{-4, 4, 0, 8}, {0, 4, 0, -8}, {-4, -4, -8, 0}, {4, 0, -8, 0}};
  ThreadPool pool(1);
  BatchEnv batch(make_env("antmaze-umaze", 4), pool, BatchConfig{3, 4});
  batch.reset();
  auto& env = static_cast<AntMazeEnv&>(batch.instances());
  for (int i = 0; i < 4; ++i) {
    btMultiBody& mb = env.body(i).body();
    mb.setBasePos(btVector3(throws[i].x, throws[i].y, 0.75f));
    env.body(i).set_pose(btQuaternion::getIdentity(), 0.75f);
    mb.setBaseVel(btVector3(throws[i].vx, throws[i].vy, 0));
  }
  std::vector<float> zero(4 * 8, 0.0f);
  float max_travel[4] = {};
  for (int s = 0; s < 40; ++s) {  // 2 s
    batch.step(zero);
    for (int i = 0; i < 4; ++i) {
      const btVector3& p = env.ant_state(i).position;
      ASSERT_TRUE(umaze_open(p.x(), p.y()))
          << "throw " << i << " step " << s << " at " << p.x() << ", " << p.y();
      max_travel[i] =
          std::max<float>(max_travel[i], std::hypot(p.x() - throws[i].x, p.y() - throws[i].y));
    }
  }
  // It did reach the wall: its feet (0.96 m out along x and y at the zero pose) touch 1.04 m on.
  for (int i = 0; i < 4; ++i) EXPECT_GT(max_travel[i], 1.1f) << i;
}

TEST(AntMaze, FlippedAntKeepsGoing) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("antmaze-umaze", 2), pool, BatchConfig{1, 2});
  batch.reset();
  auto& env = static_cast<AntMazeEnv&>(batch.instances());
  env.body(1).set_pose(btQuaternion(btVector3(1, 0, 0), float(M_PI)), 0.4f);
  for (int s = 0; s < 20; ++s) {
    batch.step(std::vector<float>(16, 0.0f));
    EXPECT_FALSE(batch.terminated()[1]);  // AntMaze ignores the Ant's health
  }
}

TEST(AntMaze, SuccessAndRewardsFollowTheGoalDistance) {
  ThreadPool pool(1);
  const int n = 4;
  BatchEnv batch(make_env("antmaze-umaze", n), pool, BatchConfig{6, 4});
  RewardKernel dense = builtin_reward_kernel("antmaze_umaze_dense");
  RewardKernel sparse = builtin_reward_kernel("antmaze_umaze_sparse");
  batch.set_reward(sparse.fn());
  batch.reset();
  auto& env = static_cast<AntMazeEnv&>(batch.instances());
  // Goals at 0.3, 0.44, 0.46 and 3 m from where each ant is after one zero-action step.
  std::vector<float> zero(n * 8, 0.0f);
  batch.step(zero);
  const float offsets[n] = {0.3f, 0.44f, 0.46f, 3.0f};
  for (int i = 0; i < n; ++i) {
    const btVector3& p = env.ant_state(i).position;
    env.set_goal(i, p.x() + offsets[i], p.y());
  }
  const AntMazeEnv& view = env;
  std::vector<btVector3> before;
  for (int i = 0; i < n; ++i) before.push_back(view.ant_state(i).position);
  batch.step(zero);
  std::vector<float> dense_reward(n);
  dense(batch.state(), 0, n, dense_reward.data());
  const EnvSpec& spec = antmaze_umaze_spec();
  int achieved = spec.schema.first_column(spec.goal.achieved_variable);
  int desired = spec.schema.first_column(spec.goal.desired_variable);
  for (int i = 0; i < n; ++i) {
    float d = std::hypot(batch.state().at(achieved, i) - batch.state().at(desired, i),
                         batch.state().at(achieved + 1, i) - batch.state().at(desired + 1, i));
    ASSERT_NEAR(d, offsets[i], 0.01f);  // a resting ant barely moves in one step
    bool hit = d <= 0.45f;
    EXPECT_EQ(batch.success()[i], hit) << i;
    EXPECT_EQ(batch.reward()[i],
              hit ? spec.goal.sparse_success_reward : spec.goal.sparse_failure_reward)
        << i;
    EXPECT_NEAR(dense_reward[i], std::exp(-d), 1e-6f);
    const float* obs = batch.obs() + static_cast<size_t>(i) * spec.obs_dim();
    const GoalObsOffsets at = goal_obs_offsets(spec);
    EXPECT_EQ(obs[at.achieved], batch.state().at(achieved, i));
    EXPECT_EQ(obs[at.achieved + 1], batch.state().at(achieved + 1, i));
    EXPECT_EQ(obs[at.desired], batch.state().at(desired, i));
    EXPECT_EQ(obs[at.desired + 1], batch.state().at(desired + 1, i));
    EXPECT_NEAR(batch.state().at(spec.schema.column_of("goal_distance"), i), d, 1e-5f);
  }
  EXPECT_EQ(batch.success()[0] + batch.success()[1] + batch.success()[2] + batch.success()[3], 2);
}

TEST(AntMaze, EpisodeMetricsSummariseTheEpisode) {
  ThreadPool pool(2);
  const int n = 16;
  BatchEnv batch(make_env("antmaze-umaze", n), pool, BatchConfig{12, 8});
  batch.reset();
  auto& env = static_cast<AntMazeEnv&>(batch.instances());
  std::vector<MazeEpisode> episodes;
  for (int i = 0; i < n; ++i) episodes.push_back(env.episode(i));
  Rng rng(8, 0);
  std::vector<float> actions(n * 8);
  for (int s = 0; s < 700; ++s) {
    for (float& a : actions) a = rng.uniform(-1, 1);
    batch.step(actions);
  }
  for (int i = 0; i < n; ++i) {
    ASSERT_TRUE(batch.truncated()[i]);
    const float* obs = batch.final_obs() + static_cast<size_t>(i) * batch.obs_dim();
    const float* m = batch.last_metrics(i);
    const GoalObsOffsets at = goal_obs_offsets(batch.spec());
    float d =
        std::hypot(obs[at.achieved] - obs[at.desired], obs[at.achieved + 1] - obs[at.desired + 1]);
    EXPECT_NEAR(m[0], d, 1e-5f);
    EXPECT_LE(m[1], m[0]);
    EXPECT_EQ(m[2], batch.last_episode(i).success ? 1.0f : 0.0f);
    EXPECT_NEAR(m[3], distance2(episodes[i].goal, episodes[i].start), 1e-5f);
    EXPECT_EQ(batch.last_episode(i).length, 700);
  }
}

std::vector<float> antmaze_rollout(int threads, int block) {
  ThreadPool pool(threads);
  const int n = 32;
  BatchEnv batch(make_env("antmaze-umaze", n), pool, BatchConfig{17, block});
  batch.set_groups(
      {{16, builtin_reward_kernel("antmaze_umaze_dense").fn(), {}},
       {16, builtin_reward_kernel("antmaze_umaze_sparse").fn(), GoalRanges{{3}, {6}}}});
  batch.reset();
  Rng rng(3, 0);
  std::vector<float> actions(n * 8), out;
  for (int s = 0; s < 150; ++s) {
    for (float& a : actions) a = rng.uniform(-1, 1);
    batch.step(actions);
    out.insert(out.end(), batch.obs(), batch.obs() + n * 31);
    out.insert(out.end(), batch.reward(), batch.reward() + n);
  }
  return out;
}

TEST(AntMaze, DeterministicAcrossThreadsAndBlockSizes) {
  std::vector<float> base = antmaze_rollout(1, 4);
  std::vector<float> two = antmaze_rollout(2, 4);
  std::vector<float> big = antmaze_rollout(2, 32);
  ASSERT_EQ(base.size(), two.size());
  EXPECT_TRUE(base == two);
  EXPECT_TRUE(base == big);
}

TEST(AntMaze, BadInputIsRejectedWithClearErrors) {
  try {
    make_env("antmaze-umaze", 0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "env 'antmaze-umaze': num_envs must be >= 1 (got 0)");
  }
  try {
    AntMazeEnv env(-1);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "antmaze-umaze: num_envs must be >= 1 (got -1)");
  }
  ThreadPool pool(1);
  BatchEnv batch(make_env("antmaze-umaze", 2), pool, BatchConfig{1, 2});
  try {
    batch.set_groups({{2, nullptr, GoalRanges{{}, {5.0f}}}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "BatchEnv::set_groups: group 0 has 0 goal ranges, env 'antmaze-umaze' has 1");
  }
}

}  // namespace
}  // namespace curricullm
