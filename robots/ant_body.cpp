#include "robots/ant_body.h"

#include <algorithm>
#include <cmath>

namespace curricullm {

namespace {

constexpr btScalar kDensity = 5, kRadius = 0.08f, kTorsoRadius = 0.25f;
constexpr btScalar kArmature = 1, kDamping = 1, kFriction = 1;
const btScalar kShortLength = 0.2f * std::sqrt(2.0f);  // capsules 1 and 2
const btScalar kLongLength = 0.4f * std::sqrt(2.0f);   // ankle capsule
constexpr btScalar kDeg = btScalar(M_PI / 180.0);

struct Leg {
  btScalar sx, sy;
  btScalar ankle_lo, ankle_hi;  // degrees
  btVector3 ankle_axis;         // world frame at the zero pose (normalised below)
};
// Legs in qpos order: front_left (1), front_right (2), back (3), right_back (4).
const Leg kLegs[4] = {{+1, +1, 30, 70, btVector3(-1, 1, 0)},
                      {-1, +1, -70, -30, btVector3(1, 1, 0)},
                      {-1, -1, -70, -30, btVector3(-1, 1, 0)},
                      {+1, -1, 30, 70, btVector3(1, 1, 0)}};

}  // namespace

AntJointRange ant_joint_range(int joint) {
  const Leg& leg = kLegs[joint / 2];
  if (joint % 2 == 0) return {static_cast<float>(-30 * kDeg), static_cast<float>(30 * kDeg)};
  return {static_cast<float>(leg.ankle_lo * kDeg), static_cast<float>(leg.ankle_hi * kDeg)};
}

float ant_joint_past_soft_limit(int joint, float q, float soft) {
  const AntJointRange r = ant_joint_range(joint);
  const float middle = 0.5f * (r.lo + r.hi), half = 0.5f * (r.hi - r.lo);
  return std::max(std::fabs(q - middle) - soft * half, 0.0f);
}

namespace {

struct SharedShapes {
  btSphereShape torso{kTorsoRadius};
  btCapsuleShapeX short_capsule{kRadius, kShortLength};
  btCapsuleShapeX long_capsule{kRadius, kLongLength};
  btCompoundShape base{false, 5};
  SharedShapes() {
    base.addChildShape(btTransform::getIdentity(), &torso);
    for (const Leg& leg : kLegs) {
      btTransform t(btQuaternion(btVector3(0, 0, 1), std::atan2(leg.sy, leg.sx)),
                    btVector3(0.1f * leg.sx, 0.1f * leg.sy, 0));
      base.addChildShape(t, &short_capsule);
    }
  }
};

SharedShapes& shapes() {
  static SharedShapes s;  // immutable after construction; shared by every world
  return s;
}

MassProperties base_mass() {
  MassProperties torso = sphere_mass(kTorsoRadius, kDensity);
  MassProperties capsule = capsule_mass_x(kRadius, kShortLength, kDensity);
  btMatrix3x3 total =
      inertia_about(torso, btMatrix3x3::getIdentity(), btVector3(0, 0, 0), btVector3(0, 0, 0));
  btScalar mass = torso.mass;
  for (const Leg& leg : kLegs) {
    btMatrix3x3 rot(btQuaternion(btVector3(0, 0, 1), std::atan2(leg.sy, leg.sx)));
    btMatrix3x3 i =
        inertia_about(capsule, rot, btVector3(0.1f * leg.sx, 0.1f * leg.sy, 0), btVector3(0, 0, 0));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) total[r][c] += i[r][c];
    mass += capsule.mass;
  }
  // By the legs' symmetry the tensor is diagonal in the torso frame.
  return {mass, btVector3(total[0][0], total[1][1], total[2][2])};
}

btMultiBodyLinkCollider* make_collider(btMultiBody* body, int link, btCollisionShape* shape) {
  auto* c = new btMultiBodyLinkCollider(body, link);
  c->setCollisionShape(shape);
  c->setFriction(kFriction);
  c->setRestitution(0);
  return c;
}

}  // namespace

float AntBody::total_mass() {
  return base_mass().mass + 4 * capsule_mass_x(kRadius, kShortLength, kDensity).mass +
         4 * capsule_mass_x(kRadius, kLongLength, kDensity).mass;
}

