// The `humanoid-velocity` env: the Berkeley Humanoid following random velocity commands, as in
// CurricuLLM's Isaac Lab task (facts: ../shared/reference/berkeley_humanoid_facts.md, section 7).
// The schema, goal space and target text live in robots/humanoid_spec.h.
//
// Robot: a RobotModel (robots/robot_model.h), the built-in berkeley_humanoid_description() by
// default or one loaded from a URDF (`--robot-urdf`); it must have the 12 revolute joints named
// below (after merging fixed joints), or construction fails naming the missing ones.
//
// Timing: physics dt 0.005 s x decimation 4 (50 Hz policy); 1000-step (20 s) episodes.
// Joint order everywhere (actions, observation, schema): the articulation's breadth-first order
//   LL_HR, LR_HR, LL_HAA, LR_HAA, LL_HFE, LR_HFE, LL_KFE, LR_KFE, LL_FFE, LR_FFE, LL_FAA, LR_FAA
// so hip_pos_deviation = joints 0-5 and knee_pos_deviation = joints 6-7.
//
// Actuation (facts 7.2): q* = q_default + 0.5 a with a unclipped as in Isaac Lab (EnvSpec::
// action_bound = 100, past where any PD saturates; see humanoid_spec.cpp), and per joint group
// Isaac Lab's actuator: PD torque kp (q* - q) - kd v clipped to +-effort, minus joint friction fs
// tanh(v / 0.1) + fd v, driving a joint with rotor inertia (armature) A. btMultiBody has no
// armature, and explicit torques at these gains need one, so each joint gets two implicit
// JointDrive rows solved with the contacts:
//   motor row     impulse = dt * clip(kp (q* - q - dt v') - kd v', +-effort)  (bounded row)
//   rotor row     impulse = A (v - v') - dt (f0 + f1 v')                       (unbounded row)
// where v' is the velocity after the step and f0 + f1 v' the friction (HumanoidConfig::
// friction): by default Isaac Lab's explicit friction, f0 = fs tanh(v / 0.1) + fd v from the
// velocity v at the substep's start and f1 = 0; or that friction linearised at v. Their sum
// is the impulse the link receives: exactly the clipped PD, minus friction, minus what spins
// the rotor. While the PD torque (judged at v' = v) is below 80% of the effort, the two rows
// are merged into the one linear row they then add up to (half the solver rows; a step that
// crosses into saturation within one 5 ms substep is bounded from the next substep on). `torques`
// reports the actuator's output (clipped PD minus friction), as Isaac Lab's applied effort. Not
// modelled: the DC motor's speed-dependent torque band (it only bites above ~95% of the velocity
// limit). Hard joint limits are the model's limits (Bullet limit rows).
//
// Contacts: the model's box/cylinder primitives against a plane, friction 1 x 1 (Bullet
// multiplies, as Isaac Lab's "multiply" combine), restitution 0, Bullet's PGS with 10 iterations
// and two friction directions; no self-collision (Isaac Lab's articulation enables it; the legs
// rarely meet).
//
// Passive stability: the official gains cannot hold the robot up without a policy (the ankles'
// kp of 1 N m/rad against the ~70 N m/rad its weight asks for; the knees sag ~0.3 rad): with
// zero action it topples within about a second even from rest, in any simulator. Standing is
// the policy's job; HumanoidConfig can set a holding PD for experiments (see the tests).
//
// Reset (facts 7.7): joints q_default x U(0.5, 1.5), clipped to the soft limits (95% of the
// range), velocity 0; base yaw U(-pi, pi), xy U(-0.5, 0.5) m, height such that the lowest
// collision point touches the ground (Isaac Lab spawns at 0.515 m and lets PhysX push the soles
// out; a Bullet body started inside the floor gets a depenetration kick instead), the six base
// velocity components U(-0.5, 0.5) (world frame). Pushes every U(10, 15) s add U(-0.5, 0.5) m/s
// to the base x/y velocity (the push curriculum is a training-loop matter and is not here).
// Not reproduced: startup randomisation of friction, masses, armature and default pose, the 2%
// standing envs (a zero command could fall outside a task code's goal ranges; a task code that
// wants standing sets the ranges to [0, 0]) and observation noise (the observation is
// deterministic).
//
// Commands (facts 7.5), drawn once per episode from the group's goal ranges: lin_vel_x,
// lin_vel_y (base frame) and a heading target (world yaw); the yaw-rate command is
// clip(0.5 * wrap(heading_target - heading), -0.5, 0.5), updated every step.
//
// Policy observation (45, facts 7.4): base angular velocity (3, base frame), projected gravity
// (3), command (3), q - q_default (12), joint velocity (12), the action just applied (12).
//
// Terminations (facts 7.6), checked after every step in this order:
//   torso_contact      contact force on the torso above 1 N during any physics substep;
//   velocity_tracking  after step 150: | |p_xy - p0_xy| - |cmd_xy| t | > 0.5 t, t = step * 0.02 s,
//                      p0 = the torso position at the episode's start;
//   heading_tracking   after step 250: |heading_target - heading| > 45 deg, wrapped to [-pi, pi]
//                      (the official code does not wrap, which also ends episodes that reach a
//                      target near +-pi from the other side; that defect is not reproduced);
//   nonfinite_state    the physics produced NaN/Inf (never seen; a guard).
// Timeout (20 s) is BatchEnv's truncation at max_episode_steps.
//
// Safety terms (the paper's fixed terms, added to any task reward): computed here every step and
// returned as EnvStatus::reward_bonus (BatchEnv adds it to the task kernel's reward), with the
// official weights (facts 7.8):
//   -0.01 action_rate        sum (a_t - a_{t-1})^2
//   +0.5  feet_air_time      sum over feet touching down this step of
//                            min(last_air_time - 0.2, 0.3) s, only while |cmd_xy| > 0.1 m/s
//   -0.25 feet_slide         sum over feet in contact of |foot COM velocity_xy| (m/s)
//   -1.0  undesired_contacts number of HAA/HFE links with a contact force above 1 N
//   -1.0  joint_pos_limits   sum of how far (rad) the joints are outside their soft limits
// Isaac Lab multiplies every term by step_dt (0.02); here neither the task reward nor the bonus
// is, so their ratio is the official one. Contact forces are the solver's normal impulses / dt
// read from the world's contact manifolds, max over the step's substeps ("contact" = > 1 N).
// The human reward (built-in kernel `humanoid_human`) holds the remaining official base terms.
//
// Success test (EnvStatus::success): the step did not terminate and |cmd_xy - base_lin_vel_xy|
// < 0.5 m/s (the paper reports tracking errors of 0.41-1.37 m/s).
//
// Metrics per episode (EnvSpec::metric_names): tracking_error = mean over the episode's steps of
// |cmd_xy - base_lin_vel_xy| (m/s); failure = 1 if the episode ended before 2 s (100 steps),
// else 0. Episode length comes from BatchEnv's EpisodeRecord.
//
// Base velocities are those of the torso's centre of mass (as PhysX reports root velocities) in
// the torso frame; base height is the torso frame origin's z.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "core/env.h"
#include "robots/robot_model.h"

