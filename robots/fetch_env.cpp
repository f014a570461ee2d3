#include "robots/fetch_env.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include "robots/bullet_world.h"  // mass helpers

namespace curricullm {

namespace {

// Episode metric indices (indexed_metric_names).
enum FetchMetric {
  kFinalDistanceMetric,
  kMinDistanceMetric,
  kSuccessMetric,
  kObjectMovedMetric,
  kNumFetchMetrics
};

// Schema variable indices: indexed_schema() puts each variable at its own.
enum FetchVariable {
  kEndEffectorPosition,
  kBlockPosition,
  kBlockVelocity,  // relative to the gripper (Push) or absolute (Slide)
  kEndEffectorLinearVelocity,
  kGoalPosition,
  kNumFetchVariables
};

// Observation fields (Gymnasium's `observation` in its order, then the desired goal).
enum FetchObsField {
  kObsGripPos,
  kObsObjectPos,  // = the achieved goal
  kObsObjectRelPos,
  kObsGripperState,
  kObsObjectRot,
  kObsObjectVelp,
  kObsObjectVelr,
  kObsGripVelp,
  kObsGripperVel,
  kObsDesiredGoal,
  kNumFetchObsFields
};

ObsLayout fetch_obs_layout(const std::string& env, const char* object) {
  const std::string o = object;
  return indexed_obs_layout(
      env, kNumFetchObsFields,
      {{kObsGripPos, {"grip_pos", 3, "gripper position (m)"}},
       {kObsObjectPos, {"object_pos", 3, o + " position (m); the achieved goal"}},
       {kObsObjectRelPos, {"object_rel_pos", 3, o + " position minus gripper position (m)"}},
       {kObsGripperState, {"gripper_state", 2, "finger positions (0: the fingers are blocked)"}},
       {kObsObjectRot, {"object_rot", 3, o + " orientation as Gymnasium's Euler angles (rad)"}},
       {kObsObjectVelp,
        {"object_velp", 3, o + " velocity relative to the gripper x dt (m per step)"}},
       {kObsObjectVelr, {"object_velr", 3, o + " angular velocity x dt (rad per step)"}},
       {kObsGripVelp, {"grip_velp", 3, "gripper velocity x dt (m per step)"}},
       {kObsGripperVel, {"gripper_vel", 2, "finger velocities (0: blocked)"}},
       {kObsDesiredGoal, {"desired_goal", 3, "goal position (m)"}}});
}

constexpr btScalar kControlDt = kFetchPhysicsDt * kFetchSubsteps;  // 0.04 s
constexpr btScalar kObjectMass = 2;
constexpr btScalar kGripperMass = 8;                  // the model's two 4 kg fingers
constexpr btScalar kGripperFriction = 1;              // finger geoms: friction 1
constexpr btScalar kFingerBottomBelowGrip = 0.0136f;  // grip rests at table top + 0.0136 m
const btVector3 kFingerHalfExtents(0.0135f, 0.023f, 0.0385f);
const btScalar kGripToFingerCentre = kFingerHalfExtents.z() - kFingerBottomBelowGrip;
constexpr btScalar kGripperMaxAccel = 250;  // m/s^2 (2 kN on 8 kg): reaches 1.25 m/s in 5 ms
constexpr btScalar kReachXY = 0.35f, kReachAbove = 0.45f;
constexpr int kGripperGroup = 64;                  // collides with the object only (see the header)
constexpr btScalar kMinObjectGripDistance = 0.1f;  // Gymnasium's rejection radius (xy)

struct SceneShapes {
  btBoxShape table;
  btBoxShape floor{btVector3(3, 3, 0.05f)};
  btBoxShape finger{kFingerHalfExtents};
  btBoxShape cube;
  btCylinderShapeZ puck;
  explicit SceneShapes(const FetchTask& t)
      : table(t.table_half_extents),
        cube(btVector3(t.object_radius, t.object_radius, t.object_half_height)),
        puck(btVector3(t.object_radius, t.object_radius, t.object_half_height)) {}
  btCollisionShape* object(const FetchTask& t) {
    return t.slide ? static_cast<btCollisionShape*>(&puck) : &cube;
  }
};

SceneShapes& shapes_for(const FetchTask& t) {
  // Immutable after construction; shared by every world of the task.
  static SceneShapes push(fetch_push_task()), slide(fetch_slide_task());
  return t.slide ? slide : push;
}

FetchTask make_push_task() {
  FetchTask t{};
  t.name = "fetch-push";
  t.slide = false;
  t.initial_grip = btVector3(1.3482f, 0.7489f, 0.4136f);
  t.table_centre = btVector3(1.3f, 0.75f, 0.2f);
  t.table_half_extents = btVector3(0.25f, 0.35f, 0.2f);
  t.table_friction = 1;
  t.object_friction = 1;
  t.object_half_height = 0.025f;
  t.object_radius = 0.025f;
  t.obj_range = 0.15f;
  t.target_range = 0.15f;
  t.target_offset = btVector3(0, 0, 0);
  return t;
}

FetchTask make_slide_task() {
  FetchTask t{};
  t.name = "fetch-slide";
  t.slide = true;
  t.initial_grip = btVector3(0.9961f, 0.7489f, 0.4136f);
  t.table_centre = btVector3(1.32441906f, 0.75018422f, 0.2f);
  t.table_half_extents = btVector3(0.625f, 0.45f, 0.2f);
  t.table_friction = 0.1f;  // x puck 1 = 0.1 for the puck, as MuJoCo's max(0.1, 0.1)
  t.object_friction = 1;
  t.object_half_height = 0.02f;
  t.object_radius = 0.025f;
  t.obj_range = 0.1f;
  t.target_range = 0.3f;
  t.target_offset = btVector3(0.4f, 0, 0);
  return t;
}

EnvSpec make_fetch_spec(const FetchTask& t) {
  EnvSpec s;
  s.name = t.name;
  const std::string arm =
      "A 7-DoF Fetch mobile manipulator with a two-fingered parallel gripper that is locked "
      "closed. The policy moves the gripper: each of its 4 actions in [-1, 1] at 25 Hz is a "
      "desired displacement dx, dy, dz of the end effector (at most 0.05 m per step and axis; "
      "the fourth action is ignored). ";
  if (!t.slide) {
    s.robot_description =
        arm +
        "A 5 cm cube (2 kg) lies on a 0.5 m x 0.7 m table whose top is at z = 0.40 m; the "
        "cube's centre rests at z = 0.425 m.";
    s.target_task =
        "Move the block to the target position on top of the table by pushing it with the "
        "gripper: the episode is a success when the block's centre is within 0.05 m of "
        "goal_position.";
  } else {
    s.robot_description =
        arm +
        "A puck (radius 0.025 m, 4 cm tall, 2 kg) lies on a long, slippery 1.25 m x 0.9 m "
        "table (friction 0.1) whose top is at z = 0.40 m; the puck's centre rests at "
        "z = 0.42 m.";
    s.target_task =
        "Hit the puck so that it slides to the target position on the long, slippery table; "
        "the target lies outside the gripper's reach, so the puck must slide there. The "
        "episode is a success when the puck's centre is within 0.05 m of goal_position.";
  }
  char start[512];
  std::snprintf(start, sizeof start,
                "Each episode starts with the gripper resting on the table at (%.2f, %.2f, %.2f) "
                "m, the %s at rest 0.10-%.2f m away from it in the horizontal plane, and a goal "
                "on the table drawn in a square of half-width target_range around the "
                "gripper's start%s.",
                t.initial_grip.x(), t.initial_grip.y(), t.initial_grip.z(),
                t.slide ? "puck" : "block", t.obj_range * std::sqrt(2.0f),
                t.slide ? " shifted 0.4 m along x" : "");
  s.initial_state = start;
  const char* object_word = t.slide ? "puck" : "block";
  std::vector<IndexedVariable> vars = {
      {kEndEffectorPosition,
       {"end_effector_position", 3, "m", {1.0f}, "xyz position of the end effector (gripper)"}},
      {kBlockPosition,
       {"block_position",
        3,
        "m",
        {1.0f},
        std::string("xyz position of the ") + object_word + " which the robot should move"}},
      {kBlockVelocity,
       {t.slide ? "block_linear_velocity" : "block_relative_linear_velocity",
        3,
        "m/s",
        {1.0f},
        t.slide ? std::string("linear velocity of the ") + object_word
                : std::string("linear velocity of the block minus linear velocity of the end "
                              "effector")}},
      {kEndEffectorLinearVelocity,
       {"end_effector_linear_velocity", 3, "m/s", {1.0f}, "linear velocity of the end effector"}},
      {kGoalPosition,
       {"goal_position",
        3,
        "m",
        {1.0f},
        "desired goal position of the " + std::string(object_word) + " in xyz (on the table)"}},
  };
  s.schema = indexed_schema(t.name, kNumFetchVariables, vars);
  s.obs = fetch_obs_layout(t.name, object_word);
  s.action_dim = 4;
  s.max_episode_steps = 50;
  s.control_dt = kControlDt;
  s.physics_substeps = kFetchSubsteps;
  s.goal_space = {{"target_range", t.target_range, t.target_range, 0, t.target_range, "m",
                   "half-width of the square (around the gripper's start" +
                       std::string(t.slide ? ", shifted 0.4 m along x" : "") +
                       ") in which the goal's xy is drawn"}};
  s.termination_causes = {"nonfinite_state"};
  // The official code reads its variables from Gymnasium-Robotics' observation, whose velocities
  // are multiplied by dt (fetch_facts.md, "observation"): metres per env step.
  const float dt = static_cast<float>(kControlDt);
  s.paper_scales = {{s.schema.variables()[kBlockVelocity].name, {dt}},
                    {s.schema.variables()[kEndEffectorLinearVelocity].name, {dt}}};
  s.human_reward = t.slide ? "fetch_slide_dense" : "fetch_push_dense";
  s.goal.dim = 3;
  s.goal.achieved_variable = kBlockPosition;
  s.goal.desired_variable = kGoalPosition;
  s.goal.achieved_obs_field = "object_pos";
  s.goal.desired_obs_field = "desired_goal";
  s.goal.success_distance = kFetchSuccessDistance;
  s.goal.success_inclusive = false;  // Gymnasium-Robotics Fetch: d < distance_threshold
  s.goal.sparse_success_reward = 0;
  s.goal.sparse_failure_reward = -1;
  s.metric_names = indexed_metric_names(s.name, kNumFetchMetrics,
                                        {{kFinalDistanceMetric, {"final_distance"}},
                                         {kMinDistanceMetric, {"min_distance"}},
                                         {kSuccessMetric, {"success"}},
                                         {kObjectMovedMetric, {"object_moved"}}});
  return s;
}

btVector3 grip_of(const btRigidBody* gripper) {
  return gripper->getCenterOfMassPosition() - btVector3(0, 0, kGripToFingerCentre);
}

btScalar clamp_abs(btScalar v, btScalar bound) {
  return std::clamp(v, -bound, bound);
}

btVector3 clamp_each(const btVector3& v, btScalar bound) {
  return btVector3(clamp_abs(v.x(), bound), clamp_abs(v.y(), bound), clamp_abs(v.z(), bound));
}

bool finite(const btVector3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

}  // namespace

const FetchTask& fetch_push_task() {
  static const FetchTask t = make_push_task();
  return t;
}

const FetchTask& fetch_slide_task() {
  static const FetchTask t = make_slide_task();
  return t;
}

const EnvSpec& fetch_push_spec() {
  static const EnvSpec s = make_fetch_spec(fetch_push_task());
  return s;
}

const EnvSpec& fetch_slide_spec() {
  static const EnvSpec s = make_fetch_spec(fetch_slide_task());
  return s;
}

btVector3 fetch_euler(const btMatrix3x3& r) {
  // Gymnasium-Robotics rotations.mat2euler on the row-major site matrix (fetch_facts.md 1.2).
  const btScalar eps4 = 4 * std::numeric_limits<btScalar>::epsilon();
  btScalar cy = std::sqrt(r[2][2] * r[2][2] + r[1][2] * r[1][2]);
  if (cy > eps4)
    return btVector3(-std::atan2(r[1][2], r[2][2]), -std::atan2(-r[0][2], cy),
                     -std::atan2(r[0][1], r[0][0]));
  return btVector3(0, -std::atan2(-r[0][2], cy), -std::atan2(-r[1][0], r[1][1]));
}

FetchEnv::FetchEnv(const FetchTask& task, int num_envs)
    : task_(task), spec_(task.slide ? &fetch_slide_spec() : &fetch_push_spec()) {
  if (num_envs <= 0)
    throw std::invalid_argument(std::string(task.name) + ": num_envs must be >= 1 (got " +
                                std::to_string(num_envs) + ")");
  SceneShapes& sh = shapes_for(task);
  MassProperties object =
      task.slide
          ? cylinder_mass_z(task.object_radius, 2 * task.object_half_height, kObjectMass)
          : box_mass(btVector3(task.object_radius, task.object_radius, task.object_half_height),
                     kObjectMass);
  MassProperties finger = box_mass(kFingerHalfExtents, kGripperMass);
  envs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) {
    auto e = std::make_unique<Instance>();
    e->world.add_static(&sh.table, btTransform(btQuaternion::getIdentity(), task.table_centre),
                        task.table_friction);
    e->world.add_static(
        &sh.floor,
        btTransform(btQuaternion::getIdentity(),
                    btVector3(task.table_centre.x(), task.table_centre.y(), -0.05f)),
        task.table_friction);
    e->object =
        e->world.add_body(sh.object(task), object.mass, object.inertia, task.object_friction);
    e->gripper = e->world.add_body(&sh.finger, finger.mass, finger.inertia, kGripperFriction,
                                   kGripperGroup, btBroadphaseProxy::DefaultFilter);
    e->gripper->setFlags(e->gripper->getFlags() | BT_DISABLE_WORLD_GRAVITY);
    e->gripper->setGravity(btVector3(0, 0, 0));
    e->gripper->setAngularFactor(0);  // always pointing down, like the mocap weld holds it
    e->gripper->setFlags(e->gripper->getFlags() & ~BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_BODY);
    envs_.push_back(std::move(e));
  }
}

FetchEnv::~FetchEnv() = default;

float FetchEnv::distance(const Instance& e) const {
  return static_cast<float>((e.object->getCenterOfMassPosition() - e.goal).length());
}

void FetchEnv::reset(int env, Rng& rng, const GoalRanges& goals) {
  Instance& e = *envs_[env];
  const FetchTask& t = task_;
  const btVector3& g = t.initial_grip;
  e.target_range = rng.uniform(goals.lo[0], goals.hi[0]);
  e.world.place(e.gripper,
                btTransform(btQuaternion::getIdentity(), g + btVector3(0, 0, kGripToFingerCentre)));
  btScalar dx, dy;
  do {
    dx = rng.uniform(-t.obj_range, t.obj_range);
    dy = rng.uniform(-t.obj_range, t.obj_range);
  } while (std::sqrt(dx * dx + dy * dy) < kMinObjectGripDistance);
  e.object_start = btVector3(g.x() + dx, g.y() + dy, t.height_offset());
  e.world.place(e.object, btTransform(btQuaternion::getIdentity(), e.object_start));
  btScalar r = e.target_range;
  btVector3 noise(rng.uniform(-r, r), rng.uniform(-r, r), rng.uniform(-r, r));
  e.goal = g + t.target_offset + noise;
  e.goal.setZ(t.height_offset());
  e.world.clear_contacts();
  e.min_distance = distance(e);
}

void FetchEnv::set_object_and_goal(int env, const btVector3& xy, const btVector3& goal_xy) {
  Instance& e = *envs_[env];
  e.object_start = btVector3(xy.x(), xy.y(), task_.height_offset());
  e.world.place(e.object, btTransform(btQuaternion::getIdentity(), e.object_start));
  e.goal = btVector3(goal_xy.x(), goal_xy.y(), task_.height_offset());
  e.world.clear_contacts();
  e.min_distance = distance(e);
}

void FetchEnv::step(int env, const float* action, Rng&, const GoalRanges&) {
  Instance& e = *envs_[env];
  const btVector3& g = task_.initial_grip;
  btVector3 start = grip_of(e.gripper);
  btVector3 target = start + kFetchActionScale * btVector3(action[0], action[1], action[2]);
  target.setX(std::clamp(target.x(), g.x() - kReachXY, g.x() + kReachXY));
  target.setY(std::clamp(target.y(), g.y() - kReachXY, g.y() + kReachXY));
  target.setZ(std::clamp(target.z(), g.z(), g.z() + kReachAbove));
  // The constant velocity that carries the grip to the target in this step, tracked with a
  // bounded acceleration (the contact solver may slow the gripper; it never overrides contacts).
  const btVector3 velocity = (target - start) / kControlDt;
  const btScalar max_dv = kGripperMaxAccel * kFetchPhysicsDt;
  for (int k = 0; k < kFetchSubsteps; ++k) {
    btVector3 v = e.gripper->getLinearVelocity();
    e.gripper->setLinearVelocity(v + clamp_each(velocity - v, max_dv));
    e.world.step(kFetchPhysicsDt);
  }
  e.min_distance = std::min(e.min_distance, distance(e));
}

FetchState FetchEnv::state(int env) const {
  const Instance& e = *envs_[env];
  FetchState s;
  s.grip = grip_of(e.gripper);
  s.grip_vel = e.gripper->getLinearVelocity();
  s.object = e.object->getCenterOfMassPosition();
  s.object_vel = e.object->getLinearVelocity();
  s.object_ang_vel = e.object->getAngularVelocity();
  s.object_orientation = e.object->getOrientation();
  s.goal = e.goal;
  return s;
}

void FetchEnv::write_state(int env, StateRow& row) {
  FetchState s = state(env);
  btVector3 block_vel = task_.slide ? s.object_vel : s.object_vel - s.grip_vel;
  for (int k = 0; k < 3; ++k) {
    row.set(kEndEffectorPosition, k, s.grip[k]);
    row.set(kBlockPosition, k, s.object[k]);
    row.set(kBlockVelocity, k, block_vel[k]);
    row.set(kEndEffectorLinearVelocity, k, s.grip_vel[k]);
    row.set(kGoalPosition, k, s.goal[k]);
  }
}

void FetchEnv::write_obs(int env, float* obs) {
  FetchState s = state(env);
  ObsRow row(spec().obs, obs);
  auto put = [&](int field, const btVector3& v) {
    for (int c = 0; c < 3; ++c) row.set(field, c, static_cast<float>(v[c]));
  };
  const float blocked[2] = {0, 0};  // the fingers never move (v2 blocks them)
  put(kObsGripPos, s.grip);
  put(kObsObjectPos, s.object);
  put(kObsObjectRelPos, s.object - s.grip);
  row.set(kObsGripperState, blocked);
  put(kObsObjectRot, fetch_euler(btMatrix3x3(s.object_orientation)));
  put(kObsObjectVelp, (s.object_vel - s.grip_vel) * kControlDt);
  put(kObsObjectVelr, s.object_ang_vel * kControlDt);
  put(kObsGripVelp, s.grip_vel * kControlDt);
  row.set(kObsGripperVel, blocked);
  put(kObsDesiredGoal, s.goal);
  row.zero_nonfinite();  // never hand NaN to a policy; status() ends such an episode
}

EnvStatus FetchEnv::status(int env) {
  const Instance& e = *envs_[env];
  EnvStatus st;
  btVector3 grip = grip_of(e.gripper), obj = e.object->getCenterOfMassPosition();
  if (!finite(grip) || !finite(obj) || !finite(e.object->getLinearVelocity())) {
    st.cause = kFirstEnvCause;
    return st;
  }
  st.success = spec().goal.reached(distance(e));
  return st;
}

void FetchEnv::episode_metrics(int env, float* out) {
  const Instance& e = *envs_[env];
  float d = distance(e);
  out[kFinalDistanceMetric] = d;
  out[kMinDistanceMetric] = e.min_distance;
  out[kSuccessMetric] = spec().goal.reached(d) ? 1.0f : 0.0f;
  out[kObjectMovedMetric] =
      static_cast<float>((e.object->getCenterOfMassPosition() - e.object_start).length());
}

}  // namespace curricullm
