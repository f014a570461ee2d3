// The `antmaze-umaze` env: Gymnasium-Robotics AntMaze_UMaze-v4 (facts: ant_facts.md section 7)
// on Bullet, with the project's Ant (robots/ant_body.h).
//
// Maze: U_MAZE (5 x 5 cells, 1 = wall), scaling 4 m per cell, walls 2 m tall (maze_height 0.5 x
// scaling). Cell (i, j) (row i from the top, column j from the left) has its centre at
// x = (j + 0.5) * 4 - 10, y = 10 - (i + 0.5) * 4. The 16 wall cells are built as 5 static boxes
// (maximal rectangles of wall cells: the same solid as one box per cell, without internal seams),
// on a floor plane; friction 1 as the Ant's.
//
// Episodes: continuing task (never terminates; the Ant's healthy test is ignored as in
// AntMaze), truncated after 700 steps (35 s at 20 Hz). Success iff |torso_xy - goal| <= 0.45 m.
// Reset (maze_v4): goal = a uniformly drawn open cell's centre + U(-1, 1)^2 m; start = a
// uniformly drawn open cell whose centre is more than 2 m from the goal (redrawn otherwise),
// + U(-1, 1)^2 m; the Ant stands upright at (start, 0.75 m), joints 0, at rest (AntMaze's reset
// noise is 0). CurricuLLM's goal_dist_threshold then redraws the pair (goal and start) while
// their distance exceeds the episode's threshold (at most kAntMazeMaxTrials pairs; should all
// fail, the closest pair drawn is used, which the tests show does not happen above 3 m).
//
// Route (GoalConditioning::route): the U's centreline through the corner and end cells' centres,
// (-4, 4) -> (4, 4) -> (4, -4) -> (-4, -4); the builtin designer's dense reward follows it around
// the inner wall (straight at a goal behind the wall, an ant walks into the wall).
//
// Goal space: `goal_dist_threshold` (m): each episode draws its threshold uniformly from the
// group's [lo, hi], so no episode starts farther than hi from its goal. Unlimited (the official
// `None`, the target task) is expressed as kAntMazeUnlimitedDistance = 15 m, more than the
// largest possible start-goal distance (opposite corner cells, 8 m apart in x and y, plus 1 m of
// noise each: sqrt(10^2 + 10^2) = 14.1 m); target range [15, 15], outer bounds [3, 15]
// (CurricuLLM's prompt: minimum 3).
//
// Schema (the names CurricuLLM's AntMaze prompt gives the LLM; SI units, scale 1 so that the
// HER goal variables are raw positions): torso_coordinate (= achieved goal), torso_orientation
// (quaternion w, x, y, z), torso_velocity (world xy), torso_angular_velocity (torso frame, as
// MuJoCo's free joint), goal_pos (= desired goal), goal_distance.
// Policy observation (31): the Ant's 27-d Gymnasium observation (torso z, quaternion w x y z,
// 8 joint angles, torso linear velocity (world), angular velocity (torso frame), 8 joint
// velocities; joints in qpos order), then the achieved goal (torso x, y) and the desired goal
// (goal x, y) at offset 29.
// Per-episode metrics: final_distance, min_distance, success (final step), start_goal_distance.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "core/env.h"
#include "robots/ant_body.h"

namespace curricullm {

constexpr int kUMazeRows = 5, kUMazeCols = 5;
constexpr float kMazeScaling = 4.0f;
constexpr float kMazeHeight = 0.5f;  // wall height = kMazeHeight * kMazeScaling = 2 m
constexpr float kAntMazeSuccessDistance = 0.45f;
constexpr float kAntMazeUnlimitedDistance = 15.0f;
constexpr int kAntMazeMaxTrials = 1000;

// True for wall cells and for any (i, j) outside the map.
bool umaze_wall(int i, int j);
std::array<float, 2> umaze_cell_centre(int i, int j);
// The cell holding (x, y) (Gymnasium's cell_xy_to_rowcol); false outside the map.
bool umaze_cell_of(float x, float y, int& i, int& j);
// (x, y) lies in an open cell.
bool umaze_open(float x, float y);
// The static wall boxes the env builds (maximal rectangles of wall cells).
struct WallBox {
  btVector3 centre, half_extents;
};
const std::vector<WallBox>& umaze_wall_boxes();

struct MazeEpisode {
  std::array<float, 2> goal{}, start{};
  float threshold = 0;  // the episode's goal_dist_threshold
  int trials = 0;       // (goal, start) pairs drawn
};
// maze_v4's goal and reset sampling with CurricuLLM's distance threshold (drawn in [lo, hi]).
MazeEpisode sample_umaze_episode(Rng& rng, float threshold_lo, float threshold_hi);

const EnvSpec& antmaze_umaze_spec();

class AntMazeEnv : public EnvInstances {
 public:
  explicit AntMazeEnv(int num_envs);
  ~AntMazeEnv() override;
  const EnvSpec& spec() const override { return antmaze_umaze_spec(); }
  int num_envs() const override { return static_cast<int>(envs_.size()); }
  void reset(int env, Rng& rng, const GoalRanges& goals) override;
  void step(int env, const float* action, Rng& rng, const GoalRanges& goals) override;
  void write_state(int env, StateRow& row) override;
  void write_obs(int env, float* obs) override;
  EnvStatus status(int env) override;
  void episode_metrics(int env, float* out) override;

  // For tests.
  AntBody& body(int env) { return envs_[env]->body; }
  const AntState& ant_state(int env) const { return envs_[env]->state; }
  const MazeEpisode& episode(int env) const { return envs_[env]->episode; }
  // Moves the goal of env `env` (for tests of the success test and the rewards).
  void set_goal(int env, float x, float y) { envs_[env]->episode.goal = {x, y}; }

 private:
  struct Instance {
    BulletWorld world;
    AntBody body{world};
    AntState state;
    MazeEpisode episode;
    float min_distance = 0;
    Instance();
  };
  static float distance(const Instance& e);
  std::vector<std::unique_ptr<Instance>> envs_;
};

}  // namespace curricullm
