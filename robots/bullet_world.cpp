#include "robots/bullet_world.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace curricullm {

JointDrive::JointDrive(btMultiBody* body, int link, JointRows rows)
    : JointConstraint(body, body, link, body->getLink(link).m_parent, 1, true,
                      MULTIBODY_CONSTRAINT_1DOF_JOINT_MOTOR),
      rows_(rows) {
  m_maxAppliedImpulse = BT_LARGE_FLOAT;
}

namespace {

int island_of(const btMultiBody* body, int link) {
  const btMultiBodyLinkCollider* own =
      link < 0 ? body->getBaseCollider() : body->getLink(link).m_collider;
  if (own) return own->getIslandTag();
  if (body->getBaseCollider()) return body->getBaseCollider()->getIslandTag();
  for (int i = 0; i < body->getNumLinks(); ++i)
    if (body->getLink(i).m_collider) return body->getLink(i).m_collider->getIslandTag();
  return -1;
}

btVector3 joint_axis_world(const btMultiBody* body, int link) {
  const btMultibodyLink& l = body->getLink(link);
  return quatRotate(l.m_cachedWorldTransform.getRotation(), l.m_axes[0].m_topVec);
}

}  // namespace

btScalar fill_joint_row(btMultiBodySolverConstraint& row, btMultiBodyJacobianData& data,
                        btMultiBody* body, int link, btScalar sign, btScalar lower, btScalar upper,
                        btMultiBodyConstraint* owner, int owner_row, JointResponses* shared) {
  const int ndof = body->getNumDofs() + 6;
  const int dof = 6 + body->getLink(link).m_dofOffset;
  row.m_multiBodyA = body;
  row.m_linkA = link;
  row.m_solverBodyIdA = -1;
  row.m_multiBodyB = nullptr;
  row.m_linkB = -1;
  row.m_solverBodyIdB = -1;
  row.m_orgConstraint = owner;
  row.m_orgDofIndex = owner_row;
  row.m_originalContactPoint = nullptr;
  // The solver keeps one delta-velocity block per multibody, found through its companion id.
  row.m_deltaVelAindex = body->getCompanionId();
  if (row.m_deltaVelAindex < 0) {
    row.m_deltaVelAindex = data.m_deltaVelocities.size();
    body->setCompanionId(row.m_deltaVelAindex);
    data.m_deltaVelocities.resize(data.m_deltaVelocities.size() + ndof);
  }
  row.m_jacAindex = data.m_jacobians.size();
  data.m_jacobians.resize(data.m_jacobians.size() + ndof);
  data.m_deltaVelocitiesUnitImpulse.resize(data.m_deltaVelocitiesUnitImpulse.size() + ndof);
  btScalar* jac = &data.m_jacobians[row.m_jacAindex];
  for (int i = 0; i < ndof; ++i) jac[i] = 0;
  jac[dof] = sign;
  btScalar* response = &data.m_deltaVelocitiesUnitImpulse[row.m_jacAindex];
  if (shared && static_cast<int>(shared->row.size()) < ndof) {
    shared->row.resize(ndof, -1);
    shared->sign.resize(ndof, 0);
  }
  if (shared && shared->row[dof] >= 0) {
    // The sweep is linear in the Jacobian: -J gives exactly the negated response.
    const btScalar* earlier = &data.m_deltaVelocitiesUnitImpulse[shared->row[dof]];
    const bool same = shared->sign[dof] == sign;
    for (int i = 0; i < ndof; ++i) response[i] = same ? earlier[i] : -earlier[i];
  } else {
    body->calcAccelerationDeltasMultiDof(jac, response, data.scratch_r, data.scratch_v);
    if (shared) shared->row[dof] = row.m_jacAindex, shared->sign[dof] = sign;
  }
  // Sums over all dofs in Bullet's order, so that the row is Bullet's to the bit.
  btScalar denominator = 0, velocity = 0;
  for (int i = 0; i < ndof; ++i) denominator += jac[i] * response[i];
  for (int i = 0; i < ndof; ++i) velocity += body->getVelocityVector()[i] * jac[i];
  row.m_jacDiagABInv = denominator > SIMD_EPSILON ? 1 / denominator : 0;
  btVector3 axis = sign * joint_axis_world(body, link);
  row.m_contactNormal1.setZero();
  row.m_contactNormal2.setZero();
  row.m_relpos1CrossNormal = axis;
  row.m_relpos2CrossNormal = -axis;
  row.m_angularComponentA.setZero();
  row.m_angularComponentB.setZero();
  row.m_friction = 0;
  row.m_appliedImpulse = 0;
  row.m_appliedPushImpulse = 0;
  row.m_rhs = 0;
  row.m_rhsPenetration = 0;
  row.m_cfm = 0;
  row.m_lowerLimit = lower;
  row.m_upperLimit = upper;
  return velocity;
}

void JointConstraint::finalizeMultiDof() {
  allocateJacobiansMultiDof();
  m_numDofsFinalized = m_jacSizeBoth;
}

