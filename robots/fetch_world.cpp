#include "robots/fetch_world.h"

namespace curricullm {

RigidWorld::RigidWorld() {
  btDefaultCollisionConstructionInfo info;
  info.m_defaultMaxPersistentManifoldPoolSize = 8;
  info.m_defaultMaxCollisionAlgorithmPoolSize = 16;
  config_ = std::make_unique<btDefaultCollisionConfiguration>(info);
  config_->setConvexConvexMultipointIterations(3, 3);
  dispatcher_ = std::make_unique<btCollisionDispatcher>(config_.get());
  broadphase_ = std::make_unique<btSimpleBroadphase>(8);
  solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
  world_ = std::make_unique<btDiscreteDynamicsWorld>(dispatcher_.get(), broadphase_.get(),
                                                     solver_.get(), config_.get());
  world_->setGravity(btVector3(0, 0, -9.81f));
  world_->setForceUpdateAllAabbs(false);  // statics never move
  // Penetration is always resolved by split impulses (position only): Bullet's default turns
  // shallow penetration into velocity, which launched a struck puck ~0.17 m/s faster than the
  // gripper that hit it.
  world_->getSolverInfo().m_splitImpulse = 1;
  world_->getSolverInfo().m_splitImpulsePenetrationThreshold = 0;
}

RigidWorld::~RigidWorld() {
  for (auto& b : bodies_) world_->removeRigidBody(b.get());
  for (auto& s : statics_) world_->removeCollisionObject(s.get());
}

void RigidWorld::add_static(btCollisionShape* shape, const btTransform& where, btScalar friction) {
  auto object = std::make_unique<btCollisionObject>();
  object->setCollisionShape(shape);
  object->setWorldTransform(where);
  object->setFriction(friction);
  object->setRestitution(0);
  world_->addCollisionObject(object.get(), btBroadphaseProxy::StaticFilter,
                             btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::StaticFilter);
  statics_.push_back(std::move(object));
}

btRigidBody* RigidWorld::add_body(btCollisionShape* shape, btScalar mass, const btVector3& inertia,
                                  btScalar friction, int group, int collides_with) {
  btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr, shape, inertia);
  info.m_friction = friction;
  info.m_restitution = 0;
  info.m_linearDamping = 0;
  info.m_angularDamping = 0;
  auto body = std::make_unique<btRigidBody>(info);
  body->setActivationState(DISABLE_DEACTIVATION);
  world_->addRigidBody(body.get(), group, collides_with);
  btRigidBody* raw = body.get();
  bodies_.push_back(std::move(body));
  return raw;
}

void RigidWorld::place(btRigidBody* body, const btTransform& where) {
  body->setWorldTransform(where);
  body->setInterpolationWorldTransform(where);
  body->setLinearVelocity(btVector3(0, 0, 0));
  body->setAngularVelocity(btVector3(0, 0, 0));
  body->setInterpolationLinearVelocity(btVector3(0, 0, 0));
  body->setInterpolationAngularVelocity(btVector3(0, 0, 0));
  body->clearForces();
  world_->updateSingleAabb(body);
}

void RigidWorld::clear_contacts() {
  for (int i = 0; i < dispatcher_->getNumManifolds(); ++i)
    dispatcher_->getManifoldByIndexInternal(i)->clearManifold();
}

}  // namespace curricullm
