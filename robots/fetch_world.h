// RigidWorld: one small btDiscreteDynamicsWorld per Fetch env (rigid bodies only, no multibody).
//
// The Fetch scenes are three bodies (table, object, gripper) stepped 20 times per env step, so
// the per-substep overhead matters more than features: a plain btDiscreteDynamicsWorld with a
// btSimpleBroadphase and collision pools shrunk to a handful of manifolds (Bullet's defaults cost
// ~4 MB per world) is cheaper than BulletWorld's btMultiBodyDynamicsWorld. Convex-convex pairs
// (the puck's cylinder on the table) build a full contact manifold in one substep (multipoint
// perturbation), so a resting object does not rock while its manifold fills up.
//
// Cost trims: no motion states (nothing renders), static AABBs are computed once, not every
// substep. Owns the world, the static collision objects and the rigid bodies added to it;
// collision *shapes* are not owned: envs share one immutable set of shapes
// across all their worlds (function-local statics).
#pragma once

#include <btBulletDynamicsCommon.h>

#include <memory>
#include <vector>

namespace curricullm {

class RigidWorld {
 public:
  RigidWorld();
  ~RigidWorld();
  RigidWorld(const RigidWorld&) = delete;
  RigidWorld& operator=(const RigidWorld&) = delete;

  btDiscreteDynamicsWorld& world() { return *world_; }
  // Adds a static collision object (table, floor) with a shared shape.
  void add_static(btCollisionShape* shape, const btTransform& where, btScalar friction);
  // Adds a dynamic body (mass > 0) with a shared shape; the world keeps ownership. Bodies never
  // sleep (a sleeping object would not depend on the history in an obvious way). It collides
  // with the objects whose group is in `collides_with` (default: everything).
  btRigidBody* add_body(btCollisionShape* shape, btScalar mass, const btVector3& inertia,
                        btScalar friction, int group = btBroadphaseProxy::DefaultFilter,
                        int collides_with = btBroadphaseProxy::AllFilter);
  // One physics step of exactly dt seconds.
  void step(btScalar dt) { world_->stepSimulation(dt, 0, dt); }
  // Places `body` at `where` at rest and drops every cached contact (warm-start data), so a new
  // episode does not depend on the previous one.
  void place(btRigidBody* body, const btTransform& where);
  void clear_contacts();

 private:
  std::unique_ptr<btDefaultCollisionConfiguration> config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btBroadphaseInterface> broadphase_;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver_;
  std::unique_ptr<btDiscreteDynamicsWorld> world_;
  std::vector<std::unique_ptr<btCollisionObject>> statics_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;
};

}  // namespace curricullm
