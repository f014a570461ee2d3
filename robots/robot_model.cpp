#include "robots/robot_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <stdexcept>
#include <string>

namespace curricullm {

namespace {

constexpr btScalar kShapeMargin = 0.001f;  // m

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw std::invalid_argument(source + ": " + what);
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

bool finite(const btVector3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

bool finite(const btMatrix3x3& m) {
  return finite(m[0]) && finite(m[1]) && finite(m[2]);
}

btMatrix3x3 add(const btMatrix3x3& a, const btMatrix3x3& b) {
  btMatrix3x3 r;
  for (int i = 0; i < 3; ++i) r[i] = a[i] + b[i];
  return r;
}

// Inertia about a point at offset `d` from the COM: I + m (|d|^2 E - d d^T).
btMatrix3x3 shifted_inertia(const btMatrix3x3& about_com, btScalar mass, const btVector3& d) {
  btScalar dd = d.dot(d);
  btMatrix3x3 shift(dd - d.x() * d.x(), -d.x() * d.y(), -d.x() * d.z(),  //
                    -d.y() * d.x(), dd - d.y() * d.y(), -d.y() * d.z(),  //
                    -d.z() * d.x(), -d.z() * d.y(), dd - d.z() * d.z());
  btMatrix3x3 r;
  for (int i = 0; i < 3; ++i) r[i] = about_com[i] + mass * shift[i];
  return r;
}

}  // namespace

btTransform pose_xyz_rpy(const btVector3& xyz, const btVector3& rpy) {
  btMatrix3x3 r;
  r.setEulerZYX(rpy.x(), rpy.y(), rpy.z());  // a vector is rotated about x, then y, then z
  return btTransform(r, xyz);
}

void check_robot_description(const RobotDescription& d) {
  std::map<std::string, const RobotLink*> links;
  for (const RobotLink& l : d.links) {
    if (l.name.empty()) fail(l.source, "link without a name");
    auto [it, fresh] = links.emplace(l.name, &l);
    if (!fresh)
      fail(l.source, "duplicate link name '" + l.name + "' (first: " + it->second->source + ")");
    if (!std::isfinite(l.mass) || l.mass < 0)
      fail(l.source, "mass must be finite and >= 0 (got " + number(l.mass) + ")");
    if (!finite(l.com) || !finite(l.inertia)) fail(l.source, "inertial values must be finite");
    PrincipalInertia p = principal_inertia(l.inertia);
    btScalar scale =
        std::fabs(l.inertia[0][0]) + std::fabs(l.inertia[1][1]) + std::fabs(l.inertia[2][2]);
    for (int k = 0; k < 3; ++k)
      if (p.moments[k] < -1e-6f * scale)
        fail(l.source, "inertia is not positive semi-definite (principal moments " +
                           number(p.moments[0]) + ", " + number(p.moments[1]) + ", " +
                           number(p.moments[2]) + ")");
  }
  if (d.links.empty()) fail(d.name, "robot has no links");
  std::map<std::string, const RobotJoint*> joints, parent_of;
  for (const RobotJoint& j : d.joints) {
    if (j.name.empty()) fail(j.source, "joint without a name");
    auto [it, fresh] = joints.emplace(j.name, &j);
    if (!fresh)
      fail(j.source, "duplicate joint name '" + j.name + "' (first: " + it->second->source + ")");
    if (!links.count(j.parent)) fail(j.source, "parent link '" + j.parent + "' is not defined");
    if (!links.count(j.child)) fail(j.source, "child link '" + j.child + "' is not defined");
    if (j.parent == j.child) fail(j.source, "link '" + j.child + "' is its own parent");
    auto [p, first] = parent_of.emplace(j.child, &j);
    if (!first)
      fail(j.source,
           "link '" + j.child + "' already has a parent joint (" + p->second->source + ")");
    if (j.kind == JointKind::kRevolute) {
      if (!finite(j.axis) || std::fabs(j.axis.length() - 1) > 1e-4f)
        fail(j.source, "joint axis must be a unit vector");
      if (!(j.lower <= j.upper))
        fail(j.source, "lower limit " + number(j.lower) + " > upper limit " + number(j.upper));
      if (!(j.effort >= 0))
        fail(j.source, "effort limit must be >= 0 (got " + number(j.effort) + ")");
    }
  }
  std::string root;
  for (const RobotLink& l : d.links)
    if (!parent_of.count(l.name)) {
      if (!root.empty())
        fail(l.source, "link '" + l.name + "' has no parent joint, but '" + root +
                           "' is already the root (a robot is one tree)");
      root = l.name;
    }
  if (root.empty()) fail(d.name, "every link has a parent joint: the joints form a cycle");
  // Walking up from every link must reach the root (a cycle among non-root links does not).
  for (const RobotLink& l : d.links) {
    std::string at = l.name;
    for (size_t steps = 0; at != root; ++steps) {
      if (steps > d.joints.size()) fail(parent_of.at(l.name)->source, "the joints form a cycle");
      at = parent_of.at(at)->parent;
    }
  }
}

std::string root_link(const RobotDescription& d) {
  for (const RobotLink& l : d.links) {
    bool has_parent = false;
    for (const RobotJoint& j : d.joints) has_parent |= j.child == l.name;
    if (!has_parent) return l.name;
  }
  return {};
}

double total_mass(const RobotDescription& d) {
  double m = 0;
  for (const RobotLink& l : d.links) m += l.mass;
  return m;
}

RobotDescription merge_fixed_joints(const RobotDescription& input) {
  RobotDescription d = input;
  auto link_index = [&d](const std::string& name) {
    for (size_t i = 0; i < d.links.size(); ++i)
      if (d.links[i].name == name) return static_cast<int>(i);
    return -1;
  };
  for (;;) {
    int fixed = -1;
    for (size_t j = 0; j < d.joints.size() && fixed < 0; ++j)
      if (d.joints[j].kind == JointKind::kFixed) fixed = static_cast<int>(j);
    if (fixed < 0) break;
    RobotJoint joint = d.joints[fixed];
    int pi = link_index(joint.parent), ci = link_index(joint.child);
    RobotLink child = d.links[ci];
    RobotLink& parent = d.links[pi];
    const btTransform& t = joint.origin;  // child frame in the parent frame
    btVector3 child_com = t * child.com;
    btScalar mass = parent.mass + child.mass;
    btVector3 com =
        mass > 0 ? (parent.mass * parent.com + child.mass * child_com) / mass : parent.com;
    btMatrix3x3 r = t.getBasis();
    btMatrix3x3 child_inertia = r * child.inertia * r.transpose();
    parent.inertia = add(shifted_inertia(parent.inertia, parent.mass, parent.com - com),
                         shifted_inertia(child_inertia, child.mass, child_com - com));
    parent.mass = mass;
    parent.com = com;
    for (RobotShape s : child.shapes) {
      s.origin = t * s.origin;
      parent.shapes.push_back(s);
    }
    for (RobotJoint& j : d.joints)
      if (j.parent == child.name) j.parent = joint.parent, j.origin = t * j.origin;
    d.joints.erase(d.joints.begin() + fixed);
    d.links.erase(d.links.begin() + ci);
  }
  return d;
}

PrincipalInertia principal_inertia(const btMatrix3x3& inertia) {
  double a[3][3], v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a[i][j] = 0.5 * (double(inertia[i][j]) + double(inertia[j][i]));
  // Cyclic Jacobi: each rotation zeroes one off-diagonal pair; converges in a few sweeps.
  for (int sweep = 0; sweep < 32; ++sweep) {
    double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    double diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
    if (off <= 1e-30 * diag || off == 0) break;
    for (int p = 0; p < 2; ++p)
      for (int q = p + 1; q < 3; ++q) {
        if (a[p][q] == 0) continue;
        double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
        double t = (theta >= 0 ? 1 : -1) / (std::fabs(theta) + std::sqrt(theta * theta + 1));
        double c = 1 / std::sqrt(t * t + 1), s = t * c;
        // A <- J^T A J and V <- V J with J the rotation in the (p, q) plane.
        double j[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
        j[p][p] = c, j[q][q] = c, j[p][q] = s, j[q][p] = -s;
        double ja[3][3] = {}, na[3][3] = {}, nv[3][3] = {};
        for (int r = 0; r < 3; ++r)
          for (int k = 0; k < 3; ++k)
            for (int m = 0; m < 3; ++m) ja[r][k] += j[m][r] * a[m][k];
        for (int r = 0; r < 3; ++r)
          for (int k = 0; k < 3; ++k)
            for (int m = 0; m < 3; ++m)
              na[r][k] += ja[r][m] * j[m][k], nv[r][k] += v[r][m] * j[m][k];
        for (int r = 0; r < 3; ++r)
          for (int k = 0; k < 3; ++k) a[r][k] = na[r][k], v[r][k] = nv[r][k];
      }
  }
  double det = v[0][0] * (v[1][1] * v[2][2] - v[1][2] * v[2][1]) -
               v[0][1] * (v[1][0] * v[2][2] - v[1][2] * v[2][0]) +
               v[0][2] * (v[1][0] * v[2][1] - v[1][1] * v[2][0]);
  if (det < 0)
    for (int r = 0; r < 3; ++r) v[r][2] = -v[r][2];
  PrincipalInertia p;
  p.moments = btVector3(btScalar(a[0][0]), btScalar(a[1][1]), btScalar(a[2][2]));
  p.axes = btMatrix3x3(btScalar(v[0][0]), btScalar(v[0][1]), btScalar(v[0][2]),  //
                       btScalar(v[1][0]), btScalar(v[1][1]), btScalar(v[1][2]),  //
                       btScalar(v[2][0]), btScalar(v[2][1]), btScalar(v[2][2]));
  return p;
}

RobotModel::RobotModel(const RobotDescription& description) {
  check_robot_description(description);
  RobotDescription merged = merge_fixed_joints(description);
  // Breadth-first order from the root; children in declaration order.
  merged_.name = merged.name;
  std::deque<std::string> queue{root_link(merged)};
  while (!queue.empty()) {
    std::string at = queue.front();
    queue.pop_front();
    for (const RobotLink& l : merged.links)
      if (l.name == at) merged_.links.push_back(l);
    for (const RobotJoint& j : merged.joints)
      if (j.parent == at) merged_.joints.push_back(j), queue.push_back(j.child);
  }
  const int n = static_cast<int>(merged_.links.size());
  principal_.resize(n);
  body_from_link_.resize(n);
  placed_.resize(n);
  link_shape_.assign(n, nullptr);
  for (int i = 0; i < n; ++i) {
    const RobotLink& l = merged_.links[i];
    if (i > 0 && !(l.mass > 0))
      fail(l.source, "link '" + l.name + "' is moved by joint '" + merged_.joints[i - 1].name +
                         "' but has no mass (give it an <inertial> with mass > 0)");
    principal_[i] = principal_inertia(l.inertia);
    // Bullet needs strictly positive moments; a point mass gets a negligible rotational inertia.
    btScalar floor = std::max(btScalar(1e-9), btScalar(1e-9) * l.mass);
    for (int k = 0; k < 3; ++k)
      principal_[i].moments[k] = std::max(principal_[i].moments[k], floor);
    body_from_link_[i] = btTransform(principal_[i].axes, l.com);
    if (l.shapes.empty()) continue;
    auto compound = std::make_unique<btCompoundShape>(false, static_cast<int>(l.shapes.size()));
    btTransform body_from_link_inverse = body_from_link_[i].inverse();
    for (const RobotShape& s : l.shapes) {
      std::unique_ptr<btCollisionShape> shape;
      switch (s.kind) {
        case RobotShape::Kind::kBox:
          shape = std::make_unique<btBoxShape>(s.size / 2);
          break;
        case RobotShape::Kind::kCylinder:
          shape =
              std::make_unique<btCylinderShapeZ>(btVector3(s.size.x(), s.size.x(), s.size.y() / 2));
          break;
        case RobotShape::Kind::kSphere:
          shape = std::make_unique<btSphereShape>(s.size.x());
          break;
      }
      if (s.kind != RobotShape::Kind::kSphere) shape->setMargin(kShapeMargin);
      btTransform in_body = body_from_link_inverse * s.origin;
      compound->addChildShape(in_body, shape.get());
      placed_[i].push_back({s.kind, s.size, in_body});
      owned_shapes_.push_back(std::move(shape));
    }
    link_shape_[i] = compound.get();
    owned_shapes_.push_back(std::move(compound));
  }
}

RobotModel::~RobotModel() = default;

int RobotModel::find_joint(std::string_view name) const {
  for (size_t j = 0; j < merged_.joints.size(); ++j)
    if (merged_.joints[j].name == name) return static_cast<int>(j);
  return -1;
}

int RobotModel::find_link(std::string_view name) const {
  for (size_t i = 0; i < merged_.links.size(); ++i)
    if (merged_.links[i].name == name) return static_cast<int>(i);
  return -1;
}

double RobotModel::total_mass() const {
  return curricullm::total_mass(merged_);
}

btMultiBody* RobotModel::build(BulletWorld& world, btScalar friction) const {
  const int num = num_joints();
  auto* body = new btMultiBody(num, merged_.links[0].mass, principal_[0].moments, false, false);
  body->setLinearDamping(0);
  body->setAngularDamping(0);
  body->setHasSelfCollision(false);
  for (int j = 0; j < num; ++j) {
    const RobotJoint& joint = merged_.joints[j];
    int child = j + 1, parent = find_link(joint.parent);
    const btMatrix3x3& r_parent = principal_[parent].axes;
    const btMatrix3x3& r_child = principal_[child].axes;
    const btMatrix3x3& r_origin = joint.origin.getBasis();
    // Parent body coordinates -> child body coordinates at q = 0.
    btMatrix3x3 parent_to_child = r_child.transpose() * r_origin.transpose() * r_parent;
    btQuaternion rot;
    parent_to_child.getRotation(rot);
    btVector3 axis = r_child.transpose() * joint.axis;
    btVector3 parent_com_to_pivot =
        r_parent.transpose() * (joint.origin.getOrigin() - merged_.links[parent].com);
    btVector3 pivot_to_com = r_child.transpose() * merged_.links[child].com;
    body->setupRevolute(j, merged_.links[child].mass, principal_[child].moments, parent - 1, rot,
                        axis, parent_com_to_pivot, pivot_to_com, true);
  }
  body->finalizeMultiDof();
  std::vector<btMultiBodyLinkCollider*> colliders;
  for (int i = 0; i <= num; ++i) {
    if (!link_shape_[i]) continue;
    auto* c = new btMultiBodyLinkCollider(body, i - 1);
    c->setCollisionShape(link_shape_[i]);
    c->setFriction(friction);
    c->setRestitution(0);
    if (i == 0)
      body->setBaseCollider(c);
    else
      body->getLink(i - 1).m_collider = c;
    colliders.push_back(c);
  }
  world.add_robot(body, colliders);
  return body;
}

btScalar RobotModel::lowest_point(const btMultiBody& body) const {
  btScalar lowest = BT_LARGE_FLOAT;
  for (size_t i = 0; i < placed_.size(); ++i) {
    if (placed_[i].empty()) continue;
    const btMultiBodyLinkCollider* c =
        i == 0 ? body.getBaseCollider() : body.getLink(static_cast<int>(i) - 1).m_collider;
    for (const PlacedShape& s : placed_[i]) {
      btTransform w = c->getWorldTransform() * s.in_body;
      const btMatrix3x3& r = w.getBasis();
      btScalar z = w.getOrigin().z(), low = z;
      switch (s.kind) {
        case RobotShape::Kind::kBox:
          low = z - (std::fabs(r[2][0]) * s.size.x() + std::fabs(r[2][1]) * s.size.y() +
                     std::fabs(r[2][2]) * s.size.z()) /
                        2;
          break;
        case RobotShape::Kind::kCylinder: {
          btScalar az = std::fabs(r[2][2]);  // world z component of the cylinder axis
          low =
              z - az * s.size.y() / 2 - s.size.x() * std::sqrt(std::max(btScalar(0), 1 - az * az));
          break;
        }
        case RobotShape::Kind::kSphere:
          low = z - s.size.x();
          break;
      }
      lowest = std::min(lowest, low);
    }
  }
  return lowest;
}

}  // namespace curricullm
