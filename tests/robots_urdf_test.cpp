// Robot descriptions, the URDF loader and the one multibody builder: merging of fixed joints,
// inertia diagonalisation, error messages, and the built-in Berkeley Humanoid against the facts
// (and against the original URDF when ../shared/reference holds it).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>

#include "robots/humanoid_model.h"
#include "robots/robot_model.h"
#include "robots/urdf.h"

namespace curricullm {
namespace {

const std::string kTestUrdf = std::string(CURRICULLM_SOURCE_DIR) + "/tests/data/test_arm.urdf";
const std::string kBerkeleyUrdf =
    std::string(CURRICULLM_SOURCE_DIR) + "/../shared/reference/berkeley_humanoid.urdf";

void expect_near(const btVector3& a, const btVector3& b, float tolerance, const std::string& what) {
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], b[k], tolerance) << what << " component " << k;
}

std::string parse_error(const std::string& xml) {
  try {
    parse_urdf(xml, "t.urdf");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

// A valid two-link robot whose joint block can be replaced.
std::string robot_with_joint(const std::string& joint) {
  return "<robot name=\"r\">\n"                            // line 1
         "<link name=\"a\"><inertial><mass value=\"1\"/>"  // line 2
         "<inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" "
         "izz=\"1\"/></inertial></link>\n"
         "<link name=\"b\"><inertial><mass value=\"1\"/>"  // line 3
         "<inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" "
         "izz=\"1\"/></inertial></link>\n" +
         joint + "\n</robot>\n";  // line 4...
}

TEST(PrincipalInertia, DiagonalisesARotatedTensor) {
  // diag(1, 2, 3) rotated by 0.7 rad about (1, 2, 3).
  btMatrix3x3 r(btQuaternion(btVector3(1, 2, 3).normalized(), 0.7f));
  btMatrix3x3 d(1, 0, 0, 0, 2, 0, 0, 0, 3);
  btMatrix3x3 tensor = r * d * r.transpose();
  PrincipalInertia p = principal_inertia(tensor);
  btMatrix3x3 back = p.axes *
                     btMatrix3x3(p.moments.x(), 0, 0, 0, p.moments.y(), 0, 0, 0, p.moments.z()) *
                     p.axes.transpose();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(back[i][j], tensor[i][j], 1e-5f);
  EXPECT_NEAR(p.axes.determinant(), 1.0f, 1e-5f);
  btVector3 m = p.moments;
  float sorted[3] = {m.x(), m.y(), m.z()};
  std::sort(sorted, sorted + 3);
  EXPECT_NEAR(sorted[0], 1.0f, 1e-5f);
  EXPECT_NEAR(sorted[1], 2.0f, 1e-5f);
  EXPECT_NEAR(sorted[2], 3.0f, 1e-5f);
  // Each column is an eigenvector: I a = m a.
  for (int k = 0; k < 3; ++k) {
    btVector3 axis = p.axes.getColumn(k);
    expect_near(tensor * axis, p.moments[k] * axis, 1e-5f, "eigenvector " + std::to_string(k));
  }
}

TEST(PrincipalInertia, KeepsADiagonalTensorAndAcceptsZero) {
  PrincipalInertia p = principal_inertia(btMatrix3x3(4, 0, 0, 0, 5, 0, 0, 0, 6));
  expect_near(p.moments, btVector3(4, 5, 6), 0, "moments");
  EXPECT_EQ(p.axes, btMatrix3x3::getIdentity());
  PrincipalInertia zero = principal_inertia(btMatrix3x3(0, 0, 0, 0, 0, 0, 0, 0, 0));
  expect_near(zero.moments, btVector3(0, 0, 0), 0, "zero");
}

TEST(Urdf, LoadsTheProjectTestRobot) {
  RobotDescription d = load_urdf(kTestUrdf);
  EXPECT_EQ(d.name, "test_arm");
  ASSERT_EQ(d.links.size(), 4u);
  ASSERT_EQ(d.joints.size(), 3u);
  EXPECT_DOUBLE_EQ(total_mass(d), 3.5);
  // Declaration order is kept; a child may be declared before its parent.
  EXPECT_EQ(d.joints[0].name, "shoulder");
  EXPECT_EQ(d.joints[0].kind, JointKind::kRevolute);
  expect_near(d.joints[0].axis, btVector3(0, 1, 0), 0, "normalised axis");
  EXPECT_FLOAT_EQ(d.joints[0].lower, -1.0f);
  EXPECT_FLOAT_EQ(d.joints[0].upper, 1.5f);
  EXPECT_FLOAT_EQ(d.joints[0].effort, 12.0f);
  EXPECT_FLOAT_EQ(d.joints[0].velocity, 7.0f);
  EXPECT_EQ(d.joints[1].kind, JointKind::kFixed);
  EXPECT_EQ(d.joints[0].source, kTestUrdf + ":7: <joint name=\"shoulder\">");
  EXPECT_EQ(root_link(d), "base");
  const RobotLink& foot = d.links[3];
  EXPECT_EQ(foot.name, "foot");
  EXPECT_EQ(foot.mass, 0.0f);  // no <inertial>: massless
  ASSERT_EQ(foot.shapes.size(), 1u);
  EXPECT_EQ(foot.shapes[0].kind, RobotShape::Kind::kBox);
  expect_near(foot.shapes[0].size, btVector3(0.05f, 0.05f, 0.01f), 0, "box size");
}

TEST(Urdf, MergesFixedJointsIntoTheirParents) {
  RobotModel model(load_urdf(kTestUrdf));
  ASSERT_EQ(model.links().size(), 2u);
  ASSERT_EQ(model.num_joints(), 1);
  EXPECT_EQ(model.links()[0].name, "base");
  EXPECT_EQ(model.links()[1].name, "arm");
  EXPECT_NEAR(model.total_mass(), 3.5, 1e-6);
  const RobotJoint& shoulder = model.joints()[0];
  EXPECT_EQ(shoulder.parent, "base");  // re-attached from the merged sensor link
  // sensor at (0.1, 0, 0.05) turned 90 deg about z; the shoulder sits 0.05 along sensor y.
  expect_near(shoulder.origin.getOrigin(), btVector3(0.05f, 0, 0.05f), 1e-6f, "shoulder origin");
  expect_near(shoulder.origin.getBasis() * shoulder.axis, btVector3(-1, 0, 0), 1e-6f,
              "axis in the base frame");
  // Base + sensor: mass 2.5, COM (0.028, 0, 0.01), inertia by the parallel-axis theorem.
  const RobotLink& base = model.links()[0];
  EXPECT_FLOAT_EQ(base.mass, 2.5f);
  expect_near(base.com, btVector3(0.028f, 0, 0.01f), 1e-6f, "merged COM");
  EXPECT_NEAR(base.inertia[0][0], 0.004f, 1e-7f);
  EXPECT_NEAR(base.inertia[1][1], 0.01124f, 1e-7f);
  EXPECT_NEAR(base.inertia[2][2], 0.01024f, 1e-7f);
  EXPECT_NEAR(base.inertia[0][2], -0.0018f, 1e-7f);
  EXPECT_NEAR(base.inertia[2][0], -0.0018f, 1e-7f);
  EXPECT_NEAR(base.inertia[0][1], 0.0f, 1e-9f);
  ASSERT_EQ(base.shapes.size(), 2u);  // the box and the sensor's sphere
  EXPECT_EQ(base.shapes[1].kind, RobotShape::Kind::kSphere);
  expect_near(base.shapes[1].origin.getOrigin(), btVector3(0.1f, 0, 0.05f), 1e-6f, "sphere");
  // The massless foot adds its box to the arm, 0.2 m down.
  const RobotLink& arm = model.links()[1];
  EXPECT_FLOAT_EQ(arm.mass, 1.0f);
  ASSERT_EQ(arm.shapes.size(), 2u);
  expect_near(arm.shapes[1].origin.getOrigin(), btVector3(0, 0, -0.2f), 1e-6f, "foot box");
}

TEST(Urdf, BodyFramesSitAtTheComOnPrincipalAxes) {
  RobotModel model(load_urdf(kTestUrdf));
  // The arm's tensor is diag(0.01, 0.02, 0.03) turned 30 deg about z.
  const PrincipalInertia& p = model.principal(1);
  const btTransform& frame = model.body_from_link(1);
  expect_near(frame.getOrigin(), btVector3(0, 0, -0.1f), 1e-6f, "body frame origin = COM");
  for (int k = 0; k < 3; ++k) {
    btVector3 axis = frame.getBasis().getColumn(k);
    btScalar m = p.moments[k];
    btVector3 expected = std::fabs(m - 0.01f) < 1e-6f   ? btVector3(0.8660254f, 0.5f, 0)
                         : std::fabs(m - 0.02f) < 1e-6f ? btVector3(-0.5f, 0.8660254f, 0)
                                                        : btVector3(0, 0, 1);
    ASSERT_TRUE(std::fabs(m - 0.01f) < 1e-6f || std::fabs(m - 0.02f) < 1e-6f ||
                std::fabs(m - 0.03f) < 1e-6f)
        << "moment " << m;
    EXPECT_NEAR(std::fabs(axis.dot(expected)), 1.0f, 1e-5f) << "principal axis " << k;
  }
  // Built into Bullet: the masses add up and the diagonal inertia is the principal one.
  BulletWorld world;
  btMultiBody* body = model.build(world, 1.0f);
  ASSERT_EQ(body->getNumLinks(), 1);
  btTransform base = model.body_from_link(0);  // base link frame at the world origin
  body->setBasePos(base.getOrigin());
  body->setWorldToBaseRot(base.getRotation().inverse());
  body->setJointPos(0, 0);
  EXPECT_NEAR(body->getBaseMass() + body->getLinkMass(0), 3.5f, 1e-6f);
  expect_near(body->getLinkInertia(0), p.moments, 1e-9f, "Bullet link inertia");
  // At q = 0 the arm's COM is at shoulder (0.05, 0, 0.05) + (0, 0, -0.1) (shoulder frame is
  // only turned about z), the base COM at (0.028, 0, 0.01).
  expect_near(body->localPosToWorld(0, btVector3(0, 0, 0)), btVector3(0.05f, 0, -0.05f), 1e-6f,
              "arm COM at q = 0");
  // A quarter turn about the shoulder axis (-x in the base frame) swings the COM offset
  // (0, 0, -0.1) to (0, -0.1, 0).
  body->setJointPos(0, btScalar(M_PI / 2));
  expect_near(body->localPosToWorld(0, btVector3(0, 0, 0)), btVector3(0.05f, -0.1f, 0.05f), 1e-6f,
              "arm COM at q = pi/2");
}

TEST(Urdf, MalformedInputNamesFileLineAndElement) {
  EXPECT_EQ(parse_error(robot_with_joint("<joint name=\"j1\" type=\"revolute\">"
                                         "<parent link=\"a\"/><child link=\"b\"/></joint>")),
            "t.urdf:4: <joint name=\"j1\">: missing <limit>");
  EXPECT_EQ(parse_error(robot_with_joint("<joint name=\"j1\" type=\"revolute\">\n"
                                         "<parent link=\"a\"/><child link=\"b\"/>\n"
                                         "<limit lower=\"-1\" upper=\"1\" velocity=\"3\"/>"
                                         "</joint>")),
            "t.urdf:6: <joint name=\"j1\"> <limit>: attribute 'effort' is missing");
  EXPECT_EQ(parse_error(robot_with_joint("<joint name=\"j1\" type=\"prismatic\">"
                                         "<parent link=\"a\"/><child link=\"b\"/></joint>")),
            "t.urdf:4: <joint name=\"j1\">: unsupported joint type 'prismatic' (supported: "
            "revolute, fixed)");
  EXPECT_EQ(parse_error(robot_with_joint("<joint name=\"j1\" type=\"fixed\">"
                                         "<parent link=\"nowhere\"/><child link=\"b\"/></joint>")),
            "t.urdf:4: <joint name=\"j1\">: parent link 'nowhere' is not defined");
  EXPECT_EQ(parse_error(robot_with_joint("<joint name=\"j1\" type=\"fixed\">"
                                         "<parent link=\"a\"/><child link=\"b\"/>"
                                         "<origin xyz=\"0 x 0\"/></joint>")),
            "t.urdf:4: <joint name=\"j1\"> <origin>: attribute xyz=\"0 x 0\" is not 3 numbers");
  EXPECT_EQ(parse_error(robot_with_joint("<joint name=\"j1\" type=\"revolute\">"
                                         "<parent link=\"a\"/><child link=\"b\"/>"
                                         "<axis xyz=\"0 0 0\"/><limit effort=\"1\" "
                                         "velocity=\"1\"/></joint>")),
            "t.urdf:4: <joint name=\"j1\"> <axis>: axis has zero length");
  EXPECT_EQ(parse_error(robot_with_joint("<joint name=\"j1\" type=\"revolute\">"
                                         "<parent link=\"a\"/><child link=\"b\"/>"
                                         "<limit lower=\"2\" upper=\"1\" effort=\"1\" "
                                         "velocity=\"1\"/></joint>")),
            "t.urdf:4: <joint name=\"j1\"> <limit>: lower limit 2.000000 > upper limit 1.000000");
  // b has no parent joint: two roots.
  EXPECT_EQ(parse_error(robot_with_joint("")),
            "t.urdf:3: <link name=\"b\">: link 'b' has no parent joint, but 'a' is already the "
            "root (a robot is one tree)");
  EXPECT_EQ(parse_error("<robot name=\"r\">\n<link name=\"a\">\n<collision><geometry>\n"
                        "<mesh filename=\"a.stl\"/></geometry></collision></link></robot>"),
            "t.urdf:4: <link name=\"a\"> <collision> <geometry> <mesh>: collision geometry "
            "<mesh> is not supported (use box, cylinder or sphere)");
  EXPECT_EQ(parse_error("<robot name=\"r\">\n<link name=\"a\">\n<inertial>\n"
                        "<mass value=\"1\"/></inertial></link></robot>"),
            "t.urdf:3: <link name=\"a\"> <inertial>: missing <inertia>");
  EXPECT_EQ(parse_error("<robot name=\"r\">\n<link name=\"a\">\n</robot>\n"),
            "t.urdf:2: malformed XML (XML_ERROR_MISMATCHED_ELEMENT)");
  EXPECT_EQ(parse_error("<model name=\"r\"/>"),
            "t.urdf:1: <model name=\"r\">: the root element must be <robot>");
  EXPECT_EQ(parse_error("<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"a\"/>\n</robot>"),
            "t.urdf:3: <link name=\"a\">: duplicate link name 'a' (first: t.urdf:2: <link "
            "name=\"a\">)");
}

TEST(Urdf, MissingFileIsAnErrorNamingIt) {
  try {
    load_urdf("/nonexistent/robot.urdf");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("cannot read /nonexistent/robot.urdf", 0), 0u)
        << e.what();
  }
}

TEST(RobotModel, MovingLinkWithoutMassIsRejected) {
  std::string xml = robot_with_joint(
      "<link name=\"c\"/>\n<joint name=\"j1\" type=\"fixed\"><parent link=\"a\"/>"
      "<child link=\"b\"/></joint>\n<joint name=\"j2\" type=\"revolute\"><parent link=\"b\"/>"
      "<child link=\"c\"/><limit effort=\"1\" velocity=\"1\"/></joint>");
  try {
    RobotModel model(parse_urdf(xml, "t.urdf"));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "t.urdf:4: <link name=\"c\">: link 'c' is moved by joint 'j2' but has no mass "
              "(give it an <inertial> with mass > 0)");
  }
}

