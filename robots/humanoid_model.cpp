#include "robots/humanoid_model.h"

#include <cmath>

namespace curricullm {

namespace {

constexpr btScalar kPi = btScalar(M_PI);
constexpr btScalar kDeg = kPi / 180;

struct LinkRow {
  const char* name;
  btScalar mass;
  btScalar com[3];
  btScalar ixx, ixy, ixz, iyy, iyz, izz;
};

// facts section 2 (the foot frames LL_FOOT / LR_FOOT: 1e-9 kg, zero inertia)
const LinkRow kLinks[] = {
    {"torso",
     5.3781181f,
     {0.012329f, -0.002356f, 0.114047f},
     0.089876f,
     -0.0012037f,
     -0.00038412f,
     0.081725f,
     0.00060976f,
     0.053042f},
    {"ll_hr",
     0.797f,
     {-0.007175f, 0.000638f, -0.06033f},
     0.0016406f,
     4.2347e-06f,
     -0.00011521f,
     0.0012484f,
     5.8764e-06f,
     0.00078961f},
    {"ll_haa",
     0.897f,
     {0.000607f, -0.009735f, -0.061109f},
     0.0014613f,
     -9.5087e-07f,
     4.9263e-06f,
     0.0018642f,
     -0.00015709f,
     0.00094931f},
    {"ll_hfe",
     2.689f,
     {-0.0597f, -0.000999f, 0.045473f},
     0.0059944f,
     0.00019079f,
     0.0014556f,
     0.018188f,
     -5.441e-05f,
     0.018978f},
    {"ll_kfe",
     0.35f,
     {-0.085695f, -0.00928f, -0.002232f},
     0.0001085f,
     -0.00013018f,
     -8.4279e-06f,
     0.0015842f,
     -4.6628e-06f,
     0.0016101f},
    {"ll_ffe",
     0.09932275f,
     {-0.001078f, 0.023771f, 0.000068f},
     7.622e-05f,
     -1.217e-05f,
     2.7667e-07f,
     1.1576e-05f,
     9.1678e-07f,
     8.2015e-05f},
    {"ll_faa",
     0.507f,
     {-0.000029f, -0.016398f, 0.015339f},
     0.0010942f,
     1.2623e-06f,
     3.5182e-06f,
     0.00091019f,
     -0.00019146f,
     0.00044397f},
    {"LL_FOOT", 1e-9f, {0, 0, 0}, 0, 0, 0, 0, 0, 0},
    {"lr_hr",
     0.797f,
     {-0.007175f, -0.000638f, -0.06033f},
     0.001641f,
     8.0631e-07f,
     -0.00011521f,
     0.0012484f,
     -4.369e-06f,
     0.00078997f},
    {"lr_haa",
     0.897f,
     {0.000607f, 0.009735f, -0.061109f},
     0.0014661f,
     -9.746e-08f,
     1.2006e-06f,
     0.0018651f,
     0.00015962f,
     0.00094541f},
    {"lr_hfe",
     2.689f,
     {-0.0597f, -0.000999f, -0.045473f},
     0.0059944f,
     0.0001919f,
     -0.0014561f,
     0.018186f,
     5.4856e-05f,
     0.018976f},
    {"lr_kfe",
     0.35f,
     {-0.085695f, -0.00928f, 0.002232f},
     0.0001085f,
     -0.00013018f,
     8.4281e-06f,
     0.0015842f,
     4.6628e-06f,
     0.0016101f},
    {"lr_ffe",
     0.09932228f,
     {-0.001078f, 0.023771f, -0.000068f},
     7.622e-05f,
     -1.2169e-05f,
     -2.7661e-07f,
     1.1576e-05f,
     -9.1668e-07f,
     8.2015e-05f},
    {"lr_faa",
     0.507f,
     {0.000029f, -0.016337f, 0.015339f},
     0.0010949f,
     -1.3506e-06f,
     -3.5176e-06f,
     0.00091019f,
     -0.00019143f,
     0.00044463f},
    {"LR_FOOT", 1e-9f, {0, 0, 0}, 0, 0, 0, 0, 0, 0},
};

struct ShapeRow {
  const char* link;
  RobotShape::Kind kind;
  btScalar size[3];  // box: edges; cylinder: radius, length
  btScalar xyz[3], rpy[3];
};

constexpr auto kBox = RobotShape::Kind::kBox;
constexpr auto kCylinder = RobotShape::Kind::kCylinder;
constexpr btScalar kSolePitch = -80 * kDeg;  // the sole's -1.396 rad pitch term (facts 3)

// facts section 3
const ShapeRow kShapes[] = {
    {"torso", kBox, {0.18f, 0.25f, 0.25f}, {0.02f, 0, 0.12f}, {0, 0, 0}},
    {"ll_haa",
     kCylinder,
     {0.055f, 0.05f, 0},
     {0.000068f, -0.015f, -0.064932f},
     {kPi / 2, kPi / 4, 0}},
    {"ll_hfe", kCylinder, {0.0615f, 0.09f, 0}, {0.000096f, 0, 0.0542f}, {-kPi, 0, kPi / 2}},
    {"ll_hfe", kCylinder, {0.052f, 0.08f, 0}, {-0.114904f, 0, 0.0592f}, {-kPi, 0, kPi / 2}},
    {"ll_kfe", kBox, {0.03f, 0.04f, 0.16f}, {-0.056904f, -0.001172f, 0}, {kPi / 2, 0, kPi / 2}},
    {"ll_faa",
     kBox,
     {0.16f, 0.055f, 0.012f},
     {0, -0.042904f, 0.013328f},
     {-kPi, kSolePitch, kPi / 2}},
    {"ll_faa", kCylinder, {0.027f, 0.065f, 0}, {0, 0.000096f, 0.038828f}, {-kPi, 0, kPi / 2}},
    {"lr_haa",
     kCylinder,
     {0.055f, 0.05f, 0},
     {0.000068f, 0.015f, -0.064932f},
     {kPi / 2, kPi / 4, 0}},
    {"lr_hfe", kCylinder, {0.0615f, 0.09f, 0}, {0.000096f, 0, -0.0542f}, {-kPi, 0, kPi / 2}},
    {"lr_hfe", kCylinder, {0.052f, 0.08f, 0}, {-0.114904f, 0, -0.0592f}, {-kPi, 0, kPi / 2}},
    {"lr_kfe", kBox, {0.03f, 0.04f, 0.16f}, {-0.056904f, -0.001172f, 0}, {kPi / 2, 0, kPi / 2}},
    {"lr_faa",
     kBox,
     {0.16f, 0.055f, 0.012f},
     {0, -0.042904f, 0.013328f},
     {kPi, kSolePitch, kPi / 2}},
    {"lr_faa", kCylinder, {0.027f, 0.065f, 0}, {0, 0.000096f, 0.038828f}, {kPi, 0, kPi / 2}},
};

struct JointRow {
  const char* name;
  bool fixed;
  const char* parent;
  const char* child;
  btScalar xyz[3], rpy[3];
  btScalar lower_deg, upper_deg, effort, velocity;
};

// facts section 4; every revolute axis is the child's +z
const JointRow kJoints[] = {
    {"LL_HR", false, "torso", "ll_hr", {0, 0.07f, 0}, {0, kPi / 4, 0}, -35, 35, 20, 23},
    {"LL_HAA", false, "ll_hr", "ll_haa", {0.0158f, 0, -0.065f}, {0, -kPi / 2, 0}, -35, 35, 20, 23},
    {"LL_HFE",
     false,
     "ll_haa",
     "ll_hfe",
     {0, 0.0158f, -0.065f},
     {-kPi / 2, -kPi / 4, 0},
     -100,
     30,
     30,
     20},
    {"LL_KFE", false, "ll_hfe", "ll_kfe", {-0.22f, 0, 0.0742f}, {0, 0, 0}, 0, 120, 30, 14},
    {"LL_FFE", false, "ll_kfe", "ll_ffe", {-0.18f, 0, 0}, {0, 0, 0}, -30, 40, 20, 20},
    {"LL_FAA", false, "ll_ffe", "ll_faa", {0, 0.0175f, 0}, {-kPi / 2, -kPi / 2, 0}, -30, 30, 5, 42},
    {"LL_FOOT_frame",
     true,
     "ll_faa",
     "LL_FOOT",
     {0, -0.048689f, 0.014485f},
     {kPi, -80 * kDeg, kPi / 2},
     0,
     0,
     0,
     0},
    {"LR_HR", false, "torso", "lr_hr", {0, -0.07f, 0}, {0, kPi / 4, 0}, -35, 35, 20, 23},
    {"LR_HAA", false, "lr_hr", "lr_haa", {0.0158f, 0, -0.065f}, {0, -kPi / 2, 0}, -35, 35, 20, 23},
    {"LR_HFE",
     false,
     "lr_haa",
     "lr_hfe",
     {0, -0.0158f, -0.065f},
     {-kPi / 2, -kPi / 4, 0},
     -100,
     30,
     30,
     20},
    {"LR_KFE", false, "lr_hfe", "lr_kfe", {-0.22f, 0, -0.0742f}, {0, 0, 0}, 0, 120, 30, 14},
    {"LR_FFE", false, "lr_kfe", "lr_ffe", {-0.18f, 0, 0}, {0, 0, 0}, -30, 40, 20, 23},
    {"LR_FAA", false, "lr_ffe", "lr_faa", {0, 0.0175f, 0}, {-kPi / 2, -kPi / 2, 0}, -30, 30, 5, 42},
    {"LR_FOOT_frame",
     true,
     "lr_faa",
     "LR_FOOT",
     {0, -0.048689f, 0.014485f},
     {-kPi, -80 * kDeg, kPi / 2},
     0,
     0,
     0,
     0},
};

btVector3 vec(const btScalar (&v)[3]) {
  return btVector3(v[0], v[1], v[2]);
}

}  // namespace

RobotDescription berkeley_humanoid_description() {
  RobotDescription d;
  d.name = "berkeley_humanoid";
  for (const LinkRow& r : kLinks) {
    RobotLink l;
    l.name = r.name;
    l.source = "berkeley_humanoid (built-in): <link name=\"" + l.name + "\">";
    l.mass = r.mass;
    l.com = vec(r.com);
    l.inertia = btMatrix3x3(r.ixx, r.ixy, r.ixz, r.ixy, r.iyy, r.iyz, r.ixz, r.iyz, r.izz);
    for (const ShapeRow& s : kShapes)
      if (l.name == s.link) {
        RobotShape shape;
        shape.kind = s.kind;
        shape.size = vec(s.size);
        shape.origin = pose_xyz_rpy(vec(s.xyz), vec(s.rpy));
        l.shapes.push_back(shape);
      }
    d.links.push_back(std::move(l));
  }
  for (const JointRow& r : kJoints) {
    RobotJoint j;
    j.name = r.name;
    j.source = "berkeley_humanoid (built-in): <joint name=\"" + j.name + "\">";
    j.kind = r.fixed ? JointKind::kFixed : JointKind::kRevolute;
    j.parent = r.parent;
    j.child = r.child;
    j.origin = pose_xyz_rpy(vec(r.xyz), vec(r.rpy));
    j.axis = btVector3(0, 0, 1);
    j.lower = r.lower_deg * kDeg;
    j.upper = r.upper_deg * kDeg;
    j.effort = r.effort;
    j.velocity = r.velocity;
    d.joints.push_back(std::move(j));
  }
  return d;
}

}  // namespace curricullm
