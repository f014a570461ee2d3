// Robot descriptions and the one builder that turns them into Bullet multibodies.
//
// RobotDescription is a robot as links and joints, the way a URDF states it: each link has a
// mass, a centre of mass, a full inertia tensor and collision primitives in its own frame; each
// joint places its child link's frame in its parent's (origin at q = 0, then a rotation by q about
// the axis). Built-in models write one in C++ (robots/humanoid_model.h), robots/urdf.h reads one
// from a file; both then go through RobotModel, so there is exactly one path to physics.
//
// RobotModel is the compiled, immutable form shared by every world of an env (build it once, use
// it from many threads):
//   - fixed joints are merged away (child mass, inertia and shapes folded into the parent, the
//     child's own joints re-attached to the parent with composed origins);
//   - links are ordered breadth-first from the root (children in declaration order), so
//     `joints()[j]` moves `links()[j + 1]`, which is Bullet link j; links()[0] is the root and
//     the floating base;
//   - every inertia tensor is diagonalised (3x3 Jacobi): Bullet wants a diagonal inertia in the
//     link frame, so each Bullet link frame ("body frame") sits at the link's COM with its axes
//     along the principal axes; body_from_link() gives that frame in the URDF link frame, and
//     joint axes, pivots and collision shapes are expressed in it;
//   - collision shapes (box, cylinder along z, sphere) are built once; every world's colliders
//     point at the same shapes (margins 1 mm, so thin soles are not swallowed by Bullet's default
//     4 cm margin).
// Self-collision is off (robot parts collide only with the static scene, see BulletWorld).
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "robots/bullet_world.h"

namespace curricullm {

struct RobotShape {
  enum class Kind { kBox, kCylinder, kSphere };
  Kind kind = Kind::kBox;
  // box: full edge lengths (x, y, z); cylinder: (radius, length, 0), along local z, centred;
  // sphere: (radius, 0, 0)
  btVector3 size{0, 0, 0};
  btTransform origin = btTransform::getIdentity();  // shape frame in the link frame
};

struct RobotLink {
  std::string name;
  btScalar mass = 0;
  btVector3 com{0, 0, 0};  // centre of mass, link frame
  // Full symmetric tensor about the COM, in link-frame axes (URDF's ixx ixy ixz iyy iyz izz).
  btMatrix3x3 inertia{0, 0, 0, 0, 0, 0, 0, 0, 0};
  std::vector<RobotShape> shapes;
  std::string source;  // where it was declared, prefix of error messages ("a.urdf:3: <link ...>")
};

enum class JointKind { kRevolute, kFixed };

struct RobotJoint {
  std::string name;
  JointKind kind = JointKind::kRevolute;
  std::string parent, child;                        // link names
  btTransform origin = btTransform::getIdentity();  // child frame in the parent frame at q = 0
  btVector3 axis{1, 0, 0};                          // unit vector, child frame (revolute)
  btScalar lower = 0, upper = 0;                    // rad (revolute)
  btScalar effort = 0, velocity = 0;                // N m, rad/s (revolute)
  std::string source;
};

struct RobotDescription {
  std::string name;
  std::vector<RobotLink> links;
  std::vector<RobotJoint> joints;
};

// URDF's pose convention: translate(xyz) * Rz(yaw) * Ry(pitch) * Rx(roll), rpy = (roll, pitch,
// yaw).
btTransform pose_xyz_rpy(const btVector3& xyz, const btVector3& rpy);

// Checks the kinematic tree: unique link and joint names, every joint names existing links, no
// link has two parent joints, exactly one root, no cycles, revolute axes of unit length, limits
// ordered, masses and inertias finite and non-negative. Throws std::invalid_argument prefixed
// with the offending element's `source`.
void check_robot_description(const RobotDescription& description);
// Name of the link that no joint has as its child (call after check_robot_description).
std::string root_link(const RobotDescription& description);
double total_mass(const RobotDescription& description);
// Folds every fixed joint's child into its parent (mass, COM, inertia about the combined COM,
// collision shapes); joints hanging off a merged child move to the parent with composed
// origins. Joint and link order is otherwise kept.
RobotDescription merge_fixed_joints(const RobotDescription& description);

// inertia = axes * diag(moments) * axes^T; the columns of `axes` are orthonormal, det(axes) = +1.
struct PrincipalInertia {
  btVector3 moments{0, 0, 0};
  btMatrix3x3 axes = btMatrix3x3::getIdentity();
};
PrincipalInertia principal_inertia(const btMatrix3x3& inertia);

class RobotModel {
 public:
  // Checks, merges fixed joints, orders the links and builds the shapes. Throws
  // std::invalid_argument (prefixed with the element's source) for a link that moves but has no
  // mass, and for an invalid tree.
  explicit RobotModel(const RobotDescription& description);
  ~RobotModel();
  RobotModel(const RobotModel&) = delete;
  RobotModel& operator=(const RobotModel&) = delete;

  // Merged and breadth-first ordered: links()[0] is the root, joints()[j] moves links()[j + 1].
  const std::string& name() const { return merged_.name; }
  const std::vector<RobotLink>& links() const { return merged_.links; }
  const std::vector<RobotJoint>& joints() const { return merged_.joints; }
  int num_joints() const { return static_cast<int>(merged_.joints.size()); }
  int find_joint(std::string_view name) const;  // index or -1
  int find_link(std::string_view name) const;   // index or -1
  double total_mass() const;

  // The Bullet frame of link `link` (at its COM, principal axes) in its link frame.
  const btTransform& body_from_link(int link) const { return body_from_link_[link]; }
  const PrincipalInertia& principal(int link) const { return principal_[link]; }

  // Builds one instance into `world` (the world owns the body and its colliders): a floating
  // base at the root, revolute links, colliders with `friction` (restitution 0) in the robot
  // collision group. The body starts at the origin, all joints at 0.
  btMultiBody* build(BulletWorld& world, btScalar friction) const;

  // Lowest world z of all collision shapes of `body` (a body built from this model), from its
  // colliders' current world transforms.
  btScalar lowest_point(const btMultiBody& body) const;

 private:
  struct PlacedShape {  // one primitive in its link's Bullet frame
    RobotShape::Kind kind;
    btVector3 size;
    btTransform in_body;
  };
  RobotDescription merged_;
  std::vector<PrincipalInertia> principal_;
  std::vector<btTransform> body_from_link_;
  std::vector<std::vector<PlacedShape>> placed_;                 // per link
  std::vector<btCompoundShape*> link_shape_;                     // per link; nullptr: no collision
  std::vector<std::unique_ptr<btCollisionShape>> owned_shapes_;  // children and compounds
};

}  // namespace curricullm
