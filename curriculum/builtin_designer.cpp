#include "curriculum/builtin_designer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

#include "core/rng.h"
#include "curriculum/prompts.h"
#include "curriculum/text_util.h"

namespace curricullm {

namespace {

// ---------------------------------------------------------------------------------------------
// Recognising variables
// ---------------------------------------------------------------------------------------------

const Variable* find_var(const Schema& schema, const char* name, int min_width = 1) {
  int i = schema.find(name);
  if (i < 0 || schema.variables()[i].width < min_width) return nullptr;
  return &schema.variables()[i];
}

// A goal dimension the designer can track: command[i] against a measured component.
struct TrackedGoal {
  int dim = 0;           // index in goal_space (= command component)
  std::string name;      // goal name, e.g. lin_vel_x
  std::string measured;  // "s.base_lin_vel[0]"
  std::string variable;  // "base_lin_vel"
  int component = 0;
};

int axis_index(char c) {
  return c == 'x' ? 0 : (c == 'y' ? 1 : (c == 'z' ? 2 : -1));
}

std::vector<TrackedGoal> tracked_goals(const EnvSpec& spec) {
  std::vector<TrackedGoal> out;
  const Variable* command = find_var(spec.schema, "command");
  if (!command || command->width < static_cast<int>(spec.goal_space.size())) return out;
  for (size_t g = 0; g < spec.goal_space.size(); ++g) {
    const std::string& n = spec.goal_space[g].name;
    std::string var;
    int comp = -1;
    if (n.size() == 9 && n.rfind("lin_vel_", 0) == 0) {
      var = "base_lin_vel", comp = axis_index(n[8]);
    } else if (n.size() == 9 && n.rfind("ang_vel_", 0) == 0) {
      var = "base_ang_vel", comp = axis_index(n[8]);
    } else if (n == "yaw_rate" || n == "heading") {
      var = "base_ang_vel", comp = 2;  // the command holds a yaw rate (heading -> yaw rate)
    }
    if (comp < 0 || !find_var(spec.schema, var.c_str(), comp + 1)) continue;
    out.push_back(
        {static_cast<int>(g), n, "s." + var + "[" + std::to_string(comp) + "]", var, comp});
  }
  return out;
}

bool tracks(const std::vector<TrackedGoal>& goals, const std::string& var, int comp) {
  for (const TrackedGoal& t : goals)
    if (t.variable == var && t.component == comp) return true;
  return false;
}

// Phrases for descriptions, from the variables present.
std::vector<std::string> stability_phrases(const EnvSpec& spec) {
  const Schema& s = spec.schema;
  std::vector<std::string> out;
  if (find_var(s, "is_alive")) out.push_back("keep is_alive at 1");
  if (find_var(s, "projected_gravity", 3))
    out.push_back("keep the body level (projected_gravity[0] and projected_gravity[1] near 0)");
  else if (find_var(s, "nonflat_base_orientation"))
    out.push_back("keep nonflat_base_orientation near 0");
  if (find_var(s, "base_height_diff")) out.push_back("keep base_height_diff near 0");
  if (find_var(s, "torques", 2)) out.push_back("use small torques");
  if (out.empty()) out.push_back("stay healthy");
  return out;
}

std::string ranges_phrase(const EnvSpec& spec, const GoalRanges& r) {
  std::vector<std::string> parts;
  for (size_t g = 0; g < spec.goal_space.size(); ++g)
    parts.push_back(spec.goal_space[g].name + " in [" + format_number(r.lo[g]) + ", " +
                    format_number(r.hi[g]) + "]");
  return join(parts, ", ");
}

std::string tracking_phrase(const EnvSpec& spec) {
  std::vector<TrackedGoal> goals = tracked_goals(spec);
  std::vector<std::string> parts;
  for (const TrackedGoal& t : goals)
    parts.push_back(t.measured.substr(2) + " follow command[" + std::to_string(t.dim) + "] (" +
                    t.name + ")");
  if (!parts.empty()) return "make " + join(parts, ", ");
  if (spec.goal.dim > 0 && spec.goal.achieved_variable >= 0 && spec.goal.desired_variable >= 0)
    return "bring " + spec.schema.variables()[spec.goal.achieved_variable].name + " close to " +
           spec.schema.variables()[spec.goal.desired_variable].name;
  return "follow the command";
}

float round_to(double v, double step) {
  return static_cast<float>(std::round(v / step) * step);
}

std::string var_name(const EnvSpec& spec, int index) {
  return spec.schema.variables()[index].name;
}

int goal_dimension(const EnvSpec& spec, const std::string& name) {
  for (size_t g = 0; g < spec.goal_space.size(); ++g)
    if (spec.goal_space[g].name == name) return static_cast<int>(g);
  return -1;
}

// The last `max_tasks` stages (the original task stays last).
std::vector<BuiltinStage> keep_last(std::vector<BuiltinStage> plan, int max_tasks) {
  if (static_cast<int>(plan.size()) > max_tasks) plan.erase(plan.begin(), plan.end() - max_tasks);
  return plan;
}

std::vector<BuiltinStage> manipulation_plan(const EnvSpec& spec, int max_tasks) {
  const std::string ee = "end_effector_position", obj = var_name(spec, spec.goal.achieved_variable),
                    goal = var_name(spec, spec.goal.desired_variable);
  const GoalRanges target = spec.target_ranges();
  std::vector<BuiltinStage> plan(3);
  plan[0].task = {"Reach the object",
                  "Move the gripper to the object, to the side away from the goal: make the "
                  "distance between " +
                      ee + " and the point 5 cm behind " + obj + " on the line from " + goal +
                      " through it small, until the gripper is "
                      "there.",
                  "Nothing can be moved before the gripper is at the object, and only a gripper "
                  "behind the object pushes it toward the goal; reaching is the easiest skill to "
                  "learn from scratch and the base of the next tasks.",
                  false};
  plan[0].kind = StageKind::kReachObject;
  plan[1].task = {"Move the object toward the goal",
                  "Keep the gripper at the object and move " + obj + " toward " + goal +
                      ": make the distance between " + obj + " and " + goal +
                      " small (a dense term), with a bonus when it is within " +
                      format_number(spec.goal.success_distance) + " m.",
                  "A dense distance term turns the sparse original task into steady progress "
                  "from a policy that already reaches the object; the reaching term stays so it "
                  "is not forgotten.",
                  false};
  plan[1].kind = StageKind::kMoveObject;
  plan[2].task = {"Original task", spec.target_task,
                  "The original task: the object at the goal, from a policy that already "
                  "reaches the object and moves it toward goals.",
                  true};
  plan[2].kind = StageKind::kTarget;
  for (BuiltinStage& s : plan) s.goals = target;
  return keep_last(plan, max_tasks);
}

std::vector<BuiltinStage> goal_reaching_plan(const EnvSpec& spec, int max_tasks) {
  const int g = goal_dimension(spec, "goal_dist_threshold");
  const GoalDimension& d = spec.goal_space[g];
  const GoalRanges target = spec.target_ranges();
  const double lo = d.outer_lo, full = d.target_hi;
  std::vector<BuiltinStage> plan(4);
  const double highs[] = {lo, lo + 0.25 * (full - lo), lo + 0.5 * (full - lo), full};
  // Offered values only (the paper protocol's 5, 8, no limit): the nearest, as [v, v].
  auto nearest_choice = [&](double x) {
    float best = d.choices.front();
    for (float c : d.choices)
      if (std::fabs(c - x) < std::fabs(best - x)) best = c;
    return best;
  };
  for (int i = 0; i < 4; ++i) {
    plan[i].goals = target;
    plan[i].goals.lo[g] = i < 3 ? static_cast<float>(lo) : d.target_lo;
    plan[i].goals.hi[g] = i < 3 ? round_to(highs[i], 0.5) : d.target_hi;
    if (!d.choices.empty() && i < 3)
      plan[i].goals.lo[g] = plan[i].goals.hi[g] = nearest_choice(highs[i]);
    plan[i].fraction = (highs[i] - lo) / std::max(1e-9, full - lo);
  }
  const std::string range = "goal_dist_threshold in [";
  auto ranges = [&](int i) {
    return " Goal ranges: " + range + format_number(plan[i].goals.lo[g]) + ", " +
           format_number(plan[i].goals.hi[g]) + "].";
  };
  plan[0].task = {"Move and explore",
                  "Walk while staying upright (torso_orientation[1] and torso_orientation[2] near "
                  "0), with goals close to the start: make goal_distance smaller." +
                      ranges(0),
                  "Locomotion comes first: an ant that walks and stays upright can then be "
                  "steered toward goals; near goals make the first rewards easy to find.",
                  false};
  plan[0].kind = StageKind::kExplore;
  for (int i = 1; i < 3; ++i) {
    plan[i].task = {std::string(i == 1 ? "Reach nearby goals" : "Reach farther goals"),
                    "Reach the goal: make goal_distance small and get within " +
                        format_number(spec.goal.success_distance) + " m of goal_pos." + ranges(i),
                    "Growing the start-goal distance step by step keeps every task learnable "
                    "from the previous policy; the maze's turns come with the longer distances.",
                    false};
    plan[i].kind = StageKind::kReachGoal;
  }
  plan[3].task = {"Original task", spec.target_task + ranges(3),
                  "The full maze: goals anywhere, from a policy that reaches goals at growing "
                  "distances.",
                  true};
  plan[3].kind = StageKind::kTarget;
  return keep_last(plan, max_tasks);
}

}  // namespace

DesignFamily design_family(const EnvSpec& spec) {
  const GoalConditioning& g = spec.goal;
  if (g.dim > 0 && g.achieved_variable >= 0 && g.desired_variable >= 0 &&
      find_var(spec.schema, "end_effector_position", g.dim))
    return DesignFamily::kManipulation;
  if (g.dim > 0 && goal_dimension(spec, "goal_dist_threshold") >= 0 &&
      find_var(spec.schema, "goal_distance"))
    return DesignFamily::kGoalReaching;
  if (!tracked_goals(spec).empty()) return DesignFamily::kLocomotion;
  return DesignFamily::kGeneric;
}

const char* design_family_name(DesignFamily family) {
  switch (family) {
    case DesignFamily::kLocomotion:
      return "locomotion";
    case DesignFamily::kManipulation:
      return "manipulation";
    case DesignFamily::kGoalReaching:
      return "goal reaching";
    case DesignFamily::kGeneric:
      return "generic";
  }
  return "?";
}

// ---------------------------------------------------------------------------------------------
// Curriculum
// ---------------------------------------------------------------------------------------------

std::vector<BuiltinStage> builtin_curriculum_plan(const EnvSpec& spec, int max_tasks) {
  max_tasks = std::max(1, max_tasks);
  switch (design_family(spec)) {
    case DesignFamily::kManipulation:
      return manipulation_plan(spec, max_tasks);
    case DesignFamily::kGoalReaching:
      return goal_reaching_plan(spec, max_tasks);
    default:
      break;
  }
  int count = spec.goal_space.empty() ? 2 : 4;
  count = std::min(count, max_tasks);
  GoalRanges target = spec.target_ranges();
  std::string stability = join(stability_phrases(spec), ", ");
  std::vector<BuiltinStage> plan;
  for (int i = 0; i < count; ++i) {
    BuiltinStage st;
    bool last = i == count - 1;
    st.fraction = count == 1 ? 1.0 : static_cast<double>(i) / (count - 1);
    st.stability = i == 0 && !last;
    st.kind =
        last ? StageKind::kTarget : (st.stability ? StageKind::kStability : StageKind::kTracking);
    st.goals = target;
    for (size_t g = 0; g < spec.goal_space.size(); ++g) {
      const GoalDimension& d = spec.goal_space[g];
      double rest = std::clamp(0.0f, d.target_lo, d.target_hi);
      const bool target_range = last || d.fixed;  // a fixed dimension keeps its target range
      st.goals.lo[g] =
          target_range ? d.target_lo : round_to(rest + st.fraction * (d.target_lo - rest), 0.01);
      st.goals.hi[g] =
          target_range ? d.target_hi : round_to(rest + st.fraction * (d.target_hi - rest), 0.01);
    }
    std::string ranges =
        spec.goal_space.empty() ? "" : " Command ranges: " + ranges_phrase(spec, st.goals) + ".";
    if (last) {
      st.task = {"Original task", spec.target_task + ranges,
                 "The curriculum ends with the original task on the full target ranges, starting "
                 "from a policy that already balances and tracks the narrower ranges.",
                 true};
    } else if (st.stability) {
      std::string d = "Stay stable while the command is held at rest: " + stability + ".";
      st.task = {"Stable standing", d + ranges,
                 "Stability first: a policy that stays healthy and level is the base every later "
                 "task builds on, and it is the easiest behaviour to learn from scratch.",
                 false};
    } else {
      int percent = static_cast<int>(std::lround(100 * st.fraction));
      st.task = {
          "Tracking at " + std::to_string(percent) + "% of the target ranges",
          "While staying stable (" + stability + "), " + tracking_phrase(spec) + "." + ranges,
          "Widening the command ranges step by step keeps each task learnable from the "
          "previous policy while the stability terms prevent forgetting.",
          false};
    }
    plan.push_back(std::move(st));
  }
  return plan;
}

std::string builtin_curriculum_reply(const EnvSpec& spec, int max_tasks) {
  std::string out;
  std::vector<BuiltinStage> plan = builtin_curriculum_plan(spec, max_tasks);
  for (size_t i = 0; i < plan.size(); ++i) {
    if (i) out += "\n";
    out += "Task " + std::to_string(i + 1) + "\nName: " + plan[i].task.name +
           "\nDescription: " + plan[i].task.description + "\nReason: " + plan[i].task.reason + "\n";
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Task code
// ---------------------------------------------------------------------------------------------

const std::vector<RewardVariation>& builtin_reward_variations() {
  static const std::vector<RewardVariation> v = {
      {"balanced", 1.0, 1.0, 1.0, 1.0},
      {"tracking-heavy", 1.5, 0.5, 1.0, 0.5},
      {"stability-heavy", 0.75, 1.5, 2.0, 1.0},
      {"smooth", 1.0, 1.0, 1.0, 3.0},
  };
  return v;
}

namespace {

enum class TermKind { kTracking, kStability, kAlive, kEffort };

struct Term {
  std::string name;   // value variable; its weight is w_<name>
  std::string value;  // C++ expression computing it
  double weight;      // base weight (sign included)
  TermKind kind;
};

std::string float_literal(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  std::string s = buf;
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s + "f";
}

std::string inverse_width(const Variable& v) {
  return float_literal(1.0 / v.width);
}

std::vector<Term> reward_terms(const EnvSpec& spec, bool minimal, bool* uses_track) {
  const Schema& s = spec.schema;
  std::vector<Term> terms;
  std::vector<TrackedGoal> goals = tracked_goals(spec);
  for (const TrackedGoal& t : goals)
    terms.push_back({"track_" + t.name,
                     "track(s.command[" + std::to_string(t.dim) + "], " + t.measured + ", sigma)",
                     0.5, TermKind::kTracking});
  *uses_track = !goals.empty();
  const GoalConditioning& gc = spec.goal;
  if (goals.empty() && gc.dim > 0 && gc.achieved_variable >= 0 && gc.desired_variable >= 0) {
    double sigma = gc.success_distance > 0 ? 2.0 * gc.success_distance : 0.5;
    terms.push_back({"reach",
                     "expf(-distance(s." + s.variables()[gc.achieved_variable].name + ", s." +
                         s.variables()[gc.desired_variable].name + ") * " +
                         float_literal(1.0 / sigma) + ")",
                     1.0, TermKind::kTracking});
  }
  if (find_var(s, "is_alive")) terms.push_back({"alive", "s.is_alive", 0.25, TermKind::kAlive});
  if (minimal) return terms;
  if (find_var(s, "projected_gravity", 3))
    terms.push_back({"tilt", "square(s.projected_gravity[0]) + square(s.projected_gravity[1])",
                     -1.0, TermKind::kStability});
  else if (find_var(s, "nonflat_base_orientation"))
    terms.push_back({"tilt", "s.nonflat_base_orientation", -1.0, TermKind::kStability});
  if (find_var(s, "base_height_diff"))
    terms.push_back({"height", "square(s.base_height_diff)", -1.0, TermKind::kStability});
  // legged_gym's soft joint limits: without it the ant learns to stand on its ankle stops and
  // barely moves (README, the ant's human reward).
  if (const Variable* v = find_var(s, "joint_past_limits"))
    terms.push_back({"joint_limits", "sum_abs(s." + v->name + ")", -5.0, TermKind::kStability});
  if (find_var(s, "base_lin_vel", 3) && !tracks(goals, "base_lin_vel", 2))
    terms.push_back({"bounce", "square(s.base_lin_vel[2])", -1.0, TermKind::kStability});
  if (find_var(s, "base_ang_vel", 2) && !tracks(goals, "base_ang_vel", 0) &&
      !tracks(goals, "base_ang_vel", 1))
    terms.push_back({"roll_pitch_rate", "square(s.base_ang_vel[0]) + square(s.base_ang_vel[1])",
                     -0.05, TermKind::kStability});
  for (const char* name : {"torques", "joint_vel", "joint_acc"})
    if (const Variable* v = find_var(s, name))
      terms.push_back({std::string(name) + "_cost",
                       (v->width > 1 ? "sum_sq(s." + v->name + ") * " + inverse_width(*v)
                                     : "square(s." + v->name + ")"),
                       std::string(name) == "torques" ? -0.05 : -0.01, TermKind::kEffort});
  return terms;
}

// Fetch: reach the pushing point behind the object (the earlier skill: kStability), ready and
// success bonuses (kAlive), the object's distance to the goal (kTracking). Base weights by
// stage; a re-ask keeps the two distances. The pushing point is what makes the dense reward
// learnable: with plain -distance(gripper, object) SAC learns to hover at the object and never
// pushes it (fetch-push, 400k env steps: the object moves 5 mm); to the point behind it, the
// same training pushes it to the goal (success 0.8-1.0 of the training episodes by 320k).
std::vector<Term> manipulation_terms(const EnvSpec& spec, StageKind kind, bool minimal) {
  const std::string ee = "s.end_effector_position",
                    obj = "s." + spec.schema.variables()[spec.goal.achieved_variable].name,
                    goal = "s." + spec.schema.variables()[spec.goal.desired_variable].name;
  const std::string success = float_literal(spec.goal.success_distance);
  const double reach_w = kind == StageKind::kReachObject  ? 1.0
                         : kind == StageKind::kMoveObject ? 0.5
                                                          : 0.25;
  const std::string behind = "pushing_point_distance(" + ee + "[0], " + ee + "[1], " + ee +
                             "[2], " + obj + "[0], " + obj + "[1], " + obj + "[2], " + goal +
                             "[0], " + goal + "[1])";
  std::vector<Term> terms = {{"reach", "-" + behind, reach_w, TermKind::kStability}};
  if (kind == StageKind::kReachObject) {
    if (!minimal)
      terms.push_back({"ready", behind + " < 0.02f ? 1.0f : 0.0f", 0.5, TermKind::kAlive});
    return terms;
  }
  terms.push_back({"push", "-distance(" + obj + ", " + goal + ")", 1.0, TermKind::kTracking});
  if (!minimal)
    terms.push_back({"success",
                     "distance(" + obj + ", " + goal + ") < " + success + " ? 1.0f : 0.0f",
                     kind == StageKind::kTarget ? 1.0 : 0.5, TermKind::kAlive});
  return terms;
}

// The helper's name, spelled once: the expression calls it, route_helper_code defines it and
// the snippet includes the helpers when a term's expression starts with it.
constexpr std::string_view kRouteApproach = "route_approach";

// The velocity (m/s) of the achieved goal toward the goal, as an expression: along the env's
// route where walls block the straight line (route_approach, route_helper_code), else straight.
// "" when the schema has no velocity of the achieved goal.
std::string approach_expression(const EnvSpec& spec) {
  const GoalConditioning& g = spec.goal;
  const Variable* velocity = find_var(spec.schema, "torso_velocity", 2);
  if (!velocity || g.dim != 2) return "";
  const std::string p = "s." + spec.schema.variables()[g.achieved_variable].name,
                    goal = "s." + spec.schema.variables()[g.desired_variable].name,
                    v = "s." + velocity->name;
  if (g.route.size() >= 2)
    return std::string(kRouteApproach) + "(" + p + "[0], " + p + "[1], " + v + "[0], " + v +
           "[1], " + goal + "[0], " + goal + "[1])";
  return "(" + v + "[0] * (" + goal + "[0] - " + p + "[0]) + " + v + "[1] * (" + goal + "[1] - " +
         p + "[1])) / (s.goal_distance + 1e-3f)";
}

// route_position (arc length along the route of the route point nearest to (x, y)) and
// route_approach (velocity toward the next route vertex between the torso and the goal, or
// toward the goal when none lies between), written out for the env's route.
std::string route_helper_code(const std::vector<std::array<float, 2>>& route) {
  auto lit = [](double v) { return float_literal(v); };
  // "(x - 4.0f)" / "(x + 4.0f)"; "x" for a zero offset.
  auto offset = [&](const char* var, double a) {
    if (a == 0) return std::string(var);
    return "(" + std::string(var) + (a < 0 ? " + " : " - ") + lit(std::fabs(a)) + ")";
  };
  // "a + t * d" without the terms that are 0.
  auto along = [&](double a, double d) {
    if (d == 0) return lit(a);
    return (a == 0 ? "" : lit(a) + " + ") + "t * " + lit(d);
  };
  std::string path;
  for (const auto& p : route)
    path += std::string(path.empty() ? "" : " -> ") + "(" + lit(p[0]) + ", " + lit(p[1]) + ")";
  std::string code =
      "// Arc length along the maze's centreline\n//   " + path +
      "\n// of the centreline point nearest to (x, y).\n"
      "float route_position(float x, float y) {\n"
      "  float best = 1e30f;\n  float at = 0.0f;\n  float t = 0.0f;\n  float d = 0.0f;\n";
  std::vector<double> vertex_at = {0.0};
  for (size_t k = 0; k + 1 < route.size(); ++k) {
    const double ax = route[k][0], ay = route[k][1], dx = route[k + 1][0] - ax,
                 dy = route[k + 1][1] - ay, len = std::sqrt(dx * dx + dy * dy);
    std::string dot;
    if (dx != 0) dot = offset("x", ax) + " * " + lit(dx);
    if (dy != 0) dot += (dot.empty() ? "" : " + ") + offset("y", ay) + " * " + lit(dy);
    code += "  t = clampf((" + dot + ") / " + lit(len * len) + ", 0.0f, 1.0f);\n";
    code += "  d = square(x - (" + along(ax, dx) + ")) + square(y - (" + along(ay, dy) + "));\n";
    code +=
        "  if (d < best) {\n    best = d;\n    at = " + along(vertex_at.back(), len) + ";\n  }\n";
    vertex_at.push_back(vertex_at.back() + len);
  }
  code += "  return at;\n}\n\n";
  code +=
      "// Velocity (m/s) of the torso (p, v) toward the next corner of the centreline between it\n"
      "// and the goal (g), or toward the goal when no corner lies between them.\n"
      "float " +
      std::string(kRouteApproach) +
      "(float px, float py, float vx, float vy, float gx, float gy) {\n"
      "  float sp = route_position(px, py);\n  float sg = route_position(gx, gy);\n"
      "  float tx = gx;\n  float ty = gy;\n";
  // Interior vertices: forward in travel order, backward in reverse.
  std::string forward, backward;
  for (size_t k = 1; k + 1 < route.size(); ++k) {
    const std::string at = lit(vertex_at[k]);
    forward += std::string(forward.empty() ? "    if" : " else if") + " (sp < " + at + " && sg > " +
               at + ") {\n      tx = " + lit(route[k][0]) + ";\n      ty = " + lit(route[k][1]) +
               ";\n    }";
  }
  for (size_t k = route.size() - 2; k >= 1; --k) {
    const std::string at = lit(vertex_at[k]);
    backward += std::string(backward.empty() ? "    if" : " else if") + " (sp > " + at +
                " && sg < " + at + ") {\n      tx = " + lit(route[k][0]) +
                ";\n      ty = " + lit(route[k][1]) + ";\n    }";
  }
  if (!forward.empty())
    code += "  if (sg > sp) {\n" + forward + "\n  } else {\n" + backward + "\n  }\n";
  code +=
      "  float dx = tx - px;\n  float dy = ty - py;\n"
      "  return (vx * dx + vy * dy) / (sqrtf(dx * dx + dy * dy) + 1e-3f);\n}\n\n";
  return code;
}

// AntMaze: the velocity toward the goal along the maze's route and exp(-goal_distance)
// (kTracking), a success bonus (kAlive), tilt (kStability) and, while exploring, speed
// (kEffort). exp(-goal_distance) alone gives no gradient at the maze's distances (e^-7 = 0.001
// at the target's 7 m): SAC on it, 5M env steps, ends 7.55 m from goals drawn 7.60 m away.
std::vector<Term> goal_reaching_terms(const EnvSpec& spec, StageKind kind, bool minimal) {
  std::vector<Term> terms;
  const std::string approach = approach_expression(spec);
  if (!approach.empty()) terms.push_back({"approach", approach, 1.0, TermKind::kTracking});
  terms.push_back(
      {"progress", "expf(-s.goal_distance)", approach.empty() ? 1.0 : 0.5, TermKind::kTracking});
  terms.push_back(
      {"success",
       "s.goal_distance <= " + float_literal(spec.goal.success_distance) + " ? 1.0f : 0.0f",
       kind == StageKind::kExplore ? 0.5 : 1.0, TermKind::kAlive});
  if (minimal) return terms;
  if (find_var(spec.schema, "torso_orientation", 4))
    terms.push_back({"tilt", "square(s.torso_orientation[1]) + square(s.torso_orientation[2])",
                     -0.5, TermKind::kStability});
  if (kind == StageKind::kExplore && find_var(spec.schema, "torso_velocity", 2))
    terms.push_back({"speed", "norm(s.torso_velocity)", 0.1, TermKind::kEffort});
  return terms;
}

double multiplier(TermKind kind, const RewardVariation& v, bool stability_stage) {
  double stage = 1;
  if (stability_stage)
    stage = kind == TermKind::kTracking
                ? 0.5
                : (kind == TermKind::kStability ? 1.5 : (kind == TermKind::kAlive ? 2.0 : 1.0));
  switch (kind) {
    case TermKind::kTracking:
      return stage * v.tracking;
    case TermKind::kStability:
      return stage * v.stability;
    case TermKind::kAlive:
      return stage * v.alive;
    case TermKind::kEffort:
      return stage * v.effort;
  }
  return stage;
}

}  // namespace

std::string builtin_task_code_reply(const EnvSpec& spec, const BuiltinOptions& options, int subtask,
                                    int sample, bool minimal) {
  std::vector<BuiltinStage> plan = builtin_curriculum_plan(spec, options.max_tasks);
  subtask = std::clamp(subtask, 1, static_cast<int>(plan.size()));
  sample = std::max(1, sample);
  const BuiltinStage& stage = plan[subtask - 1];
  const auto& variations = builtin_reward_variations();
  const RewardVariation& variation = variations[(sample - 1) % variations.size()];
  bool uses_track = false;
  const DesignFamily family = design_family(spec);
  std::vector<Term> terms =
      family == DesignFamily::kManipulation   ? manipulation_terms(spec, stage.kind, minimal)
      : family == DesignFamily::kGoalReaching ? goal_reaching_terms(spec, stage.kind, minimal)
                                              : reward_terms(spec, minimal, &uses_track);
  Rng rng(options.seed, 64ull * static_cast<uint64_t>(subtask) + static_cast<uint64_t>(sample));

  std::string code = "// builtin designer (no LLM): task " + std::to_string(subtask) + " \"" +
                     stage.task.name + "\", sample " + std::to_string(sample) + " (" +
                     (minimal ? std::string("minimal") : variation.name) + ")\n";
  if (family == DesignFamily::kManipulation)
    code +=
        "// Distance from the gripper (e) to the point 5 cm behind the object (o) on the line\n"
        "// from the goal (g) through it: where the gripper pushes the object toward the goal.\n"
        "float pushing_point_distance(float ex, float ey, float ez, float ox, float oy, float oz,\n"
        "                             float gx, float gy) {\n"
        "  float dx = gx - ox;\n"
        "  float dy = gy - oy;\n"
        "  float d = sqrtf(dx * dx + dy * dy) + 1e-6f;\n"
        "  float px = ox - 0.05f * dx / d;\n"
        "  float py = oy - 0.05f * dy / d;\n"
        "  return sqrtf(square(ex - px) + square(ey - py) + square(ez - oz));\n"
        "}\n\n";
  // The helpers go in when a term calls them (approach_expression decides that once).
  if (std::any_of(terms.begin(), terms.end(), [](const Term& t) {
        return t.value.rfind(std::string(kRouteApproach) + "(", 0) == 0;
      }))
    code += route_helper_code(spec.goal.route);
  if (uses_track)
    code +=
        "float track(float target, float actual, float sigma) {\n"
        "  return expf(-square(target - actual) / sigma);\n"
        "}\n\n";
  code += "float reward_curriculum(const State& s) {\n";
  for (const Term& t : terms) {
    double jitter = 1.0 + 0.1 * (2.0 * rng.uniform_double() - 1.0);
    double w =
        std::round(t.weight * multiplier(t.kind, variation, stage.stability) * jitter * 1000.0) /
        1000.0;
    code += "  const float w_" + t.name + " = " + float_literal(w) + ";\n";
  }
  if (uses_track) code += "  const float sigma = 0.25f;\n";
  for (const Term& t : terms) code += "  float " + t.name + " = " + t.value + ";\n";
  code += "  float reward = 0.0f;\n";
  for (const Term& t : terms) code += "  reward += w_" + t.name + " * " + t.name + ";\n";
  code += "  return reward;\n}\n";

  std::string reply = "Reward for \"" + stage.task.name + "\" (" +
                      (minimal ? std::string("minimal") : variation.name) + " weighting):\n\n";
  reply += "```cpp\n" + code + "```\n";
  if (!spec.goal_space.empty())
    reply += "\n```goal\n" + format_goal_block(spec, stage.goals) + "```\n";
  return reply;
}

// ---------------------------------------------------------------------------------------------
// Evaluation
// ---------------------------------------------------------------------------------------------

std::string builtin_evaluation_reply(const StatisticsReport& stats, bool first_task) {
  const double w_length = first_task ? 2.0 : 1.0;
  const double max_len = std::max(1, stats.max_episode_steps);
  const double min_len = stats.max_episode_steps / 10;
  struct Scored {
    int agent;
    double score, length, success, error;
    bool healthy;
  };
  std::vector<Scored> scored;
  bool any_healthy = false;
  for (const CandidateStatistics& a : stats.agents) {
    if (a.failed) continue;
    Scored s{a.agent,
             0,
             a.episode_length.mean / max_len,
             a.has_success ? a.success_rate : 0.0,
             0,
             a.episode_length.mean >= min_len};
    for (const auto& [name, m] : a.metrics)
      if (name.find("error") != std::string::npos || name == "final_distance") s.error += m.mean;
    s.score = w_length * s.length + s.success - s.error;
    any_healthy = any_healthy || s.healthy;
    scored.push_back(s);
  }
  if (scored.empty()) return "Decision: Agent 1\nReason: every agent failed.\n";
  const Scored* best = nullptr;
  for (const Scored& s : scored) {
    if (any_healthy && !s.healthy) continue;
    if (!best || s.score > best->score) best = &s;
  }
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "Agent %d has the highest score %.3f (%.0f x episode length %.3f of the maximum + "
                "success %.3f - errors %.3f)",
                best->agent, best->score, w_length, best->length, best->success, best->error);
  std::string reason = buf;
  std::vector<std::string> others;
  for (const CandidateStatistics& a : stats.agents) {
    if (a.agent == best->agent) continue;
    if (a.failed) {
      others.push_back("Agent " + std::to_string(a.agent) + " failed");
      continue;
    }
    for (const Scored& s : scored)
      if (s.agent == a.agent) {
        std::snprintf(buf, sizeof buf, "Agent %d %.3f%s", s.agent, s.score,
                      (any_healthy && !s.healthy) ? " (episodes too short)" : "");
        others.push_back(buf);
      }
  }
  if (!others.empty()) reason += "; " + join(others, ", ");
  reason +=
      ". Builtin scoring rule: w x L + S - E, w = 2 on the first task, else 1 (E: the "
      "error metrics and the final goal distance).";
  return "Decision: Agent " + std::to_string(best->agent) + "\nReason: " + reason + "\n";
}

// ---------------------------------------------------------------------------------------------
// The client
// ---------------------------------------------------------------------------------------------

BuiltinDesigner::BuiltinDesigner(const EnvSpec& spec, BuiltinOptions options)
    : spec_(spec), options_(options) {}

ChatResponse BuiltinDesigner::complete(const ChatRequest& request) {
  const RequestTag& tag = request.tag;
  const int n = std::max(1, request.n);
  // The plan's stage this request is about: a target subtask is the plan's last stage (zeroshot's
  // only subtask is numbered 1 but is the target, not the plan's first, exploratory stage).
  const int stage =
      tag.target ? static_cast<int>(builtin_curriculum_plan(spec_, options_.max_tasks).size())
                 : tag.subtask;
  ChatResponse r;
  if (tag.step == "curriculum") {
    r.choices.assign(n, builtin_curriculum_reply(spec_, options_.max_tasks));
  } else if (tag.step == "taskcode") {
    for (int i = 0; i < n; ++i) {
      int sample = tag.sample > 0 ? tag.sample + i : i + 1;
      r.choices.push_back(builtin_task_code_reply(spec_, options_, stage, sample, tag.attempt > 0));
    }
  } else if (tag.step == "evaluation") {
    // The statistics are in the evaluation prompt's user message (re-asks append more messages).
    ParseResult<StatisticsReport> stats =
        ParseResult<StatisticsReport>::failure("the request has no user message");
    for (const ChatMessage& m : request.messages) {
      if (m.role != "user") continue;
      stats = parse_statistics(m.content);
      if (stats.ok()) break;
    }
    if (!stats.ok())
      throw LlmError(LlmErrorKind::kUnsupported,
                     "builtin designer: " + describe_request(request) + ": " + stats.error);
    r.choices.assign(n, builtin_evaluation_reply(*stats.value, tag.subtask == 1 && !tag.target));
  } else {
    throw LlmError(LlmErrorKind::kUnsupported,
                   "builtin designer: unknown step '" + tag.step +
                       "' (expected curriculum, taskcode or evaluation) in " +
                       describe_request(request));
  }
  return r;
}

}  // namespace curricullm
