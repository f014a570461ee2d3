#include "robots/antmaze_env.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace curricullm {

namespace {

// Episode metric indices (indexed_metric_names).
enum AntMazeMetric {
  kFinalDistanceMetric,
  kMinDistanceMetric,
  kSuccessMetric,
  kStartGoalDistanceMetric,
  kNumAntMazeMetrics
};

// Schema variable indices: indexed_schema() puts each variable at its own.
enum AntMazeVariable {
  kTorsoCoordinate,
  kTorsoOrientation,
  kTorsoVelocity,
  kTorsoAngularVelocity,
  kGoalPos,
  kGoalDistance,
  kNumAntMazeVariables
};

// Observation fields: Gymnasium-Robotics' `observation` (the Ant-v4 one without x, y), then
// achieved_goal and desired_goal, as SB3 flattens the dict observation.
enum AntMazeObsField {
  kObsTorsoZ,
  kObsTorsoQuat,
  kObsJointPos,
  kObsTorsoLinVel,
  kObsTorsoAngVel,
  kObsJointVel,
  kObsAchievedGoal,
  kObsDesiredGoal,
  kNumAntMazeObsFields
};

ObsLayout antmaze_obs_layout() {
  return indexed_obs_layout(
      "antmaze-umaze", kNumAntMazeObsFields,
      {{kObsTorsoZ, {"torso_z", 1, "torso height (m)"}},
       {kObsTorsoQuat, {"torso_quat", 4, "torso orientation quaternion (w, x, y, z)"}},
       {kObsJointPos, {"joint_pos", kAntJoints, "hinge angles (rad), observation order"}},
       {kObsTorsoLinVel, {"torso_lin_vel", 3, "torso linear velocity, world frame (m/s)"}},
       {kObsTorsoAngVel, {"torso_ang_vel", 3, "torso angular velocity, torso frame (rad/s)"}},
       {kObsJointVel, {"joint_vel", kAntJoints, "hinge velocities (rad/s)"}},
       {kObsAchievedGoal, {"achieved_goal", 2, "torso xy (m)"}},
       {kObsDesiredGoal, {"desired_goal", 2, "goal xy (m)"}}});
}

// Gymnasium-Robotics maps.U_MAZE (ant_facts.md 7.2).
constexpr int kUMaze[kUMazeRows][kUMazeCols] = {
    {1, 1, 1, 1, 1}, {1, 0, 0, 0, 1}, {1, 1, 1, 0, 1}, {1, 0, 0, 0, 1}, {1, 1, 1, 1, 1}};
constexpr float kMapCentreX = kUMazeCols / 2.0f * kMazeScaling;  // 10
constexpr float kMapCentreY = kUMazeRows / 2.0f * kMazeScaling;  // 10
constexpr float kPositionNoise = 0.25f * kMazeScaling;           // +-1 m per axis
constexpr float kResetMinCellDistance = 0.5f * kMazeScaling;     // start cell centre > 2 m away

struct OpenCells {
  std::vector<std::array<int, 2>> cells;
  OpenCells() {
    for (int i = 0; i < kUMazeRows; ++i)
      for (int j = 0; j < kUMazeCols; ++j)
        if (!kUMaze[i][j]) cells.push_back({i, j});
  }
};

const OpenCells& open_cells() {
  static const OpenCells c;
  return c;
}

// The wall solid as maximal rectangles of wall cells (greedy: extend right, then down).
std::vector<WallBox> make_wall_boxes() {
  std::vector<WallBox> out;
  bool used[kUMazeRows][kUMazeCols] = {};
  for (int i = 0; i < kUMazeRows; ++i)
    for (int j = 0; j < kUMazeCols; ++j) {
      if (!kUMaze[i][j] || used[i][j]) continue;
      int j1 = j;
      while (j1 + 1 < kUMazeCols && kUMaze[i][j1 + 1] && !used[i][j1 + 1]) ++j1;
      int i1 = i;
      for (bool full = true; full && i1 + 1 < kUMazeRows;) {
        for (int c = j; c <= j1; ++c) full = full && kUMaze[i1 + 1][c] && !used[i1 + 1][c];
        if (full) ++i1;
      }
      for (int r = i; r <= i1; ++r)
        for (int c = j; c <= j1; ++c) used[r][c] = true;
      btVector3 half((j1 - j + 1) * kMazeScaling / 2, (i1 - i + 1) * kMazeScaling / 2,
                     kMazeHeight * kMazeScaling / 2);
      out.push_back({btVector3(j * kMazeScaling - kMapCentreX + half.x(),
                               kMapCentreY - i * kMazeScaling - half.y(), half.z()),
                     half});
    }
  return out;
}

struct WallShapes {  // one box shape per wall box
  std::vector<std::unique_ptr<btBoxShape>> boxes;
  WallShapes() {
    for (const WallBox& b : umaze_wall_boxes())
      boxes.push_back(std::make_unique<btBoxShape>(b.half_extents));
  }
};

WallShapes& wall_shapes() {
  static WallShapes w;  // immutable after construction; shared by every world
  return w;
}

EnvSpec make_antmaze_spec() {
  EnvSpec s;
  s.name = "antmaze-umaze";
  s.robot_description =
      "The ant is a 3D robot consisting of one torso (free rotational body, a sphere of radius "
      "0.25 m) with four legs attached to it, each leg having two body parts (a hip joint "
      "rotating about the vertical axis, +-30 deg, and an ankle joint, 30-70 deg), driven by "
      "torque motors (150 N m at full action); total mass 0.91 kg. The policy acts at 20 Hz "
      "with 8 actions in [-1, 1]. It walks in a closed U-shaped maze of 4 m x 4 m cells with "
      "2 m tall walls: the open cells are the top corridor (x from -6 to 6 m, y from 2 to 6 m), "
      "the right passage (x from 2 to 6 m, y from -2 to 2 m) and the bottom corridor (x from -6 "
      "to 6 m, y from -6 to -2 m); everything else within x, y in [-10, 10] m is wall.";
  s.target_task =
      "Reach the target goal in the closed maze: move the torso so that torso_coordinate comes "
      "within 0.45 m of goal_pos (the episode is a success when it ends there). The goal may "
      "lie on the other side of the maze's inner wall, so the ant must walk around it.";
  s.initial_state =
      "Each episode starts with the ant standing upright (torso 0.75 m high, torso_orientation "
      "(1, 0, 0, 0), joints at 0, at rest) at a random position in an open cell, and a goal "
      "drawn at a random position in another open cell; goal_dist_threshold limits the "
      "distance between the two.";
  s.schema = indexed_schema(
      "antmaze-umaze", kNumAntMazeVariables,
      {
          {kTorsoCoordinate, {"torso_coordinate", 2, "m", {1.0f}, "xy coordinate of the torso"}},
          {kTorsoOrientation,
           {"torso_orientation",
            4,
            "",
            {1.0f},
            "orientation of the torso as a unit quaternion (w, x, y, z); (1, 0, 0, 0) upright"}},
          {kTorsoVelocity,
           {"torso_velocity", 2, "m/s", {1.0f}, "xy velocities of the torso (world frame)"}},
          {kTorsoAngularVelocity,
           {"torso_angular_velocity",
            3,
            "rad/s",
            {1.0f},
            "xyz angular velocities of the torso (torso frame)"}},
          {kGoalPos, {"goal_pos", 2, "m", {1.0f}, "final xy goal position of the ant"}},
          {kGoalDistance,
           {"goal_distance",
            1,
            "m",
            {1.0f},
            "distance between the final goal and the current torso xy position"}},
      });
  s.obs = antmaze_obs_layout();
  s.action_dim = kAntJoints;
  s.max_episode_steps = 700;
  s.control_dt = kAntPhysicsDt * kAntFrameSkip;
  s.physics_substeps = kAntFrameSkip;
  s.goal_space = {{"goal_dist_threshold", kAntMazeUnlimitedDistance, kAntMazeUnlimitedDistance,
                   3.0f, kAntMazeUnlimitedDistance, "m",
                   "maximum distance between the ant's initial position and the goal position "
                   "(15 = no limit: the farthest start and goal are 14.1 m apart)"}};
  s.termination_causes = {"nonfinite_state"};
  // The official CurricuLLM code normalises the torso velocity x2 and its angular velocity x0.5.
  const auto& v = s.schema.variables();  // names derived from the schema, never retyped
  s.paper_scales = {{v[kTorsoVelocity].name, {2.0f}}, {v[kTorsoAngularVelocity].name, {0.5f}}};
  s.human_reward = "antmaze_umaze_dense";
  s.goal.dim = 2;
  s.goal.achieved_variable = kTorsoCoordinate;
  s.goal.desired_variable = kGoalPos;
  s.goal.achieved_obs_field = "achieved_goal";
  s.goal.desired_obs_field = "desired_goal";
  s.goal.success_distance = kAntMazeSuccessDistance;
  // The U's centreline through the open cells' centres: top corridor left to right, down the
  // right passage, bottom corridor right to left.
  for (auto [i, j] : {std::pair{1, 1}, {1, 3}, {3, 3}, {3, 1}})
    s.goal.route.push_back(umaze_cell_centre(i, j));
  s.goal.success_inclusive = true;  // Gymnasium-Robotics AntMaze: d <= 0.45
  s.goal.sparse_success_reward = 1;
  s.goal.sparse_failure_reward = 0;
  s.metric_names = indexed_metric_names(s.name, kNumAntMazeMetrics,
                                        {{kFinalDistanceMetric, {"final_distance"}},
                                         {kMinDistanceMetric, {"min_distance"}},
                                         {kSuccessMetric, {"success"}},
                                         {kStartGoalDistanceMetric, {"start_goal_distance"}}});
  return s;
}

float planar_distance(const std::array<float, 2>& a, const std::array<float, 2>& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1]);
}

