// BulletWorld: one small btMultiBodyDynamicsWorld per env, and the pieces robots build with.
//
// Owns a world whose collision pools are shrunk to what one robot needs (Bullet's defaults cost
// ~4 MB per world); collision shapes are *not* owned here: robots share one set of immutable
// shapes across all their worlds. Bullet's multithreaded world is compiled without threads in
// Debian, so parallelism comes from stepping many worlds at once (core's BatchEnv).
//
// JointDrive is the implicit actuator every robot uses: btMultiBody has no armature and ignores
// joint damping, so explicit torques at the Ant's gear (150) on 0.04-0.07 kg legs blow up. A
// drive is one solver row on a joint's velocity,  v' + c * impulse = v_target,  solved together
// with contacts and limits. With a virtual rotor of inertia A (armature), damping d, torque tau:
//   v_target = (A v + dt tau) / (A + dt d),   c = 1 / (A + dt d)
// which is the backward-Euler step of  A dv/dt = tau - d v - (load)  with the joint rigidly
// coupled to the rotor: exactly MuJoCo's armature + damping, integrated implicitly. PD position
// control uses the same row with A + dt kd + dt^2 kp in place of A + dt d (see pd_drive()).
// On a Bullet with the project's armature patch the Ant needs no drive rows (JointRows::kArmature):
// the rotor's A + dt d joins the joint's inertia in the articulated-body sweep, which solves the
// same equations exactly, while PGS at the worlds' 10 iterations does not converge on the rows
// (the 1 kg m^2 rotor against 0.001-0.005 kg m^2 links; robots_ant_test measures both).
//
// Joint rows here act on one body. Bullet's own joint constraints (btMultiBodyJointLimitConstraint,
// btMultiBodyJointMotor) name the multibody as both body A and body B, one side with a zero
// Jacobian, so every row costs two articulated-body responses (calcAccelerationDeltasMultiDof, the
// largest item in the Ant's profile) and two PGS updates, one of them of zeros. fill_joint_row()
// builds the row with the A side only; the impulses and velocities are the same to the last bit
// (adding the zero side's terms changes nothing), which the robot tests check against Bullet's
// rows. A joint's drive and limit rows have the same Jacobian up to sign, so within a substep
// they share one response (JointResponses): the second row copies the first's (negated), which
// is what the articulated-body sweep would compute again.
#pragma once

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <memory>
#include <vector>

namespace curricullm {

// Collision filter groups: robot parts collide only with the static scene, never each other.
enum : int { kGroupStatic = 1, kGroupRobot = 2 };

// Which rows the joint constraints build: one-body rows (the default) or Bullet's own layout with
// the body on both sides, kept so that tests and bench/bench_env.cpp can compare the two.
// kArmature (a robot's choice, AntBody): one-body limit rows, and no drive rows at all: the rotor's
// armature and damping enter the articulated-body algorithm's joint term instead (see
// kBulletHasArmature), as in MuJoCo.
enum class JointRows { kOneBody, kBulletTwoBody, kArmature };

// True when this build's Bullet carries the project's patch (scripts/bullet-armature.patch,
// applied by scripts/build-bullet-native): btMultibodyLink::m_jointArmature, added to the joint's
// diagonal of the joint-space inertia wherever Bullet forms it (forward dynamics and every
// constraint row's response). Debian's packaged Bullet has no such field.
#ifdef BT_MULTIBODYLINK_HAS_ARMATURE
inline constexpr bool kBulletHasArmature = true;
#else
inline constexpr bool kBulletHasArmature = false;
#endif
// kArmature where the patch is there, else kOneBody: what the Ant uses by default.
inline constexpr JointRows kDefaultAntJointRows =
    kBulletHasArmature ? JointRows::kArmature : JointRows::kOneBody;
// Sets a 1-dof link's armature (kg m^2). Throws std::invalid_argument naming the patch when this
// Bullet lacks it.
void set_joint_armature(btMultiBody* body, int link, btScalar armature);

// The unit-impulse responses built so far in this substep's solver setup, per dof of the world's
// robot: row[dof] is the index of a row's response in btMultiBodyJacobianData's
// m_deltaVelocitiesUnitImpulse (-1: none yet), sign[dof] the sign of that row's Jacobian.
// BulletWorld::step clears it; rows of other substeps are gone.
struct JointResponses {
  std::vector<int> row;
  std::vector<btScalar> sign;
};

// Base of the project's joint constraints: one-body rows that share the world's JointResponses
// once BulletWorld::add_constraint has handed it over (without it each row computes its own).
class JointConstraint : public btMultiBodyConstraint {
 public:
  using btMultiBodyConstraint::btMultiBodyConstraint;
  void share_responses(JointResponses* responses) { responses_ = responses; }
  // Allocates the (unused by one-body rows) Jacobian storage Bullet expects and marks it done.
  void finalizeMultiDof() override;
  int getIslandIdA() const override;
  int getIslandIdB() const override;
  void debugDraw(btIDebugDraw*) override {}

 protected:
  JointResponses* responses_ = nullptr;
};

class JointDrive : public JointConstraint {
 public:
  JointDrive(btMultiBody* body, int link, JointRows rows = JointRows::kOneBody);
  // Sets this substep's row: target velocity, compliance (1/effective inertia), impulse bound.
  void set(btScalar target_velocity, btScalar compliance, btScalar max_impulse) {
    target_velocity_ = target_velocity, compliance_ = compliance, m_maxAppliedImpulse = max_impulse;
  }
  // Torque the drive applied during the last solve (impulse / dt).
  btScalar applied_torque(btScalar dt);