// ---- the built-in Berkeley Humanoid ----

TEST(BerkeleyHumanoid, MassAndTreeMatchTheFacts) {
  RobotDescription d = berkeley_humanoid_description();
  EXPECT_EQ(d.links.size(), 15u);
  EXPECT_EQ(d.joints.size(), 14u);
  EXPECT_NEAR(total_mass(d), 16.056763, 1e-5);  // facts section 2, totals
  RobotModel model(d);
  ASSERT_EQ(model.num_joints(), 12);  // the two foot frames are merged away
  const char* order[] = {"LL_HR",  "LR_HR",  "LL_HAA", "LR_HAA", "LL_HFE", "LR_HFE",
                         "LL_KFE", "LR_KFE", "LL_FFE", "LR_FFE", "LL_FAA", "LR_FAA"};
  for (int j = 0; j < 12; ++j) EXPECT_EQ(model.joints()[j].name, order[j]);
  EXPECT_EQ(model.links()[0].name, "torso");
  EXPECT_EQ(model.joints()[0].parent, "torso");
  EXPECT_EQ(model.joints()[10].child, "ll_faa");
  EXPECT_NEAR(model.total_mass(), 16.056763, 1e-5);
}

// Joint positions and axes in the torso frame (facts 6a zero pose, 6b default pose).
struct JointPoint {
  const char* joint;
  btVector3 position, axis;
};