std::array<float, 2> noisy_centre(Rng& rng, const std::array<int, 2>& cell) {
  std::array<float, 2> c = umaze_cell_centre(cell[0], cell[1]);
  c[0] += rng.uniform(-kPositionNoise, kPositionNoise);
  c[1] += rng.uniform(-kPositionNoise, kPositionNoise);
  return c;
}

}  // namespace

bool umaze_wall(int i, int j) {
  if (i < 0 || i >= kUMazeRows || j < 0 || j >= kUMazeCols) return true;
  return kUMaze[i][j] != 0;
}

std::array<float, 2> umaze_cell_centre(int i, int j) {
  return {(j + 0.5f) * kMazeScaling - kMapCentreX, kMapCentreY - (i + 0.5f) * kMazeScaling};
}

bool umaze_cell_of(float x, float y, int& i, int& j) {
  i = static_cast<int>(std::floor((kMapCentreY - y) / kMazeScaling));
  j = static_cast<int>(std::floor((x + kMapCentreX) / kMazeScaling));
  return i >= 0 && i < kUMazeRows && j >= 0 && j < kUMazeCols;
}

const std::vector<WallBox>& umaze_wall_boxes() {
  static const std::vector<WallBox> boxes = make_wall_boxes();
  return boxes;
}

bool umaze_open(float x, float y) {
  int i, j;
  return umaze_cell_of(x, y, i, j) && !umaze_wall(i, j);
}

