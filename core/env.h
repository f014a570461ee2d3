// Env: the static description of an environment (EnvSpec, like MuJoCo's mjModel) and the
// interface a robot implements for N instances of it (EnvInstances).
//
// An env declares its schema, goal space, action/observation sizes and termination causes once
// in its EnvSpec; core/ does the batching, threads, RNG streams and episode bookkeeping
// (BatchEnv). No env writes its own thread loop or buffer management: EnvInstances methods act on
// one env index at a time and may be called concurrently for *different* indices.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/columns.h"
#include "core/obs_layout.h"
#include "core/rng.h"
#include "core/schema.h"

namespace curricullm {

// One dimension of the command/goal distribution a task code may change, e.g. lin_vel_x.
struct GoalDimension {
  std::string name;
  float target_lo = 0, target_hi = 0;  // the target task's range
  float outer_lo = 0, outer_hi = 0;    // hard bounds any task code must stay inside
  std::string unit;
  std::string description;
  // Restrictions of the paper protocol (curriculum/prompts.h: protocol_env_spec). `fixed`: a task
  // code may only give the target range (or omit the dimension). `choices` non-empty: it may
  // only fix the dimension at one of these values ([c, c]).
  bool fixed = false;
  std::vector<float> choices = {};
};

// Sampling ranges, one [lo, hi] per GoalDimension, in the same order as EnvSpec::goal_space.
struct GoalRanges {
  std::vector<float> lo, hi;
};

// How a goal-conditioned env exposes its goals (for HER and goal metrics); dim == 0 when none.
// The env's success test, its metrics and HER's relabelled rewards all call reached(), so the
// three cannot disagree about the boundary.
struct GoalConditioning {
  int dim = 0;
  int achieved_variable = -1;        // schema variable index holding the achieved goal (scale 1)
  int desired_variable = -1;         // schema variable index holding the desired goal (scale 1)
  std::string achieved_obs_field;    // ObsLayout field holding the achieved goal (width dim)
  std::string desired_obs_field;     // ObsLayout field holding the desired goal (width dim)
  float success_distance = 0;        // success iff |achieved - desired| < (or <=) this
  bool success_inclusive = false;    // true: <= (AntMaze's test), false: < (Fetch's test)
  float sparse_success_reward = 0;   // sparse reward on success ...
  float sparse_failure_reward = -1;  // ... and otherwise (Fetch: 0 / -1, AntMaze: 1 / 0)
  // Where walls block the straight line between two goals (a maze): the centreline of the free
  // space as a polyline of (x, y) vertices in the goal's units, along which every open point is
  // reached from every other (the builtin designer routes its dense reward along it); empty: the
  // straight line is always open. Only for dim == 2.
  std::vector<std::array<float, 2>> route;

  bool reached(double distance) const {
    return success_inclusive ? distance <= success_distance : distance < success_distance;
  }
  // Euclidean distance between two goals of `dim` values.
  double distance(const float* achieved, const float* desired) const;
  float sparse_reward(const float* achieved, const float* desired) const {
    return reached(distance(achieved, desired)) ? sparse_success_reward : sparse_failure_reward;
  }
};

// Termination cause codes recorded per episode.
enum : uint8_t { kCauseRunning = 0, kCauseTimeout = 1, kFirstEnvCause = 2 };

struct EnvSpec {
  std::string name;               // registry name, e.g. "ant"
  std::string robot_description;  // prose for prompts: body, actuators, sensors
  std::string target_task;        // the target task in words (the paper's l_T)
  std::string initial_state;      // how episodes start (prompts' initial-state note)
  Schema schema;                  // reward-visible variables (normalised in the columns)
  ObsLayout obs;                  // the policy observation, field by field
  int action_dim = 0;             // actions are in [-action_bound, action_bound]^action_dim
  // BatchEnv clamps every action component to +-action_bound. 1 for envs whose actuators take
  // a normalised command (Gymnasium's ctrlrange); larger where the reference setup passes the
  // policy's sample unclipped (humanoid-velocity: Isaac Lab's rsl_rl runner).
  float action_bound = 1.0f;
  int max_episode_steps = 0;  // truncation (kCauseTimeout) after this many steps
  float control_dt = 0;       // seconds per env step
  int physics_substeps = 1;   // physics steps per env step
  std::vector<GoalDimension> goal_space;
  // Names of causes kFirstEnvCause, kFirstEnvCause + 1, ... (e.g. "unhealthy").
  std::vector<std::string> termination_causes;
  std::string human_reward;  // name of the built-in human-designed reward kernel (method human)
  // The env task (EnvOptions::task) method human trains on: "" = the env's own.
  std::string human_task;
  // The goal/command ranges method human trains on where its reference task draws others than
  // the target's (humanoid-velocity: the official velocity task's +-1 m/s); empty: the target's.
  // Evaluation always uses the target ranges.
  GoalRanges human_goals;
  // A second human baseline with an alive bonus where the paper has that row too (humanoid
  // Table I, method human-alive; it trains on the env's own task); "" = none.
  std::string human_alive_reward;
  GoalConditioning goal;  // goal-conditioned envs only
  // The official CurricuLLM code's normalisation where it differs from `schema`'s
  // (`--protocol paper` shows reward code these, see rescaled_schema); empty: the same.
  std::vector<ScaleOverride> paper_scales;
  // Per-episode evaluation metrics the env reports when an episode ends (e.g. the paper's
  // "tracking_error" in m/s), in the order EnvInstances::episode_metrics writes them.
  std::vector<std::string> metric_names;

