// AntBody: Gymnasium's Ant (facts: ../shared/reference/ant_facts.md) as a Bullet btMultiBody.
//
// Torso sphere (r 0.25) and four rigid leg-root capsules form the floating base; each leg adds a
// hip link (hinge about z) and an ankle link (hinge about the in-plane axis perpendicular to the
// leg). Capsules have radius 0.08, density 5 (total mass 0.9109 kg). Actuation: motor torque
// 150 * ctrl with MuJoCo's armature 1 and damping 1 (implicit): through JointDrive rows, or with
// a Bullet that has the armature patch (JointRows::kArmature, the default there) in the joints'
// inertia itself. Joint limits as in the XML; no self-collision; friction 1 against the static
// scene.
//
// Joint order everywhere in this project (obs, schema, torques): hip_1, ankle_1, hip_2, ankle_2,
// hip_3, ankle_3, hip_4, ankle_4 (qpos order). The *action* order is Gymnasium's: hip_4, ankle_4,
// hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3; kActionToJoint maps one to the other.
// Shared by the `ant` and `antmaze-umaze` envs; shapes are shared by all bodies of a process.
#pragma once

#include <array>

#include "core/rng.h"
#include "robots/bullet_world.h"

namespace curricullm {

constexpr int kAntJoints = 8;
constexpr float kAntGear = 150.0f;
constexpr float kAntPhysicsDt = 0.01f;
constexpr int kAntFrameSkip = 5;
// Baumgarte factor for the Ant's worlds: 0.2 (Bullet's default) feeds energy into the ankle
// limits at dt 0.01 and the resting ant never stops jittering; 0.05 settles to MuJoCo's rest
// pose (ankles on their 30 deg limits, torso ~0.35 m).
constexpr float kAntErp = 0.05f;
constexpr float kAntHealthyZMin = 0.2f, kAntHealthyZMax = 1.0f;
// action index -> joint index (qpos order)
constexpr std::array<int, kAntJoints> kActionToJoint = {6, 7, 0, 1, 2, 3, 4, 5};

// Joint j's limits (qpos order, radians), as the XML's: hips [-30, 30] deg, ankles [30, 70] deg
// on legs 1 and 4 and [-70, -30] deg on legs 2 and 3.
struct AntJointRange {
  float lo, hi;
};
AntJointRange ant_joint_range(int joint);
// legged_gym's soft joint limits: how far q is past `soft` (0.9) of the joint's half range,
// measured from the range's middle; 0 inside.
float ant_joint_past_soft_limit(int joint, float q, float soft = 0.9f);

struct AntState {            // raw (unnormalised) state read back after a step
  btVector3 position;        // torso, world
  btQuaternion orientation;  // torso -> world
  btVector3 lin_vel_world, ang_vel_world;
  btVector3 lin_vel_body, ang_vel_body;  // in the torso frame
  btVector3 projected_gravity;           // unit gravity in the torso frame
  std::array<float, kAntJoints> joint_pos, joint_vel, torque;
  // Every position and velocity is finite (the physics has not blown up).
  bool finite() const;
};

class AntBody {
 public:
  // Builds the ant into `world` (which must outlive it); `rows`: see JointRows (kArmature throws
  // std::invalid_argument where Bullet lacks the patch).
  explicit AntBody(BulletWorld& world, JointRows rows = kDefaultAntJointRows);
  // Gymnasium reset: torso at (x, y, 0.75), qpos += U(-noise, noise), qvel = noise * N(0, 1).
  void reset(Rng& rng, float x, float y, float noise);
  // Applies ctrl (action order, in [-1, 1]) for kAntFrameSkip physics steps.
  void step(const float* action);
  AntState read() const;
  // For tests: places the torso with a given orientation at height z, at rest.
  void set_pose(const btQuaternion& orientation, float z);
  btMultiBody& body() { return *body_; }
  static float total_mass();

 private:
  BulletWorld& world_;
  btMultiBody* body_ = nullptr;
  std::array<JointDrive*, kAntJoints> drives_{};  // null with JointRows::kArmature
  std::array<float, kAntJoints> torque_{};
};

}  // namespace curricullm