void check_kinematics(const float* q, const std::vector<JointPoint>& points, btScalar lowest,
                      const btVector3& com) {
  RobotModel model(berkeley_humanoid_description());
  BulletWorld world;
  btMultiBody* body = model.build(world, 1.0f);
  btTransform base = model.body_from_link(0);  // torso frame at the world origin
  body->setBasePos(base.getOrigin());
  body->setWorldToBaseRot(base.getRotation().inverse());
  for (int j = 0; j < 12; ++j) body->setJointPos(j, q[j]);
  btAlignedObjectArray<btQuaternion> sq;
  btAlignedObjectArray<btVector3> sm;
  body->forwardKinematics(sq, sm);
  body->updateCollisionObjectWorldTransforms(sq, sm);
  for (const JointPoint& p : points) {
    int j = model.find_joint(p.joint);
    ASSERT_GE(j, 0) << p.joint;
    // The joint sits at the child link frame's origin; in the Bullet link frame that is
    // body_from_link^-1 * 0.
    btVector3 origin_in_body = model.body_from_link(j + 1).inverse() * btVector3(0, 0, 0);
    expect_near(body->localPosToWorld(j, origin_in_body), p.position, 2e-4f,
                std::string(p.joint) + " position");
    expect_near(body->localDirToWorld(j, body->getLink(j).getAxisTop(0)), p.axis, 2e-4f,
                std::string(p.joint) + " axis");
  }
  EXPECT_NEAR(model.lowest_point(*body), lowest, 3e-4f);
  btVector3 sum = body->getBaseMass() * body->getBasePos();
  for (int j = 0; j < 12; ++j)
    sum += body->getLinkMass(j) * body->localPosToWorld(j, btVector3(0, 0, 0));
  expect_near(sum / btScalar(model.total_mass()), com, 2e-4f, "whole-body COM");
}