namespace curricullm {

constexpr int kHumanoidJoints = 12;
constexpr float kHumanoidPhysicsDt = 0.005f;
constexpr int kHumanoidDecimation = 4;
constexpr float kHumanoidDefaultHeight = 0.515f;  // base height of the default pose (facts 7.1)
extern const std::array<const char*, kHumanoidJoints> kHumanoidJointNames;
extern const std::array<float, kHumanoidJoints> kHumanoidDefaultPose;  // rad, in joint order

// The built-in model, built once per process and shared.
std::shared_ptr<const RobotModel> builtin_humanoid_model();

struct HumanoidActuator {
  float kp = 0, kd = 0;  // N m/rad, N m s/rad
  float effort = 0;      // N m, bound of the drive row (PD and friction together)
  float armature = 0;    // kg m^2, virtual rotor inertia
  float friction_static = 0, friction_dynamic = 0;  // fs (N m), fd (N m s/rad); fs tanh(v/0.1)
};

// Physics and reset settings. The default is the paper's setup (facts 7.2, 7.7); other values
// are for experiments and tests (e.g. a stiff PD that holds the robot up without a policy: the
// official ankles' kp of 1 N m/rad is far below the ~70 N m/rad it takes to hold the 16 kg
// robot's weight over them, so with zero action the official robot sags and falls in ~1 s).
// The official task the env runs. kCurriculum: CurricuLLM's curriculum env config (facts 7.5,
// 7.6, 7.8), what every task code and the human-alive baseline train on. kVelocity: the
// velocity task of Table I's "Human reward" row (facts 7.8b): terminations timeout and
// torso_contact only (no velocity or heading tracking), joint_pos_limits weight 0 (the other
// safety terms as above), yaw-rate command clipped to +-1 rad/s, and the command (lin_vel_x,
// lin_vel_y, heading) drawn again from the goal ranges every 10 s (at the start of steps 500,
// 1000, ...: the state of step 500 is rewarded for the old command, the policy sees the new one
// from step 501's observation on, one step after Isaac Lab's command manager). Not reproduced:
// the official velocity task's policy observation also holds the base linear velocity (its
// velocity_env_cfg.py puts base_lin_vel, noise +-0.1, first: 48 values); both tasks here have the
// curriculum env's 45, so that the human baseline's policy runs on the target task it is
// evaluated on. Measured on 2026-12-24 (README's results): with it, 20M env steps end at failure
// 0.30 on the target against 0.38-0.39, tracking error unchanged (1.58 against 1.59).
enum class HumanoidTask { kCurriculum, kVelocity };

// How the joints' friction fs tanh(v / 0.1) + fd v enters each 5 ms physics substep.
// kExplicit (default): computed from the velocity at the substep's start and applied through it,
// as Isaac Lab's IdentifiedActuator does. On the ankles its slope fs / 0.1 = 10 N m s/rad against
// their few 1e-3 kg m^2 makes it overshoot and flip sign from substep to substep (bounded by
// fs: tanh saturates), and that chatter lets an ankle under its 1 N m static friction move where
// the continuous model holds it (tests/robots_humanoid_test.cpp measures both).
// kImplicit: linearised at that velocity and solved with the substep's end velocity, the
// continuous model's answer (the ankle creeps at the tanh's slope). Measured 2026-12-25 (README):
// the velocity task from scratch reaches the same training returns, episode lengths and
// failure rates in 1.3-1.5 x fewer env steps with kExplicit (at 6-12M instead of 8-17M).
enum class JointFriction { kExplicit, kImplicit };

struct HumanoidConfig {
  std::array<HumanoidActuator, kHumanoidJoints> actuators;  // joint order
  HumanoidTask task = HumanoidTask::kCurriculum;
  // Scales the reset randomisation's widths (joint scale 1 +- 0.5, base xy +- 0.5 m, base
  // velocity components +- 0.5): 1 = official, 0 = the default pose at rest (the heading is
  // random either way).
  float reset_noise = 1;
  JointFriction friction = JointFriction::kExplicit;
  bool pushes = true;          // interval pushes every 10-15 s
  int solver_iterations = 10;  // Bullet PGS iterations per physics step
  HumanoidConfig();            // the official setup
};

struct HumanoidState {          // raw state after a step (or reset)
  btVector3 position;           // torso frame origin, world
  btMatrix3x3 rotation;         // torso frame -> world
  btVector3 lin_vel_body;       // torso COM velocity, torso frame
  btVector3 ang_vel_body;       // torso angular velocity, torso frame
  btVector3 projected_gravity;  // unit gravity, torso frame
  float heading = 0;            // yaw of the torso x axis, world
  std::array<float, kHumanoidJoints> q{}, qd{}, qdd{}, torque{};
  std::array<bool, 2> foot_contact{};  // left, right: > 1 N at the last substep
  bool torso_contact = false;          // > 1 N during any substep of the step
  int undesired_contacts = 0;          // HAA/HFE links above 1 N during the step
  bool finite = true;
};

// A JointDrive that can be switched off, in which case it adds no solver row at all.
class SwitchableDrive : public JointDrive {
 public:
  using JointDrive::JointDrive;
  void set_enabled(bool enabled) { enabled_ = enabled; }
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override {
    if (enabled_) JointDrive::createConstraintRows(rows, data, info);
  }