void JointDrive::finalizeMultiDof() {
  JointConstraint::finalizeMultiDof();
  jacobianA(0)[6 + m_bodyA->getLink(m_linkA).m_dofOffset] = 1;  // for kBulletTwoBody only
}

int JointConstraint::getIslandIdA() const {
  return island_of(m_bodyA, m_linkA);
}

int JointConstraint::getIslandIdB() const {
  return getIslandIdA();
}

void JointDrive::createConstraintRows(btMultiBodyConstraintArray& rows,
                                      btMultiBodyJacobianData& data,
                                      const btContactSolverInfo& info) {
  if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
  btMultiBodySolverConstraint& row = rows.expandNonInitializing();
  btScalar velocity;
  if (rows_ != JointRows::kBulletTwoBody) {
    velocity = fill_joint_row(row, data, m_bodyA, m_linkA, 1, -m_maxAppliedImpulse,
                              m_maxAppliedImpulse, this, 0, responses_);
  } else {
    const btVector3 zero(0, 0, 0);
    velocity =
        fillMultiBodyConstraint(row, data, jacobianA(0), jacobianB(0), zero, zero, zero, zero, 0,
                                info, -m_maxAppliedImpulse, m_maxAppliedImpulse, true, 1, false, 0);
    row.m_orgConstraint = this;
    row.m_orgDofIndex = 0;
    btVector3 axis = joint_axis_world(m_bodyA, m_linkA);
    row.m_contactNormal1.setZero();
    row.m_contactNormal2.setZero();
    row.m_relpos1CrossNormal = axis;
    row.m_relpos2CrossNormal = -axis;
  }
  // Soften the row:  J v' + c lambda = v_target  (Bullet's PGS uses rhs - lambda * cfm).
  btScalar inverse_mass = row.m_jacDiagABInv > 0 ? 1 / row.m_jacDiagABInv : 0;
  btScalar inv = 1 / (inverse_mass + compliance_);
  row.m_jacDiagABInv = inv;
  row.m_rhs = (target_velocity_ - velocity) * inv;
  row.m_rhsPenetration = 0;
  row.m_cfm = compliance_ * inv;
}

JointLimit::JointLimit(btMultiBody* body, int link, btScalar lower, btScalar upper)
    : JointConstraint(body, body, link, body->getLink(link).m_parent, 2, true,
                      MULTIBODY_CONSTRAINT_LIMIT),
      lower_(lower),
      upper_(upper) {}

void JointLimit::createConstraintRows(btMultiBodyConstraintArray& rows,
                                      btMultiBodyJacobianData& data,
                                      const btContactSolverInfo& info) {
  if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
  btScalar q = m_bodyA->getJointPos(m_linkA);
  for (int bound = 0; bound < 2; ++bound) {
    // Distance inside the range: q - lower for the lower bound, upper - q for the upper one.
    btScalar inside = bound == 0 ? q - lower_ : upper_ - q;
    if (inside > 0) continue;
    btMultiBodySolverConstraint& row = rows.expandNonInitializing();
    btScalar velocity = fill_joint_row(row, data, m_bodyA, m_linkA, bound == 0 ? 1 : -1, 0,
                                       m_maxAppliedImpulse, this, bound, responses_);
    // Baumgarte: drive the velocity into the range at erp of the depth per step.
    btScalar positional = -inside * info.m_erp / info.m_timeStep;
    row.m_rhs = positional * row.m_jacDiagABInv + -velocity * row.m_jacDiagABInv;
  }
}

btMultiBodyConstraint* make_joint_limit(btMultiBody* body, int link, btScalar lower, btScalar upper,
                                        JointRows rows) {
  if (rows == JointRows::kBulletTwoBody)
    return new btMultiBodyJointLimitConstraint(body, link, lower, upper);
  return new JointLimit(body, link, lower, upper);
}

void set_joint_armature(btMultiBody* body, int link, btScalar armature) {
#ifdef BT_MULTIBODYLINK_HAS_ARMATURE
  body->getLink(link).m_jointArmature = armature;
#else
  (void)body, (void)link, (void)armature;
  throw std::invalid_argument(
      "joint armature: this Bullet has no armature (Debian's package; scripts/build-bullet-native "
      "builds one with scripts/bullet-armature.patch)");
#endif
}

btScalar JointDrive::applied_torque(btScalar dt) {
  return getAppliedImpulse(0) / dt;
}

BulletWorld::BulletWorld(btScalar erp) {
  btDefaultCollisionConstructionInfo info;
  info.m_defaultMaxPersistentManifoldPoolSize = 32;
  info.m_defaultMaxCollisionAlgorithmPoolSize = 32;
  config_ = std::make_unique<btDefaultCollisionConfiguration>(info);
  dispatcher_ = std::make_unique<btCollisionDispatcher>(config_.get());
  broadphase_ = std::make_unique<btSimpleBroadphase>(64);
  solver_ = std::make_unique<btMultiBodyConstraintSolver>();
  world_ = std::make_unique<btMultiBodyDynamicsWorld>(dispatcher_.get(), broadphase_.get(),
                                                      solver_.get(), config_.get());
  world_->setGravity(btVector3(0, 0, -9.81f));
  // Split impulse corrects position errors through rigid-body push velocities only; btMultiBody
  // rows never get them, so joint limits and deep contacts would never recover. Baumgarte (erp)
  // in the velocity rows works for every constraint type.
  world_->getSolverInfo().m_splitImpulse = false;
  world_->getSolverInfo().m_erp = erp;
}