MazeEpisode sample_umaze_episode(Rng& rng, float threshold_lo, float threshold_hi) {
  const std::vector<std::array<int, 2>>& cells = open_cells().cells;
  const uint32_t n = static_cast<uint32_t>(cells.size());
  MazeEpisode best;
  best.threshold = rng.uniform(threshold_lo, threshold_hi);
  float best_distance = INFINITY;
  for (int trial = 1; trial <= kAntMazeMaxTrials; ++trial) {
    std::array<float, 2> goal = noisy_centre(rng, cells[rng.below(n)]);
    std::array<int, 2> start_cell;
    do {
      start_cell = cells[rng.below(n)];
    } while (planar_distance(umaze_cell_centre(start_cell[0], start_cell[1]), goal) <=
             kResetMinCellDistance);
    std::array<float, 2> start = noisy_centre(rng, start_cell);
    float d = planar_distance(goal, start);
    if (d < best_distance) best_distance = d, best.goal = goal, best.start = start;
    best.trials = trial;
    if (d <= best.threshold) {
      best.goal = goal, best.start = start;
      break;
    }
  }
  return best;
}

const EnvSpec& antmaze_umaze_spec() {
  static const EnvSpec spec = make_antmaze_spec();
  return spec;
}

AntMazeEnv::Instance::Instance() {
  world.add_static(&shared_floor_shape(), btTransform::getIdentity(), 1.0f);
  WallShapes& shapes = wall_shapes();
  const std::vector<WallBox>& walls = umaze_wall_boxes();
  for (size_t b = 0; b < walls.size(); ++b)
    world.add_static(shapes.boxes[b].get(),
                     btTransform(btQuaternion::getIdentity(), walls[b].centre), 1.0f);
}