AntBody::AntBody(BulletWorld& world, JointRows rows) : world_(world) {
  SharedShapes& s = shapes();
  MassProperties base = base_mass();
  MassProperties hip = capsule_mass_x(kRadius, kShortLength, kDensity);
  MassProperties ankle = capsule_mass_x(kRadius, kLongLength, kDensity);
  body_ = new btMultiBody(2 * 4, base.mass, base.inertia, false, false);
  body_->setLinearDamping(0);
  body_->setAngularDamping(0);
  body_->setHasSelfCollision(false);
  for (int l = 0; l < 4; ++l) {
    const Leg& leg = kLegs[l];
    btScalar angle = std::atan2(leg.sy, leg.sx);
    btQuaternion to_leg(btVector3(0, 0, 1),
                        -angle);  // rotates parent-frame vectors into the leg frame
    btMatrix3x3 leg_from_world(to_leg);
    btVector3 ankle_axis = leg_from_world * leg.ankle_axis.normalized();
    // hip link: pivot at (0.2 sx, 0.2 sy, 0) on the torso, COM half a short capsule further out
    body_->setupRevolute(2 * l, hip.mass, hip.inertia, -1, to_leg, btVector3(0, 0, 1),
                         btVector3(0.2f * leg.sx, 0.2f * leg.sy, 0),
                         btVector3(kShortLength / 2, 0, 0), true);
    // ankle link: pivot at the far end of the hip capsule, COM half a long capsule further out
    body_->setupRevolute(2 * l + 1, ankle.mass, ankle.inertia, 2 * l, btQuaternion::getIdentity(),
                         ankle_axis, btVector3(kShortLength / 2, 0, 0),
                         btVector3(kLongLength / 2, 0, 0), true);
  }
  const bool armature = rows == JointRows::kArmature;
  if (armature) {
    for (int j = 0; j < kAntJoints; ++j)
      set_joint_armature(body_, j, kArmature + kAntPhysicsDt * kDamping);
    rows = JointRows::kOneBody;  // for the limits
  }
  body_->finalizeMultiDof();
  std::vector<btMultiBodyLinkCollider*> colliders;
  auto* base_collider = make_collider(body_, -1, &s.base);
  body_->setBaseCollider(base_collider);
  colliders.push_back(base_collider);
  for (int j = 0; j < kAntJoints; ++j) {
    auto* c = make_collider(
        body_, j, j % 2 == 0 ? static_cast<btCollisionShape*>(&s.short_capsule) : &s.long_capsule);
    body_->getLink(j).m_collider = c;
    colliders.push_back(c);
  }
  world_.add_robot(body_, colliders);
  for (int l = 0; l < 4; ++l) {
    world_.add_constraint(make_joint_limit(body_, 2 * l, -30 * kDeg, 30 * kDeg, rows));
    world_.add_constraint(make_joint_limit(body_, 2 * l + 1, kLegs[l].ankle_lo * kDeg,
                                           kLegs[l].ankle_hi * kDeg, rows));
  }
  if (armature) return;
  for (int j = 0; j < kAntJoints; ++j) {
    drives_[j] = new JointDrive(body_, j, rows);
    world_.add_constraint(drives_[j]);
  }
}

void AntBody::reset(Rng& rng, float x, float y, float noise) {
  btVector3 pos(x + rng.uniform(-noise, noise), y + rng.uniform(-noise, noise),
                0.75f + rng.uniform(-noise, noise));
  btQuaternion q(rng.uniform(-noise, noise), rng.uniform(-noise, noise), rng.uniform(-noise, noise),
                 1 + rng.uniform(-noise, noise));  // (x, y, z, w)
  q.normalize();
  body_->setBasePos(pos);
  body_->setWorldToBaseRot(q.inverse());
  for (int j = 0; j < kAntJoints; ++j) body_->setJointPos(j, rng.uniform(-noise, noise));
  body_->setBaseVel(btVector3(noise * rng.normal(), noise * rng.normal(), noise * rng.normal()));
  // MuJoCo's free-joint angular velocity is in the body frame; Bullet's base omega is world.
  btVector3 omega_body(noise * rng.normal(), noise * rng.normal(), noise * rng.normal());
  body_->setBaseOmega(quatRotate(q, omega_body));
  for (int j = 0; j < kAntJoints; ++j) body_->setJointVel(j, noise * rng.normal());
  torque_.fill(0);
  body_->clearForcesAndTorques();
  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;
  body_->forwardKinematics(scratch_q, scratch_m);
  body_->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
  world_.clear_contacts();
}

void AntBody::set_pose(const btQuaternion& orientation, float z) {
  btVector3 pos = body_->getBasePos();
  body_->setBasePos(btVector3(pos.x(), pos.y(), z));
  body_->setWorldToBaseRot(orientation.inverse());
  body_->setBaseVel(btVector3(0, 0, 0));
  body_->setBaseOmega(btVector3(0, 0, 0));
  for (int j = 0; j < kAntJoints; ++j) body_->setJointVel(j, 0);
  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;
  body_->forwardKinematics(scratch_q, scratch_m);
  body_->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
  world_.clear_contacts();
}

void AntBody::step(const float* action) {
  for (int a = 0; a < kAntJoints; ++a) torque_[kActionToJoint[a]] = kAntGear * action[a];
  for (int sub = 0; sub < kAntFrameSkip; ++sub) {
    for (int j = 0; j < kAntJoints; ++j) {
      if (drives_[j])
        armature_drive(*drives_[j], body_->getJointVel(j), torque_[j], kArmature, kDamping,
                       kAntPhysicsDt);
      else  // the armature (set at construction) holds A + dt d
        body_->addJointTorque(j, torque_[j] - kDamping * body_->getJointVel(j));
    }
    world_.step(kAntPhysicsDt);
  }
}

bool AntState::finite() const {
  auto ok = [](const btVector3& v) {
    return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
  };
  if (!ok(position) || !ok(lin_vel_world) || !ok(ang_vel_world)) return false;
  for (int j = 0; j < kAntJoints; ++j)
    if (!std::isfinite(joint_pos[j]) || !std::isfinite(joint_vel[j])) return false;
  return true;
}

AntState AntBody::read() const {
  AntState s;
  s.position = body_->getBasePos();
  btQuaternion world_to_base = body_->getWorldToBaseRot();
  s.orientation = world_to_base.inverse();
  s.lin_vel_world = body_->getBaseVel();
  s.ang_vel_world = body_->getBaseOmega();
  s.lin_vel_body = quatRotate(world_to_base, s.lin_vel_world);
  s.ang_vel_body = quatRotate(world_to_base, s.ang_vel_world);
  s.projected_gravity = quatRotate(world_to_base, btVector3(0, 0, -1));
  for (int j = 0; j < kAntJoints; ++j) {
    s.joint_pos[j] = body_->getJointPos(j);
    s.joint_vel[j] = body_->getJointVel(j);
    s.torque[j] = torque_[j];
  }
  return s;
}

}  // namespace curricullm
