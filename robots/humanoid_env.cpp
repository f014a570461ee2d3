#include "robots/humanoid_env.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>

#include "robots/bullet_world.h"
#include "robots/humanoid_model.h"
#include "robots/humanoid_spec.h"

namespace curricullm {

const std::array<const char*, kHumanoidJoints> kHumanoidJointNames = {
    "LL_HR",  "LR_HR",  "LL_HAA", "LR_HAA", "LL_HFE", "LR_HFE",
    "LL_KFE", "LR_KFE", "LL_FFE", "LR_FFE", "LL_FAA", "LR_FAA"};
// facts 7.3
const std::array<float, kHumanoidJoints> kHumanoidDefaultPose = {-0.071f, 0.071f,  0.103f, -0.103f,
                                                                 -0.463f, -0.463f, 0.983f, 0.983f,
                                                                 -0.35f,  -0.35f,  0.126f, -0.126f};

namespace {

constexpr float kDt = kHumanoidPhysicsDt;
constexpr float kStepDt = kDt * kHumanoidDecimation;
constexpr float kPi = static_cast<float>(M_PI);
constexpr float kActionScale = 0.5f;
constexpr float kContactForce = 1.0f;  // N: "in contact" for every contact test
constexpr float kFriction = 1.0f;      // ground and robot (Bullet multiplies them)
constexpr float kSoftLimitFactor = 0.95f;
constexpr float kYawRateLimit = 0.5f;              // rad/s, the command's wz range (kCurriculum)
constexpr float kVelocityTaskYawRateLimit = 1.0f;  // rad/s, facts 7.8b
constexpr int kVelocityTaskResampleSteps = 500;    // 10 s, facts 7.8b
constexpr float kHeadingGain = 0.5f;               // heading_control_stiffness
constexpr float kActivationVelocity = 0.1f;        // rad/s, of the static friction's tanh
constexpr float kSplitFraction = 0.8f;  // of the effort: beyond, motor and rotor rows are separate

// Safety-term weights (facts 7.8).
constexpr float kWeightActionRate = -0.01f;
constexpr float kWeightFeetAirTime = 0.5f;
constexpr float kWeightFeetSlide = -0.25f;
constexpr float kWeightUndesiredContacts = -1.0f;
constexpr float kWeightJointPosLimits = -1.0f;
constexpr float kAirTimeMin = 0.2f, kAirTimeMax = 0.5f;  // s
constexpr float kAirTimeCommandMin = 0.1f;               // m/s

// Termination thresholds (facts 7.6).
constexpr int kVelocityTrackingAfter = 150;
constexpr float kVelocityTrackingSlack = 0.5f;  // m per s of episode
constexpr int kHeadingTrackingAfter = 250;
constexpr float kHeadingTolerance = kPi / 4;

// Fixed numbers of the env (everything else has a per-joint index into these).
constexpr float kFailureSteps = 100;  // episodes shorter than 2 s count as failures
constexpr float kPushMin = 10, kPushMax = 15, kPushSpeed = 0.5f;
constexpr float kSuccessSpeedError = 0.5f;  // m/s: a step "succeeds" when it tracks this well

float wrap_angle(float a) {
  return std::remainder(a, 2 * kPi);
}

enum : uint8_t {
  kCauseTorsoContact = kFirstEnvCause,
  kCauseVelocityTracking,
  kCauseHeadingTracking,
  kCauseNonfinite,
};

bool finite(const btVector3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

}  // namespace

HumanoidConfig::HumanoidConfig() {
  // facts 7.2, per joint group; joint order pairs left and right
  const HumanoidActuator hip{10, 1.5f, 20, 5.589e-3f, 0.3f, 0.02f};  // HR, HAA
  const HumanoidActuator hfe{15, 1.5f, 30, 7.614e-3f, 0.3f, 0.02f};
  const HumanoidActuator kfe{15, 1.5f, 30, 1.215e-2f, 0.8f, 0.02f};
  const HumanoidActuator ffe{1, 0.1f, 20, 5.589e-3f, 1.0f, 0.02f};
  const HumanoidActuator faa{1, 0.1f, 5, 4.941e-4f, 0.1f, 0.005f};
  actuators = {hip, hip, hip, hip, hfe, hfe, kfe, kfe, ffe, ffe, faa, faa};
}

std::shared_ptr<const RobotModel> builtin_humanoid_model() {
  static std::once_flag once;
  static std::shared_ptr<const RobotModel> model;
  std::call_once(once,
                 [] { model = std::make_shared<RobotModel>(berkeley_humanoid_description()); });
  return model;
}

HumanoidEnv::HumanoidEnv(int num_envs, std::shared_ptr<const RobotModel> model,
                         HumanoidConfig config)
    : model_(model ? std::move(model) : builtin_humanoid_model()), config_(config) {
  if (num_envs <= 0)
    throw std::invalid_argument("humanoid-velocity: num_envs must be >= 1 (got " +
                                std::to_string(num_envs) + ")");
  std::string missing;
  for (int k = 0; k < kHumanoidJoints; ++k) {
    int j = model_->find_joint(kHumanoidJointNames[k]);
    if (j < 0) missing += std::string(missing.empty() ? "" : ", ") + kHumanoidJointNames[k];
    joint_link_[k] = j;
  }
  for (int k = 0; k < kHumanoidJoints; ++k)
    if (!(config_.actuators[k].kp > 0) || !(config_.actuators[k].effort > 0))
      throw std::invalid_argument(std::string("humanoid-velocity: joint ") +
                                  kHumanoidJointNames[k] + " needs kp > 0 and effort > 0");
  if (config_.solver_iterations < 1)
    throw std::invalid_argument("humanoid-velocity: solver_iterations must be >= 1");
  if (!missing.empty())
    throw std::invalid_argument("humanoid-velocity: robot '" + model_->name() +
                                "' lacks the joint(s) " + missing);
  if (model_->num_joints() != kHumanoidJoints)
    throw std::invalid_argument("humanoid-velocity: robot '" + model_->name() + "' has " +
                                std::to_string(model_->num_joints()) +
                                " movable joints; the env actuates exactly the 12 named ones");
  auto child_link = [this](const char* joint) { return model_->find_joint(joint); };
  foot_link_[0] = child_link("LL_FAA");
  foot_link_[1] = child_link("LR_FAA");
  for (const char* j : {"LL_HAA", "LR_HAA", "LL_HFE", "LR_HFE"})
    undesired_links_.push_back(child_link(j));
  for (int k = 0; k < kHumanoidJoints; ++k) {
    const RobotJoint& joint = model_->joints()[joint_link_[k]];
    float mid = 0.5f * (joint.lower + joint.upper), half = 0.5f * (joint.upper - joint.lower);
    soft_lower_[k] = mid - kSoftLimitFactor * half;
    soft_upper_[k] = mid + kSoftLimitFactor * half;
  }
  envs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) {
    auto e = std::make_unique<Instance>();
    e->world.add_static(&shared_floor_shape(), btTransform::getIdentity(), kFriction);
    e->world.world().getSolverInfo().m_numIterations = config_.solver_iterations;
    e->body = model_->build(e->world, kFriction);
    for (int k = 0; k < kHumanoidJoints; ++k) {
      const RobotJoint& joint = model_->joints()[joint_link_[k]];
      e->world.add_constraint(make_joint_limit(e->body, joint_link_[k], joint.lower, joint.upper));
    }
    for (int k = 0; k < kHumanoidJoints; ++k) {
      e->motors[k] = new SwitchableDrive(e->body, joint_link_[k]);
      e->rotors[k] = new SwitchableDrive(e->body, joint_link_[k]);
      e->world.add_constraint(e->motors[k]);
      e->world.add_constraint(e->rotors[k]);
    }
    envs_.push_back(std::move(e));
  }
}

HumanoidEnv::~HumanoidEnv() = default;

const EnvSpec& HumanoidEnv::spec() const {
  return humanoid_velocity_spec();
}

void HumanoidEnv::sync_transforms(Instance& e) {
  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;
  e.body->forwardKinematics(scratch_q, scratch_m);
  e.body->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
}

void HumanoidEnv::place_base(int env, const btQuaternion& orientation, const btVector3& position) {
  Instance& e = *envs_[env];
  const btTransform& body_in_link = model_->body_from_link(0);
  btTransform torso(orientation, position);
  btTransform base = torso * body_in_link;
  e.body->setBasePos(base.getOrigin());
  e.body->setWorldToBaseRot(base.getRotation().inverse());
  e.body->setBaseVel(btVector3(0, 0, 0));
  e.body->setBaseOmega(btVector3(0, 0, 0));
  for (int j = 0; j < e.body->getNumLinks(); ++j) e.body->setJointVel(j, 0);
  sync_transforms(e);
  e.world.clear_contacts();
  read_state(e);
}

void HumanoidEnv::reset(int env, Rng& rng, const GoalRanges& goals) {
  Instance& e = *envs_[env];
  const float noise = 0.5f * config_.reset_noise;  // facts 7.7: every width is 0.5
  for (int k = 0; k < kHumanoidJoints; ++k) {
    float scale = rng.uniform(1 - noise, 1 + noise);
    float q = std::clamp(kHumanoidDefaultPose[k] * scale, soft_lower_[k], soft_upper_[k]);
    e.body->setJointPos(joint_link_[k], q);
    e.body->setJointVel(joint_link_[k], 0);
  }
  float yaw = rng.uniform(-kPi, kPi);
  float x = rng.uniform(-noise, noise), y = rng.uniform(-noise, noise);
  btQuaternion orientation(btVector3(0, 0, 1), yaw);
  place_base(env, orientation, btVector3(x, y, 0));
  btScalar lift = -model_->lowest_point(*e.body);  // soles exactly on the ground
  place_base(env, orientation, btVector3(x, y, lift));
  btVector3 v(rng.uniform(-noise, noise), rng.uniform(-noise, noise), rng.uniform(-noise, noise));
  btVector3 w(rng.uniform(-noise, noise), rng.uniform(-noise, noise), rng.uniform(-noise, noise));
  e.body->setBaseVel(v);
  e.body->setBaseOmega(w);
  e.body->clearForcesAndTorques();
  for (int k = 0; k < 3; ++k) e.command[k] = 0;
  e.command[0] = rng.uniform(goals.lo[0], goals.hi[0]);
  e.command[1] = rng.uniform(goals.lo[1], goals.hi[1]);
  e.heading_target = rng.uniform(goals.lo[2], goals.hi[2]);
  e.action.fill(0);
  e.previous_action.fill(0);
  for (int f = 0; f < 2; ++f) e.air_time[f] = e.last_air_time[f] = 0, e.touchdown[f] = false;
  e.push_timer = rng.uniform(kPushMin, kPushMax);
  e.steps = 0;
  e.cause = kCauseRunning;
  e.bonus = 0;
  e.safety = HumanoidSafetyTerms{};
  e.tracking_error_sum = 0;
  read_state(e);
  e.state.torque.fill(0);
  e.state.qdd.fill(0);
  e.start = e.state.position;
  update_command(e);
}

void HumanoidEnv::read_state(Instance& e) {
  HumanoidState& s = e.state;
  btMultiBody& b = *e.body;
  btMatrix3x3 base_rotation(b.getWorldToBaseRot().inverse());
  const btTransform& body_in_link = model_->body_from_link(0);
  s.rotation = base_rotation * body_in_link.getBasis().transpose();
  s.position = b.getBasePos() - s.rotation * body_in_link.getOrigin();
  btMatrix3x3 to_body = s.rotation.transpose();
  s.lin_vel_body = to_body * b.getBaseVel();
  s.ang_vel_body = to_body * b.getBaseOmega();
  s.projected_gravity = to_body * btVector3(0, 0, -1);
  s.heading = std::atan2(s.rotation[1][0], s.rotation[0][0]);
  s.finite = finite(s.position) && finite(s.lin_vel_body) && finite(s.ang_vel_body);
  for (int k = 0; k < kHumanoidJoints; ++k) {
    s.q[k] = b.getJointPos(joint_link_[k]);
    s.qd[k] = b.getJointVel(joint_link_[k]);
    s.finite = s.finite && std::isfinite(s.q[k]) && std::isfinite(s.qd[k]);
  }
}

void HumanoidEnv::update_command(Instance& e) {
  float error = wrap_angle(e.heading_target - e.state.heading);
  const float limit =
      config_.task == HumanoidTask::kVelocity ? kVelocityTaskYawRateLimit : kYawRateLimit;
  e.command[2] = std::clamp(kHeadingGain * error, -limit, limit);
}

void HumanoidEnv::step(int env, const float* action, Rng& rng, const GoalRanges& goals) {
  Instance& e = *envs_[env];
  btMultiBody& b = *e.body;
  // The velocity task's new command takes effect with this step, so the reward of the step
  // before still scored the command its state was reached under.
  if (config_.task == HumanoidTask::kVelocity && e.steps > 0 &&
      e.steps % kVelocityTaskResampleSteps == 0) {
    e.command[0] = rng.uniform(goals.lo[0], goals.hi[0]);
    e.command[1] = rng.uniform(goals.lo[1], goals.hi[1]);
    e.heading_target = rng.uniform(goals.lo[2], goals.hi[2]);
    update_command(e);
  }
  e.previous_action = e.action;
  std::array<float, kHumanoidJoints> target;
  for (int k = 0; k < kHumanoidJoints; ++k) {
    e.action[k] = action[k];
    target[k] = kHumanoidDefaultPose[k] + kActionScale * action[k];
  }
  const int links = b.getNumLinks() + 1;  // index 0: torso, 1 + l: Bullet link l
  float force[16], step_max[16];
  std::fill(step_max, step_max + links, 0.0f);
  std::array<float, kHumanoidJoints> qd_before{};
  std::array<btScalar, kHumanoidJoints> friction0{}, friction1{}, velocity_before{};
  std::array<bool, kHumanoidJoints> split{};
  e.touchdown[0] = e.touchdown[1] = false;
  for (int sub = 0; sub < kHumanoidDecimation; ++sub) {
    for (int k = 0; k < kHumanoidJoints; ++k) {
      const HumanoidActuator& a = config_.actuators[k];
      btScalar q = b.getJointPos(joint_link_[k]), v = b.getJointVel(joint_link_[k]);
      velocity_before[k] = v;
      // Motor: tau_m(v') = kp (q* - q - dt v') - kd v' = tau0 - gain v', bounded by +-effort.
      btScalar gain = a.kp * kDt + a.kd, tau0 = a.kp * (target[k] - q);
      // Rotor + friction: A (v - v') / dt - (f0 + f1 v'), the friction fs tanh(v/va) + fd v at
      // the substep's start (Isaac Lab's) or linearised there (HumanoidConfig::friction).
      btScalar th = std::tanh(v / kActivationVelocity);
      // (Kept in this shape: an if/else form rounds differently under FMA contraction, and the
      // 2026-12-25 2-hour run was measured with this one, bit for bit.)
      btScalar f1 = 0, f0 = a.friction_static * th + a.friction_dynamic * v;
      if (config_.friction == JointFriction::kImplicit) {
        f1 = a.friction_dynamic + a.friction_static * (1 - th * th) / kActivationVelocity;
        f0 = a.friction_static * th - (f1 - a.friction_dynamic) * v;
      }
      friction0[k] = f0, friction1[k] = f1;
      btScalar inertia = a.armature + kDt * f1;
      // Far from the effort bound (judged at v' = v) the two rows add up to one linear row; it
      // is the same solution with half the rows. Near the bound both rows are solved.
      split[k] = std::fabs(tau0 - gain * v) > kSplitFraction * a.effort || inertia <= 0;
      if (split[k]) {
        e.motors[k]->set(tau0 / gain, 1 / (kDt * gain), a.effort * kDt);
        e.rotors[k]->set_enabled(inertia > 0);
        if (inertia > 0)
          e.rotors[k]->set((a.armature * v - kDt * f0) / inertia, 1 / inertia, BT_LARGE_FLOAT);
      } else {
        btScalar total = inertia + kDt * gain;
        e.motors[k]->set((a.armature * v + kDt * (tau0 - f0)) / total, 1 / total, BT_LARGE_FLOAT);
        e.rotors[k]->set_enabled(false);
      }
    }
    if (sub == kHumanoidDecimation - 1)
      for (int k = 0; k < kHumanoidJoints; ++k) qd_before[k] = b.getJointVel(joint_link_[k]);
    e.world.step(kDt);
    // Contact forces of this substep, per link, from the solver's normal impulses.
    std::fill(force, force + links, 0.0f);
    btDispatcher* dispatcher = e.world.world().getDispatcher();
    for (int m = 0; m < dispatcher->getNumManifolds(); ++m) {
      const btPersistentManifold* manifold = dispatcher->getManifoldByIndexInternal(m);
      if (manifold->getNumContacts() == 0) continue;
      const btMultiBodyLinkCollider* c = btMultiBodyLinkCollider::upcast(manifold->getBody0());
      if (!c) c = btMultiBodyLinkCollider::upcast(manifold->getBody1());
      if (!c) continue;
      btScalar impulse = 0;
      for (int p = 0; p < manifold->getNumContacts(); ++p)
        impulse += manifold->getContactPoint(p).getAppliedImpulse();
      force[c->m_link + 1] += impulse / kDt;
    }
    for (int l = 0; l < links; ++l) step_max[l] = std::max(step_max[l], force[l]);
    for (int f = 0; f < 2; ++f) {
      bool contact = force[foot_link_[f] + 1] > kContactForce;
      if (contact && e.air_time[f] > 0) e.last_air_time[f] = e.air_time[f], e.touchdown[f] = true;
      e.air_time[f] = contact ? 0 : e.air_time[f] + kDt;
      e.state.foot_contact[f] = contact;
    }
  }
  read_state(e);
  HumanoidState& s = e.state;
  for (int k = 0; k < kHumanoidJoints; ++k) {
    s.qdd[k] = (s.qd[k] - qd_before[k]) / kDt;
    // What the actuator outputs (Isaac Lab's applied effort): the clipped PD minus friction;
    // the one-row form's impulse also holds the rotor's share A (v - v').
    const HumanoidActuator& a = config_.actuators[k];
    s.torque[k] =
        split[k]
            ? e.motors[k]->applied_torque(kDt) - (friction0[k] + friction1[k] * s.qd[k])
            : e.motors[k]->applied_torque(kDt) + a.armature * (s.qd[k] - velocity_before[k]) / kDt;
  }
  s.torso_contact = step_max[0] > kContactForce;
  s.undesired_contacts = 0;
  for (int l : undesired_links_) s.undesired_contacts += step_max[l + 1] > kContactForce;
  e.steps += 1;
  update_command(e);
  float ex = e.command[0] - s.lin_vel_body.x(), ey = e.command[1] - s.lin_vel_body.y();
  e.tracking_error_sum += std::sqrt(ex * ex + ey * ey);
  check_terminations(e);
  // Feet velocities for the slide term: link COM velocities (link frames) rotated to world.
  btVector3 omega[16], vel[16];
  b.compTreeLinkVelocities(omega, vel);
  float slide = 0;
  for (int f = 0; f < 2; ++f) {
    if (step_max[foot_link_[f] + 1] <= kContactForce) continue;
    const btMultiBodyLinkCollider* c = b.getLink(foot_link_[f]).m_collider;
    btVector3 v = c->getWorldTransform().getBasis() * vel[foot_link_[f] + 1];
    slide += std::sqrt(v.x() * v.x() + v.y() * v.y());
  }
  compute_safety(e, slide);
  // Interval push: added after this step's state, felt from the next step on.
  e.push_timer -= kStepDt;
  if (config_.pushes && e.push_timer <= 0) {
    btVector3 v = b.getBaseVel();
    b.setBaseVel(v + btVector3(rng.uniform(-kPushSpeed, kPushSpeed),
                               rng.uniform(-kPushSpeed, kPushSpeed), 0));
    e.push_timer = rng.uniform(kPushMin, kPushMax);
  }
}

void HumanoidEnv::check_terminations(Instance& e) {
  const HumanoidState& s = e.state;
  e.cause = kCauseRunning;
  if (!s.finite) {
    e.cause = kCauseNonfinite;
  } else if (s.torso_contact) {
    e.cause = kCauseTorsoContact;
  } else if (config_.task == HumanoidTask::kVelocity) {
    return;  // timeout (BatchEnv) and torso contact only
  } else if (e.steps > kVelocityTrackingAfter) {
    float t = e.steps * kStepDt;
    float dx = s.position.x() - e.start.x(), dy = s.position.y() - e.start.y();
    float travelled = std::sqrt(dx * dx + dy * dy);
    float commanded = std::sqrt(e.command[0] * e.command[0] + e.command[1] * e.command[1]) * t;
    if (std::fabs(travelled - commanded) > kVelocityTrackingSlack * t)
      e.cause = kCauseVelocityTracking;
  }
  if (e.cause == kCauseRunning && e.steps > kHeadingTrackingAfter &&
      std::fabs(wrap_angle(e.heading_target - s.heading)) > kHeadingTolerance)
    e.cause = kCauseHeadingTracking;
}

void HumanoidEnv::compute_safety(Instance& e, float feet_slide) {
  const HumanoidState& s = e.state;
  HumanoidSafetyTerms& t = e.safety;
  t = HumanoidSafetyTerms{};
  for (int k = 0; k < kHumanoidJoints; ++k) {
    float d = e.action[k] - e.previous_action[k];
    t.action_rate += d * d;
    t.joint_pos_limits +=
        std::max(soft_lower_[k] - s.q[k], 0.0f) + std::max(s.q[k] - soft_upper_[k], 0.0f);
  }
  float command_speed = std::sqrt(e.command[0] * e.command[0] + e.command[1] * e.command[1]);
  if (command_speed > kAirTimeCommandMin)
    for (int f = 0; f < 2; ++f)
      if (e.touchdown[f])
        t.feet_air_time += std::min(e.last_air_time[f] - kAirTimeMin, kAirTimeMax - kAirTimeMin);
  t.feet_slide = feet_slide;
  t.undesired_contacts = static_cast<float>(s.undesired_contacts);
  float bonus =
      kWeightActionRate * t.action_rate + kWeightFeetAirTime * t.feet_air_time +
      kWeightFeetSlide * t.feet_slide + kWeightUndesiredContacts * t.undesired_contacts +
      (config_.task == HumanoidTask::kVelocity ? 0.0f : kWeightJointPosLimits) * t.joint_pos_limits;
  e.bonus = std::isfinite(bonus) ? bonus : 0.0f;
}

void HumanoidEnv::write_state(int env, StateRow& row) {
  const Instance& e = *envs_[env];
  const HumanoidState& s = e.state;
  row.set(kHumanoidCommand, e.command);
  for (int k = 0; k < 3; ++k) {
    row.set(kHumanoidBaseLinVel, k, s.lin_vel_body[k]);
    row.set(kHumanoidBaseAngVel, k, s.ang_vel_body[k]);
  }
  const btVector3& g = s.projected_gravity;
  row.set(kHumanoidNonflatBaseOrientation, 5 * (g.x() * g.x() + g.y() * g.y()));
  row.set(kHumanoidBaseHeightDiff, s.position.z() - kHumanoidDefaultHeight);
  row.set(kHumanoidTorques, s.torque.data());
  for (int k = 0; k < 6; ++k)
    row.set(kHumanoidHipPosDeviation, k, s.q[k] - kHumanoidDefaultPose[k]);
  for (int k = 0; k < 2; ++k)
    row.set(kHumanoidKneePosDeviation, k, s.q[6 + k] - kHumanoidDefaultPose[6 + k]);
  row.set(kHumanoidJointVel, s.qd.data());
  row.set(kHumanoidJointAcc, s.qdd.data());
  row.set(kHumanoidIsAlive, e.cause == kCauseRunning ? 1.0f : 0.0f);
}

void HumanoidEnv::write_obs(int env, float* obs) {
  const Instance& e = *envs_[env];
  const HumanoidState& s = e.state;
  ObsRow row(spec().obs, obs);
  for (int k = 0; k < 3; ++k) row.set(kHumanoidObsBaseAngVel, k, s.ang_vel_body[k]);
  for (int k = 0; k < 3; ++k) row.set(kHumanoidObsProjectedGravity, k, s.projected_gravity[k]);
  for (int k = 0; k < 3; ++k) row.set(kHumanoidObsVelocityCommands, k, e.command[k]);
  for (int k = 0; k < kHumanoidJoints; ++k)
    row.set(kHumanoidObsJointPos, k, s.q[k] - kHumanoidDefaultPose[k]);
  for (int k = 0; k < kHumanoidJoints; ++k) row.set(kHumanoidObsJointVel, k, s.qd[k]);
  for (int k = 0; k < kHumanoidJoints; ++k) row.set(kHumanoidObsActions, k, e.action[k]);
  if (!s.finite) row.zero_nonfinite();  // the env terminates this step anyway
}

EnvStatus HumanoidEnv::status(int env) {
  const Instance& e = *envs_[env];
  EnvStatus st;
  st.cause = e.cause;
  float ex = e.command[0] - e.state.lin_vel_body.x(), ey = e.command[1] - e.state.lin_vel_body.y();
  st.success = e.cause == kCauseRunning && std::sqrt(ex * ex + ey * ey) < kSuccessSpeedError;
  st.reward_bonus = e.bonus;
  return st;
}

void HumanoidEnv::episode_metrics(int env, float* out) {
  const Instance& e = *envs_[env];
  out[kTrackingErrorMetric] = static_cast<float>(e.tracking_error_sum / std::max(e.steps, 1));
  out[kFailureMetric] = e.steps < kFailureSteps ? 1.0f : 0.0f;
}

}  // namespace curricullm