BulletWorld::~BulletWorld() {
  for (btMultiBodyConstraint* c : constraints_) {
    world_->removeMultiBodyConstraint(c);
    delete c;
  }
  for (btMultiBodyLinkCollider* c : colliders_) {
    world_->removeCollisionObject(c);
    delete c;
  }
  for (btMultiBody* b : bodies_) {
    world_->removeMultiBody(b);
    delete b;
  }
  for (auto& s : statics_) world_->removeCollisionObject(s.get());
}

void BulletWorld::add_static(btCollisionShape* shape, const btTransform& where, btScalar friction) {
  auto object = std::make_unique<btCollisionObject>();
  object->setCollisionShape(shape);
  object->setWorldTransform(where);
  object->setFriction(friction);
  object->setRestitution(0);
  world_->addCollisionObject(object.get(), kGroupStatic, kGroupRobot);
  statics_.push_back(std::move(object));
}

void BulletWorld::add_robot(btMultiBody* body, std::vector<btMultiBodyLinkCollider*> colliders) {
  world_->addMultiBody(body);
  for (btMultiBodyLinkCollider* c : colliders) {
    world_->addCollisionObject(c, kGroupRobot, kGroupStatic);
    colliders_.push_back(c);
  }
  bodies_.push_back(body);
}

void BulletWorld::add_constraint(btMultiBodyConstraint* c) {
  if (auto* joint = dynamic_cast<JointConstraint*>(c)) joint->share_responses(&responses_);
  world_->addMultiBodyConstraint(c);
  constraints_.push_back(c);
}

void BulletWorld::step(btScalar dt) {
  std::fill(responses_.row.begin(), responses_.row.end(), -1);  // a new solver setup
  world_->stepSimulation(dt, 0, dt);
}

void BulletWorld::clear_contacts() {
  for (int i = 0; i < dispatcher_->getNumManifolds(); ++i)
    dispatcher_->getManifoldByIndexInternal(i)->clearManifold();
}

MassProperties sphere_mass(btScalar r, btScalar density) {
  btScalar m = density * btScalar(4.0 / 3.0 * M_PI) * r * r * r;
  btScalar i = btScalar(0.4) * m * r * r;
  return {m, btVector3(i, i, i)};
}

MassProperties capsule_mass_x(btScalar r, btScalar length, btScalar density) {
  btScalar cylinder = density * btScalar(M_PI) * r * r * length;
  btScalar spheres = density * btScalar(4.0 / 3.0 * M_PI) * r * r * r;
  btScalar axial = cylinder * r * r / 2 + spheres * btScalar(0.4) * r * r;
  btScalar across = cylinder * (r * r / 4 + length * length / 12) +
                    spheres * (btScalar(0.4) * r * r + length * length / 4 + 3 * length * r / 8);
  return {cylinder + spheres, btVector3(axial, across, across)};
}

MassProperties box_mass(const btVector3& h, btScalar m) {
  btVector3 e = 2 * h;
  return {m, btVector3(m / 12 * (e.y() * e.y() + e.z() * e.z()),
                       m / 12 * (e.x() * e.x() + e.z() * e.z()),
                       m / 12 * (e.x() * e.x() + e.y() * e.y()))};
}

MassProperties cylinder_mass_z(btScalar r, btScalar length, btScalar m) {
  btScalar across = m * (3 * r * r + length * length) / 12;
  return {m, btVector3(across, across, m * r * r / 2)};
}

btMatrix3x3 inertia_about(const MassProperties& p, const btMatrix3x3& rotation,
                          const btVector3& com, const btVector3& about) {
  btMatrix3x3 diag(p.inertia.x(), 0, 0, 0, p.inertia.y(), 0, 0, 0, p.inertia.z());
  btMatrix3x3 rotated = rotation * diag * rotation.transpose();
  btVector3 d = com - about;
  btScalar dd = d.dot(d);
  btMatrix3x3 shift(dd - d.x() * d.x(), -d.x() * d.y(), -d.x() * d.z(),  //
                    -d.y() * d.x(), dd - d.y() * d.y(), -d.y() * d.z(),  //
                    -d.z() * d.x(), -d.z() * d.y(), dd - d.z() * d.z());
  btMatrix3x3 out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[r][c] = rotated[r][c] + p.mass * shift[r][c];
  return out;
}

btStaticPlaneShape& shared_floor_shape() {
  static btStaticPlaneShape plane(btVector3(0, 0, 1), 0);
  return plane;
}

}  // namespace curricullm
