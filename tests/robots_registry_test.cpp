// Every registered env against its own declarations: the observation it writes is exactly its
// ObsLayout, goal envs carry their achieved and desired goals where the layout says (equal to
// the schema's goal variables), and the success the batch reports is GoalConditioning::reached.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "core/batch_env.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

TEST(Registry, EveryEnvWritesExactlyItsDeclaredObservation) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (const EnvEntry& entry : env_registry()) {
    const EnvSpec& spec = entry.spec();
    SCOPED_TRACE(spec.name);
    ASSERT_GT(spec.obs.dim(), 0);
    EXPECT_EQ(spec.obs_dim(), spec.obs.dim());
    ThreadPool pool(1);
    BatchEnv batch(make_env(spec.name, 4), pool, BatchConfig{3, 64});
    batch.reset();
    std::vector<float> obs(spec.obs.dim() + 8, nan);
    for (int env = 0; env < 4; ++env) {
      std::fill(obs.begin(), obs.end(), nan);
      batch.instances().write_obs(env, obs.data());
      for (int k = 0; k < spec.obs.dim(); ++k)
        ASSERT_TRUE(std::isfinite(obs[k])) << "entry " << k << " not written";
      for (size_t k = spec.obs.dim(); k < obs.size(); ++k)
        ASSERT_TRUE(std::isnan(obs[k])) << "wrote past the layout at " << k;
      for (int k = 0; k < spec.obs.dim(); ++k)
        ASSERT_EQ(obs[k], batch.obs()[env * spec.obs.dim() + k]);
    }
  }
}

TEST(Registry, GoalEnvsPlaceTheirGoalsAsDeclaredAndReportReachedAsSuccess) {
  int goal_envs = 0;
  for (const EnvEntry& entry : env_registry()) {
    const EnvSpec& spec = entry.spec();
    if (spec.goal.dim <= 0) {
      EXPECT_THROW(goal_obs_offsets(spec), std::logic_error);
      continue;
    }
    SCOPED_TRACE(spec.name);
    ++goal_envs;
    const GoalObsOffsets at = goal_obs_offsets(spec);
    const Schema& schema = spec.schema;
    const int achieved = schema.first_column(spec.goal.achieved_variable);
    const int desired = schema.first_column(spec.goal.desired_variable);
    EXPECT_EQ(schema.variables()[spec.goal.achieved_variable].width, spec.goal.dim);
    EXPECT_EQ(schema.variables()[spec.goal.desired_variable].width, spec.goal.dim);
    ThreadPool pool(1);
    const int n = 32;
    BatchEnv batch(make_env(spec.name, n), pool, BatchConfig{5, 64});
    batch.reset();
    std::vector<float> actions(static_cast<size_t>(n) * spec.action_dim);
    Rng rng(11, 0);
    for (int step = 0; step < 3; ++step) {
      for (float& a : actions) a = rng.uniform(-1.0f, 1.0f);
      batch.step(actions);
      for (int i = 0; i < n; ++i) {
        if (batch.done(i)) continue;  // obs is the next episode's, success the last step's
        const float* obs = batch.obs() + static_cast<size_t>(i) * spec.obs_dim();
        std::vector<float> a(spec.goal.dim), d(spec.goal.dim);
        for (int c = 0; c < spec.goal.dim; ++c) {
          a[c] = batch.state().at(achieved + c, i);
          d[c] = batch.state().at(desired + c, i);
          ASSERT_EQ(obs[at.achieved + c], a[c]) << "env " << i;
          ASSERT_EQ(obs[at.desired + c], d[c]) << "env " << i;
        }
        EXPECT_EQ(static_cast<bool>(batch.success()[i]),
                  spec.goal.reached(spec.goal.distance(a.data(), d.data())))
            << "env " << i;
      }
    }
  }
  EXPECT_EQ(goal_envs, 4);  // fetch-push, fetch-slide, antmaze-umaze, point-reach
}

TEST(Registry, GoalSuccessBoundaryFollowsEachEnvsOwnTest) {
  GoalConditioning fetch, maze;
  fetch.dim = maze.dim = 1;
  fetch.success_distance = 0.05f;
  maze.success_distance = 0.45f;
  maze.success_inclusive = true;
  EXPECT_FALSE(fetch.reached(0.05f));
  EXPECT_TRUE(fetch.reached(0.0499f));
  EXPECT_TRUE(maze.reached(0.45f));
  EXPECT_FALSE(maze.reached(0.4501f));
  const float a = 1.0f, b = 1.25f;
  EXPECT_EQ(maze.sparse_reward(&a, &b), maze.sparse_success_reward);
}

}  // namespace
}  // namespace curricullm