AntMazeEnv::AntMazeEnv(int num_envs) {
  if (num_envs <= 0)
    throw std::invalid_argument("antmaze-umaze: num_envs must be >= 1 (got " +
                                std::to_string(num_envs) + ")");
  envs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) envs_.push_back(std::make_unique<Instance>());
}

AntMazeEnv::~AntMazeEnv() = default;

float AntMazeEnv::distance(const Instance& e) {
  return std::hypot(static_cast<float>(e.state.position.x()) - e.episode.goal[0],
                    static_cast<float>(e.state.position.y()) - e.episode.goal[1]);
}

void AntMazeEnv::reset(int env, Rng& rng, const GoalRanges& goals) {
  Instance& e = *envs_[env];
  e.episode = sample_umaze_episode(rng, goals.lo[0], goals.hi[0]);
  e.body.reset(rng, e.episode.start[0], e.episode.start[1], 0.0f);
  e.state = e.body.read();
  e.min_distance = distance(e);
}

void AntMazeEnv::step(int env, const float* action, Rng&, const GoalRanges&) {
  Instance& e = *envs_[env];
  e.body.step(action);
  e.state = e.body.read();
  float d = distance(e);
  if (d < e.min_distance) e.min_distance = d;
}

void AntMazeEnv::write_state(int env, StateRow& row) {
  const Instance& e = *envs_[env];
  const AntState& s = e.state;
  row.set(kTorsoCoordinate, 0, s.position.x());
  row.set(kTorsoCoordinate, 1, s.position.y());
  row.set(kTorsoOrientation, 0, s.orientation.w());
  row.set(kTorsoOrientation, 1, s.orientation.x());
  row.set(kTorsoOrientation, 2, s.orientation.y());
  row.set(kTorsoOrientation, 3, s.orientation.z());
  row.set(kTorsoVelocity, 0, s.lin_vel_world.x());
  row.set(kTorsoVelocity, 1, s.lin_vel_world.y());
  for (int k = 0; k < 3; ++k) row.set(kTorsoAngularVelocity, k, s.ang_vel_body[k]);
  row.set(kGoalPos, e.episode.goal.data());
  row.set(kGoalDistance, distance(e));
}

void AntMazeEnv::write_obs(int env, float* obs) {
  const Instance& e = *envs_[env];
  const AntState& s = e.state;
  ObsRow row(spec().obs, obs);
  const float quat[4] = {
      static_cast<float>(s.orientation.w()), static_cast<float>(s.orientation.x()),
      static_cast<float>(s.orientation.y()), static_cast<float>(s.orientation.z())};
  const float achieved[2] = {static_cast<float>(s.position.x()),
                             static_cast<float>(s.position.y())};
  row.set(kObsTorsoZ, static_cast<float>(s.position.z()));
  row.set(kObsTorsoQuat, quat);
  for (int j = 0; j < kAntJoints; ++j) row.set(kObsJointPos, j, s.joint_pos[j]);
  for (int i = 0; i < 3; ++i) row.set(kObsTorsoLinVel, i, s.lin_vel_world[i]);
  for (int i = 0; i < 3; ++i) row.set(kObsTorsoAngVel, i, s.ang_vel_body[i]);
  for (int j = 0; j < kAntJoints; ++j) row.set(kObsJointVel, j, s.joint_vel[j]);
  row.set(kObsAchievedGoal, achieved);
  row.set(kObsDesiredGoal, e.episode.goal.data());
  row.zero_nonfinite();  // never hand NaN to a policy; status() ends such an episode
}

EnvStatus AntMazeEnv::status(int env) {
  const Instance& e = *envs_[env];
  EnvStatus st;
  if (!e.state.finite()) {
    st.cause = kFirstEnvCause;
    return st;
  }
  st.success = spec().goal.reached(distance(e));
  return st;
}

void AntMazeEnv::episode_metrics(int env, float* out) {
  const Instance& e = *envs_[env];
  float d = distance(e);
  out[kFinalDistanceMetric] = d;
  out[kMinDistanceMetric] = e.min_distance;
  out[kSuccessMetric] = spec().goal.reached(d) ? 1.0f : 0.0f;
  out[kStartGoalDistanceMetric] = planar_distance(e.episode.goal, e.episode.start);
}

}  // namespace curricullm