TEST(BerkeleyHumanoid, ZeroPoseKinematicsMatchTheFacts) {
  float zero[12] = {};
  check_kinematics(zero,
                   {{"LL_HR", {0, 0.07f, 0}, {0.7071f, 0, 0.7071f}},
                    {"LL_HAA", {-0.0348f, 0.07f, -0.0571f}, {-0.7071f, 0, 0.7071f}},
                    {"LL_HFE", {0.0112f, 0.0858f, -0.1031f}, {0, 1, 0}},
                    {"LL_KFE", {0.0112f, 0.16f, -0.3231f}, {0, 1, 0}},
                    {"LL_FFE", {0.0112f, 0.16f, -0.5031f}, {0, 1, 0}},
                    {"LL_FAA", {0.0287f, 0.16f, -0.5031f}, {1, 0, 0}},
                    {"LR_HAA", {-0.0348f, -0.07f, -0.0571f}, {-0.7071f, 0, 0.7071f}},
                    {"LR_FAA", {0.0287f, -0.16f, -0.5031f}, {1, 0, 0}}},
                   -0.5658f, btVector3(0.0071f, -0.0008f, -0.0881f));
}

TEST(BerkeleyHumanoid, DefaultPoseKinematicsMatchTheFacts) {
  // facts 7.3 in the model's joint order (LL, LR interleaved)
  float pose[12] = {-0.071f, 0.071f, 0.103f, -0.103f, -0.463f, -0.463f,
                    0.983f,  0.983f, -0.35f, -0.35f,  0.126f,  -0.126f};
  check_kinematics(pose,
                   {{"LL_HAA", {-0.0348f, 0.0689f, -0.0571f}, {-0.7053f, 0.0709f, 0.7053f}},
                    {"LL_KFE", {0.1068f, 0.1316f, -0.3098f}, {-0.0228f, 0.9922f, -0.1226f}},
                    {"LL_FAA", {0.0342f, 0.1105f, -0.4674f}, {0.9849f, 0.0013f, -0.1729f}},
                    {"LR_HFE", {0.0107f, -0.0799f, -0.1049f}, {0.0228f, 0.9922f, 0.1226f}},
                    {"LR_FAA", {0.0342f, -0.1105f, -0.4674f}, {0.9849f, -0.0013f, -0.1729f}}},
                   -0.5181f, btVector3(0.0181f, -0.0008f, -0.0845f));
}