  int obs_dim() const { return obs.dim(); }
  GoalRanges target_ranges() const;
  GoalRanges human_ranges() const;  // human_goals, or target_ranges() where it is empty
  GoalRanges outer_ranges() const;
  std::string cause_name(int cause) const;
};

// A per-episode metric, tagged with the index env code writes it at (an enum value), so that
// EnvSpec::metric_names and EnvInstances::episode_metrics cannot disagree about the order.
struct EpisodeMetric {
  std::string name;
};
struct IndexedMetric {
  int index;
  EpisodeMetric metric;
};
// The names in index order; std::logic_error naming `env` unless the tags are exactly
// 0 .. count-1, each once (as indexed_schema).
std::vector<std::string> indexed_metric_names(const std::string& env, int count,
                                              const std::vector<IndexedMetric>& metrics);
// Index of metric `name` in spec.metric_names; std::logic_error naming the env and the metric
// when it has none of that name.
int metric_index(const EnvSpec& spec, const std::string& name);

// Where the goals sit in the observation (from GoalConditioning's field names).
struct GoalObsOffsets {
  int achieved = -1, desired = -1;
};
// Throws std::logic_error naming the env when it is not goal-conditioned or a goal field is
// missing from its observation or has a width other than goal.dim.
GoalObsOffsets goal_obs_offsets(const EnvSpec& spec);

// What an env reports after a step (before the batch adds timeouts).
struct EnvStatus {
  uint8_t cause = kCauseRunning;  // kCauseRunning, or kFirstEnvCause + k
  bool success = false;           // the task's success test holds at this step
  float reward_bonus = 0;         // fixed terms the env adds to any task reward (e.g. safety)
};

// Row `row` of a batch's columns; writes raw values, stores them normalised (raw * the
// variable's storage scale, which is its scale unless the schema is a protocol's view).
class StateRow {
 public:
  StateRow(ColumnStore& columns, const Schema& schema, int row)
      : columns_(columns), schema_(schema), row_(row) {}
  void set(int variable, int component, float raw) {
    columns_.at(schema_.first_column(variable) + component, row_) =
        raw * schema_.storage_scale(variable, component);
  }
  void set(int variable, float raw) { set(variable, 0, raw); }
  void set(int variable, const float* raw) {
    for (int k = 0; k < schema_.variables()[variable].width; ++k) set(variable, k, raw[k]);
  }
  int row() const { return row_; }

 private:
  ColumnStore& columns_;
  const Schema& schema_;
  int row_;
};

class EnvInstances {
 public:
  virtual ~EnvInstances() = default;
  virtual const EnvSpec& spec() const = 0;
  virtual int num_envs() const = 0;
  // Starts a new episode in env `env`: initial state and command/goal drawn from `rng`/`goals`.
  virtual void reset(int env, Rng& rng, const GoalRanges& goals) = 0;
  // Advances env `env` by one control step; `action` has spec().action_dim values in
  // [-spec().action_bound, spec().action_bound].
  virtual void step(int env, const float* action, Rng& rng, const GoalRanges& goals) = 0;
  // Writes the schema variables of env `env` (its current state) into `row`.
  virtual void write_state(int env, StateRow& row) = 0;
  // Writes the policy observation (spec().obs_dim() floats, laid out as spec().obs).
  virtual void write_obs(int env, float* obs) = 0;
  // Termination and success tests on the current state.
  virtual EnvStatus status(int env) = 0;
  // Called once when env `env`'s episode ends (before its reset): writes
  // spec().metric_names.size() values summarising the episode. Envs accumulate what they need
  // during step() and clear it in reset().
  virtual void episode_metrics(int env, float* out) {}
};

}  // namespace curricullm