 private:
  bool enabled_ = true;
};

// The safety terms of the last step before their weights (see the header comment); the bonus is
// their weighted sum.
struct HumanoidSafetyTerms {
  float action_rate = 0;         // sum (a_t - a_{t-1})^2
  float feet_air_time = 0;       // s, summed over feet touching down (0 when |cmd_xy| <= 0.1)
  float feet_slide = 0;          // m/s, summed over feet in contact
  float undesired_contacts = 0;  // count of HAA/HFE links in contact
  float joint_pos_limits = 0;    // rad outside the soft limits, summed
};

class HumanoidEnv : public EnvInstances {
 public:
  // `model` nullptr: the built-in model. Throws std::invalid_argument when the model lacks one
  // of kHumanoidJointNames or has other movable joints.
  explicit HumanoidEnv(int num_envs, std::shared_ptr<const RobotModel> model = nullptr,
                       HumanoidConfig config = {});
  ~HumanoidEnv() override;
  const EnvSpec& spec() const override;
  int num_envs() const override { return static_cast<int>(envs_.size()); }
  void reset(int env, Rng& rng, const GoalRanges& goals) override;
  void step(int env, const float* action, Rng& rng, const GoalRanges& goals) override;
  void write_state(int env, StateRow& row) override;
  void write_obs(int env, float* obs) override;
  EnvStatus status(int env) override;
  void episode_metrics(int env, float* out) override;