  void finalizeMultiDof() override;
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;

 private:
  btScalar target_velocity_ = 0, compliance_ = 0;
  JointRows rows_;
};

// One solver row on joint `link`'s velocity alone: Jacobian `sign` * e_dof, impulse bounds [lower,
// upper], no velocity target or softening yet (rhs and cfm are 0). Returns J v, the joint's
// velocity times `sign`. The row's applied impulse is written back to `owner`'s row `owner_row`.
// With `shared`, a response to this dof built earlier in the substep is reused (and recorded).
btScalar fill_joint_row(btMultiBodySolverConstraint& row, btMultiBodyJacobianData& data,
                        btMultiBody* body, int link, btScalar sign, btScalar lower, btScalar upper,
                        btMultiBodyConstraint* owner, int owner_row, JointResponses* shared);

// A hinge's position limits [lower, upper] (radians): a row for a bound only while the joint is at
// or past it, pushing back with Baumgarte factor erp (the world's m_erp) and bounded by
// getMaxAppliedImpulse() (Bullet's default 100) per substep, as btMultiBodyJointLimitConstraint,
// with one-body rows (see the header comment).
class JointLimit : public JointConstraint {
 public:
  JointLimit(btMultiBody* body, int link, btScalar lower, btScalar upper);
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;

 private:
  btScalar lower_, upper_;
};

// A JointLimit, or with JointRows::kBulletTwoBody Bullet's btMultiBodyJointLimitConstraint.
btMultiBodyConstraint* make_joint_limit(btMultiBody* body, int link, btScalar lower, btScalar upper,
                                        JointRows rows = JointRows::kOneBody);

// Motor with a virtual rotor (armature A, damping d) under torque tau: see the header comment.
// With JointRows::kArmature the same rotor is the link's armature A + dt d and the joint torque
// tau - d v (the backward-Euler damping folded into the inertia): the same equations of motion,
// solved exactly by the articulated-body sweep instead of by PGS iterations shared with contacts.
inline void armature_drive(JointDrive& drive, btScalar v, btScalar tau, btScalar armature,
                           btScalar damping, btScalar dt) {
  btScalar effective = armature + dt * damping;
  drive.set((armature * v + dt * tau) / effective, 1 / effective, BT_LARGE_FLOAT);
}

// Implicit PD toward q_target (torque kp (q* - q) - kd v, bounded by effort), with armature A.
inline void pd_drive(JointDrive& drive, btScalar q, btScalar v, btScalar q_target, btScalar kp,
                     btScalar kd, btScalar armature, btScalar effort, btScalar dt) {
  btScalar effective = armature + dt * kd + dt * dt * kp;
  drive.set((armature * v + dt * kp * (q_target - q)) / effective, 1 / effective, effort * dt);
}

class BulletWorld {
 public:
  // `erp`: Baumgarte factor of joint limits and contacts (split impulse is off: Bullet applies
  // its push velocities to rigid bodies only, so btMultiBody limits would never recover).
  explicit BulletWorld(btScalar erp = 0.2f);
  ~BulletWorld();
  BulletWorld(const BulletWorld&) = delete;
  BulletWorld& operator=(const BulletWorld&) = delete;

  btMultiBodyDynamicsWorld& world() { return *world_; }
  // Adds a static collision object (floor, wall) with a shared shape.
  void add_static(btCollisionShape* shape, const btTransform& where, btScalar friction);
  // Adds the multibody and its colliders (robot group) and keeps ownership of all of them.
  void add_robot(btMultiBody* body, std::vector<btMultiBodyLinkCollider*> colliders);
  void add_constraint(btMultiBodyConstraint* c);
  // One physics step of exactly dt seconds.
  void step(btScalar dt);
  // Drops cached contact manifolds (warm-start data) so a reset episode does not depend on the
  // previous one.
  void clear_contacts();

 private:
  std::unique_ptr<btDefaultCollisionConfiguration> config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btBroadphaseInterface> broadphase_;
  std::unique_ptr<btMultiBodyConstraintSolver> solver_;
  std::unique_ptr<btMultiBodyDynamicsWorld> world_;
  std::vector<std::unique_ptr<btCollisionObject>> statics_;
  std::vector<btMultiBody*> bodies_;
  std::vector<btMultiBodyLinkCollider*> colliders_;
  std::vector<btMultiBodyConstraint*> constraints_;
  JointResponses responses_;
};

// The ground plane z = 0, one immutable shape shared by every world of every env.
btStaticPlaneShape& shared_floor_shape();

// Mass properties of primitive solids, in their own frame (principal axes).
struct MassProperties {
  btScalar mass = 0;
  btVector3 inertia{0, 0, 0};  // principal moments about the COM
};
MassProperties sphere_mass(btScalar radius, btScalar density);
// Capsule along local x: segment length `length` between the two hemisphere centres.
MassProperties capsule_mass_x(btScalar radius, btScalar length, btScalar density);
MassProperties box_mass(const btVector3& half_extents, btScalar mass);
MassProperties cylinder_mass_z(btScalar radius, btScalar length, btScalar mass);
// Inertia tensor (about `about`) of a solid with principal inertia `p` at position `com`,
// oriented by `rotation` (body axes -> frame axes).
btMatrix3x3 inertia_about(const MassProperties& p, const btMatrix3x3& rotation,
                          const btVector3& com, const btVector3& about);

}  // namespace curricullm