TEST(BerkeleyHumanoid, OriginalUrdfGivesTheSameModel) {
  if (!std::ifstream(kBerkeleyUrdf).good())
    GTEST_SKIP() << kBerkeleyUrdf << " is absent (shared/reference is not on this machine)";
  RobotDescription urdf = load_urdf(kBerkeleyUrdf);
  RobotDescription builtin = berkeley_humanoid_description();
  EXPECT_NEAR(total_mass(urdf), total_mass(builtin), 0.01 * total_mass(builtin));
  ASSERT_EQ(urdf.links.size(), builtin.links.size());
  ASSERT_EQ(urdf.joints.size(), builtin.joints.size());
  RobotModel a(urdf), b(builtin);
  ASSERT_EQ(a.num_joints(), b.num_joints());
  for (int j = 0; j < a.num_joints(); ++j) {
    const RobotJoint &x = a.joints()[j], &y = b.joints()[j];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.parent, y.parent) << x.name;
    EXPECT_EQ(x.child, y.child) << x.name;
    EXPECT_EQ(x.kind, y.kind) << x.name;
    expect_near(x.axis, y.axis, 1e-6f, x.name + " axis");
    expect_near(x.origin.getOrigin(), y.origin.getOrigin(), 1e-6f, x.name + " origin");
    for (int r = 0; r < 3; ++r)
      expect_near(x.origin.getBasis()[r], y.origin.getBasis()[r], 1e-5f, x.name + " rotation");
    EXPECT_NEAR(x.lower, y.lower, 1e-4f) << x.name;
    EXPECT_NEAR(x.upper, y.upper, 1e-4f) << x.name;
    EXPECT_EQ(x.effort, y.effort) << x.name;
    EXPECT_EQ(x.velocity, y.velocity) << x.name;
  }
  for (size_t i = 0; i < a.links().size(); ++i) {
    const RobotLink &x = a.links()[i], &y = b.links()[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_NEAR(x.mass, y.mass, 1e-6f) << x.name;
    expect_near(x.com, y.com, 1e-6f, x.name + " COM");
    float scale = std::max({y.inertia[0][0], y.inertia[1][1], y.inertia[2][2]});
    for (int r = 0; r < 3; ++r)  // the built-in numbers have 5 significant digits
      expect_near(x.inertia[r], y.inertia[r], 1e-4f * scale, x.name + " inertia");
    ASSERT_EQ(x.shapes.size(), y.shapes.size()) << x.name;
    for (size_t s = 0; s < x.shapes.size(); ++s) {
      EXPECT_EQ(x.shapes[s].kind, y.shapes[s].kind) << x.name;
      expect_near(x.shapes[s].size, y.shapes[s].size, 1e-6f, x.name + " shape size");
      expect_near(x.shapes[s].origin.getOrigin(), y.shapes[s].origin.getOrigin(), 1e-6f,
                  x.name + " shape origin");
      for (int r = 0; r < 3; ++r)
        expect_near(x.shapes[s].origin.getBasis()[r], y.shapes[s].origin.getBasis()[r], 1e-5f,
                    x.name + " shape rotation");
    }
  }
}

}  // namespace
}  // namespace curricullm