  // For tests and scripted checks.
  const RobotModel& model() const { return *model_; }
  const HumanoidState& state(int env) const { return envs_[env]->state; }
  const float* command(int env) const { return envs_[env]->command; }
  float heading_target(int env) const { return envs_[env]->heading_target; }
  float reward_bonus(int env) const { return envs_[env]->bonus; }
  const HumanoidSafetyTerms& safety_terms(int env) const { return envs_[env]->safety; }
  // Puts the torso frame at `position` with `orientation`, all velocities zero, joints as they
  // are (e.g. to knock the robot over).
  void place_base(int env, const btQuaternion& orientation, const btVector3& position);

 private:
  struct Instance {
    BulletWorld world;
    btMultiBody* body = nullptr;
    std::array<SwitchableDrive*, kHumanoidJoints> motors{}, rotors{};  // two rows per joint
    HumanoidState state;
    float command[3] = {0, 0, 0};  // lin_vel_x, lin_vel_y (m/s), yaw rate (rad/s)
    float heading_target = 0;
    std::array<float, kHumanoidJoints> action{}, previous_action{};
    float air_time[2] = {0, 0}, last_air_time[2] = {0, 0};
    bool touchdown[2] = {false, false};  // a foot landed during this step
    btVector3 start{0, 0, 0};
    int steps = 0;
    float push_timer = 0;  // s until the next push
    uint8_t cause = kCauseRunning;
    float bonus = 0;
    HumanoidSafetyTerms safety;
    double tracking_error_sum = 0;
  };
  void read_state(Instance& e);
  void update_command(Instance& e);
  void check_terminations(Instance& e);
  void compute_safety(Instance& e, float feet_slide);
  void sync_transforms(Instance& e);

  std::shared_ptr<const RobotModel> model_;
  HumanoidConfig config_;
  std::array<int, kHumanoidJoints> joint_link_{};  // kHumanoidJointNames[k] -> Bullet link
  int foot_link_[2] = {0, 0};                      // Bullet links of the LL_FAA / LR_FAA children
  std::vector<int> undesired_links_;               // Bullet links of the HAA / HFE children
  std::array<float, kHumanoidJoints> soft_lower_{}, soft_upper_{};
  std::vector<std::unique_ptr<Instance>> envs_;
};

}  // namespace curricullm
