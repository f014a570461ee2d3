// The `fetch-push` and `fetch-slide` envs: Gymnasium-Robotics FetchPush-v2 / FetchSlide-v2
// (facts: ../shared/reference/fetch_facts.md) as a simplified rigid-body scene on Bullet.
//
// Scene (one RigidWorld per env): a static table box, the object (Push: a 5 cm cube; Slide: a
// puck, cylinder r 0.025 m, 4 cm tall; both 2 kg), a floor (for objects pushed off the table),
// and the gripper. Friction: Push
// object/table 1; Slide puck/table 0.1 (Bullet multiplies the two bodies' coefficients, MuJoCo
// takes the larger one; the per-body values are chosen so every pair gets MuJoCo's value).
//
// The arm is NOT modelled. A gripper body with position control stands in for the mocap-driven
// Fetch arm: one dynamic box (the two closed fingers and the gap between them, 2.7 x 4.6 x 7.7 cm,
// 8 kg = the two 4 kg fingers of the model, no gravity, rotation locked so it always points
// down). Each env step re-seats the target on the gripper (as Gymnasium re-seats the mocap) and
// moves it by 0.05 * action[0:3] m, clamped to a reach box around the initial grip position g
// (x, y within +-0.35 m, a stand-in for the arm's reach; z from g_z, where the fingertips touch
// the table top, to g_z + 0.45 m). The gripper's velocity is servoed, with its acceleration
// bounded by 250 m/s^2 (2 kN on 8 kg), to the constant velocity that carries it to that target in
// the step's 0.04 s; contacts with the object are resolved by the solver, never overridden.
// Unobstructed and already moving, the grip moves exactly 0.05 * action per step at
// 1.25 * action m/s (from rest it falls short by about 3 mm, the acceleration lag); blocked, it
// falls short and the next step starts from where it is, as Gymnasium re-seats the mocap on the
// gripper. Because the reach box's floor is the table top, the gripper collides with the object
// only: it never presses into the table (braking from full speed it may dip up to 3 mm below
// for a substep, about MuJoCo's soft-contact penetration of the fingertips), and skipping the
// gripper-table contact saves a third of the contacts. action[3] (the fingers) is ignored:
// blocked as in v2, and the finger entries of the observation are 0.
//
// Timing: physics dt 0.002 s x 20 substeps = 0.04 s per step (25 Hz); 50-step episodes; never
// terminates (continuing task); success iff |block - goal| < 0.05 m (3-D).
// Reset (Gymnasium's rules around g = the initial grip position, facts section 5): gripper at g at
// rest; object xy = g_xy + U(-obj_range, obj_range)^2, redrawn while closer than 0.1 m to g_xy,
// at rest on the table, unrotated; goal = g + target_offset + U(-r, r)^3 with z := the object's
// resting centre height (the facts' height_offset), where r is the episode's target range.
// g's x, y are the facts' settled MuJoCo values; z = 0.4136 m is where our fingers rest on the
// table (the facts' Push value; MuJoCo's Slide settles 1 mm lower); object resting heights are the
// nominal 0.425 m (Push) and 0.42 m (Slide, the docstring's value; MuJoCo's puck starts 1 cm
// inside the table and settles at 0.414).
//
// Goal space: `target_range` (m), the half-width of the goal square; each episode draws its r
// uniformly from the group's [lo, hi] (target [0.15, 0.15] Push, [0.3, 0.3] Slide; outer bounds
// [0, the paper's value]). Not in the paper's experiments, offered for curricula.
//
// Schema (the names the official CurricuLLM prompts give the LLM; all in SI units, scale 1):
// end_effector_position, block_position (= achieved goal), block_relative_linear_velocity (Push)
// or block_linear_velocity (Slide), end_effector_linear_velocity, goal_position (= desired goal).
// Policy observation (28, declared once as an ObsLayout): Gymnasium's 25-d `observation` in its
// order and names (velocities x dt = 0.04, object rotation as Gymnasium's Euler angles), then the
// desired goal (3). object_pos is the achieved goal.
// Per-episode metrics: final_distance, min_distance (m), success (final step), object_moved (m).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/env.h"
#include "robots/fetch_world.h"

namespace curricullm {

constexpr int kFetchSubsteps = 20;
constexpr float kFetchPhysicsDt = 0.002f;
constexpr float kFetchActionScale = 0.05f;  // m per step at |action| = 1
constexpr float kFetchSuccessDistance = 0.05f;

// Per-task facts (fetch_facts.md sections 2-4).
struct FetchTask {
  const char* name;
  bool slide;              // puck on a slippery table (else a cube)
  btVector3 initial_grip;  // g
  btVector3 table_centre, table_half_extents;
  btScalar table_friction, object_friction;
  btScalar object_half_height;  // cube half-size / puck half-height
  btScalar object_radius;       // cube half-size / puck radius
  btScalar obj_range, target_range;
  btVector3 target_offset;
  btScalar height_offset() const {
    return table_centre.z() + table_half_extents.z() + object_half_height;
  }
};

const FetchTask& fetch_push_task();
const FetchTask& fetch_slide_task();
const EnvSpec& fetch_push_spec();
const EnvSpec& fetch_slide_spec();

// What an env exposes after a step (raw SI values).
struct FetchState {
  btVector3 grip, grip_vel;
  btVector3 object, object_vel, object_ang_vel;
  btQuaternion object_orientation;
  btVector3 goal;
};

class FetchEnv : public EnvInstances {
 public:
  FetchEnv(const FetchTask& task, int num_envs);
  ~FetchEnv() override;
  const EnvSpec& spec() const override { return *spec_; }
  int num_envs() const override { return static_cast<int>(envs_.size()); }
  void reset(int env, Rng& rng, const GoalRanges& goals) override;
  void step(int env, const float* action, Rng& rng, const GoalRanges& goals) override;
  void write_state(int env, StateRow& row) override;
  void write_obs(int env, float* obs) override;
  EnvStatus status(int env) override;
  void episode_metrics(int env, float* out) override;

  // For tests and scripted controllers.
  const FetchTask& task() const { return task_; }
  FetchState state(int env) const;
  float episode_target_range(int env) const { return envs_[env]->target_range; }
  // Places the object at `xy` (at rest on the table) and the goal at `goal_xy` (for tests).
  void set_object_and_goal(int env, const btVector3& xy, const btVector3& goal_xy);

 private:
  struct Instance {
    RigidWorld world;
    btRigidBody* gripper = nullptr;
    btRigidBody* object = nullptr;
    btVector3 goal{0, 0, 0}, object_start{0, 0, 0};
    float target_range = 0;
    float min_distance = 0;
  };
  float distance(const Instance& e) const;
  const FetchTask& task_;
  const EnvSpec* spec_;
  std::vector<std::unique_ptr<Instance>> envs_;
};

// Gymnasium's Euler angles of a rotation (fetch_facts.md section 1.2, rows 11-13).
btVector3 fetch_euler(const btMatrix3x3& r);

}  // namespace curricullm
