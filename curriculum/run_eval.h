// Evaluation rollouts of the CurricuLLM loop: the K candidates of a subtask (Step 3's
// trajectory statistics) and the final policy on the target task (metrics.json, `curricullm
// eval`).
//
// Candidates: one BatchEnv of its own with one group of `episodes` envs per candidate (the
// candidate's reward kernel and goal ranges), each env running one episode of the candidate's
// deterministic policy (Policy: mean actions). Env i of EVERY group draws from the same Rng
// stream (seed, i): all candidates start from the same initial states and the same quantiles of
// their command/goal distributions (common random numbers), so their statistics differ by the
// policy, not by luck. Episodes are cut at `horizon` steps (default: the env's episode limit);
// a cut episode counts as a timeout (it survived the evaluation horizon).
// Statistics (statistics.h): the mean and population std of every schema column over the env
// steps of the recorded episodes (the normalised values the reward code sees; the state of the
// final step of an episode is not seen because the batch auto-resets it, the termination cause
// records how it ended), the episode length, the termination causes, the success rate (envs
// with a goal: the success test at the final step) and every EnvSpec::metric_names metric.
// Deterministic for any thread count: states are added in env order after every batch step.
//
// Final metrics: the chosen policy on the TARGET task (target ranges, the env's built-in human
// reward as the return), `episodes` envs x one episode, mean +- std over episodes of the return,
// the episode length, success and every env metric (ant: tracking_error, yaw_rate_error;
// humanoid: tracking_error, failure = fraction of episodes that ended before 2 s).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/batch_env.h"
#include "core/env.h"
#include "core/thread_pool.h"
#include "curriculum/run_dir.h"
#include "curriculum/statistics.h"
#include "curriculum/transcript.h"
#include "learners/learner.h"

namespace curricullm {

struct RolloutSettings {
  int episodes = 16;  // per candidate (one per env)
  int horizon = 0;    // steps per episode at most; 0 = spec.max_episode_steps
  uint64_t seed = 0;  // env i of every group draws from Rng(seed, i)
  GoalRanges goals;   // empty: the target ranges (`eval --goal` sets others)
  // Actions sampled from the policy instead of its mean (`eval --sample-actions`), their noise
  // from Rng(seed, kEvalNoiseStreamBase + env index within its group); the loop's evaluations
  // (candidate statistics, curves, final metrics) keep the mean.
  bool sample_actions = false;
};

struct EvalCandidate {
  int agent = 0;  // 1-based candidate number
  const Policy* policy = nullptr;
  RewardKernelFn reward = nullptr;
  GoalRanges goals;  // empty: the target ranges
};

// Whether the env defines a success test (goal-conditioned envs).
bool env_has_success(const EnvSpec& spec);
// Throws std::invalid_argument("WHERE was trained on 'X', not 'Y'" or "WHERE has obs/action
// sizes ...") when `p` cannot drive `spec` (WHERE empty: "the policy").
void check_policy(const EnvSpec& spec, const Policy& p, const std::string& where);
int rollout_horizon(const EnvSpec& spec, const RolloutSettings& settings);
// settings.goals, or the target ranges when it is empty.
GoalRanges rollout_goals(const EnvSpec& spec, const RolloutSettings& settings);

// --protocol paper's Step-3 statistics, gathered as the official code gathers them: one env per
// candidate (Rng stream (seed, 0) for every candidate), `steps` consecutive steps with
// auto-reset, mean and std of every schema variable over all of them, and the mean length of the
// episodes that ended within them (the rollout's length when none did). Entries carry no
// termination causes, success rate or metrics. 7000 steps for the Gym family, 1000 for
// locomotion (paper_rollout_steps).
std::vector<CandidateStatistics> paper_rollout_statistics(
    const EnvSpec& spec, ThreadPool& pool, const std::vector<EvalCandidate>& candidates, int steps,
    uint64_t seed);
int paper_rollout_steps(const EnvSpec& spec);

// One statistics entry per candidate, in the given order.
std::vector<CandidateStatistics> evaluate_candidates(const EnvSpec& spec, ThreadPool& pool,
                                                     const std::vector<EvalCandidate>& candidates,
                                                     const RolloutSettings& settings);

// Target-task evaluation of K policies at once, repeated during training (learning curves): its
// own batch of K groups x `episodes` envs on the target ranges with the env's human reward as the
// return, one episode per env cut at the horizon, the settings' actions (the loop's: the mean).
// Every call restarts
// every env from the same Rng stream state (seed, env index within its group), so successive
// points of a curve and different candidates see the same initial states and goals (common
// random numbers). It never touches a training batch or learner.
class TargetEvaluator {
 public:
  TargetEvaluator(const EnvSpec& spec, ThreadPool& pool, int groups,
                  const RolloutSettings& settings);
  ~TargetEvaluator();
  // One result per policy (policies.size() == groups).
  std::vector<EvalResult> evaluate(const std::vector<const Policy*>& policies);

 private:
  const EnvSpec& spec_;
  RolloutSettings settings_;
  std::unique_ptr<BatchEnv> batch_;
  std::vector<RngState> rngs_;
};

struct FinalMetrics {
  std::string env;
  int episodes = 0;
  int horizon = 0;
  MeanStd episode_return;  // the env's human reward
  MeanStd episode_length;  // steps
  bool has_success = false;
  double success_rate = 0;
  std::vector<std::pair<std::string, double>> terminations;  // cause -> fraction
  std::vector<std::pair<std::string, MeanStd>> metrics;      // EnvSpec::metric_names order
};

// The policy on the target task; throws std::invalid_argument when it does not fit the env
// ("policy.ckpt was trained on 'x', not 'ant'").
FinalMetrics evaluate_final(const EnvSpec& spec, ThreadPool& pool, const Policy& policy,
                            const RolloutSettings& settings, const std::string& policy_path = "");
// Several policies, each on the same episodes (starts and goals), pooled into one set of
// metrics: those of an episode of a policy drawn at random from them (the paper's Gym zero-shot
// baseline, whose K samples are all results). `each`, if given, gets every policy's own.
FinalMetrics evaluate_final_pooled(const EnvSpec& spec, ThreadPool& pool,
                                   const std::vector<const Policy*>& policies,
                                   const RolloutSettings& settings,
                                   const std::vector<std::string>& policy_paths,
                                   std::vector<FinalMetrics>* each);

// {"episodes": .., "horizon": .., "mean_return": [m, s], "episode_length": [m, s],
//  "success_rate": .. (envs with a success test), "terminations": {..}, "metrics": {name: [m, s]}}
// as one compact line; doubles are printed so that they read back exactly.
std::string final_metrics_json(const FinalMetrics& m);
// Reads final_metrics_json's object, or a JSON object holding it under "final" (metrics.json).
FinalMetrics parse_final_metrics(const std::string& json, const std::string& where);
// "mean return 12.3 ± 4.5, episode length 812 ± 210 steps, tracking_error 0.41 ± 0.1, ..."
std::string final_metrics_text(const FinalMetrics& m);

struct LoopTiming {  // wall seconds of this process
  double total = 0;
  double llm = 0;           // inside LLM calls (backend, replay, transcript append)
  double prompt_parse = 0;  // building prompts, parsing replies, writing designs
  double compile = 0;       // JIT compile + probe (cache hits included)
  double train = 0;         // GroupTrainer::train (env steps, inference, updates)
  double train_setup = 0;   // batches, learners, loading inits, saving checkpoints, train.csv
  double eval = 0;          // evaluation rollouts (candidates and final)
  double other = 0;         // the rest: run directory, TensorBoard file, report
  int64_t train_env_steps = 0;
  // Loop overhead: everything but LLM calls and training, as a share of the run without LLM
  // calls: (total - llm - train) / (total - llm).
  double overhead_share() const;
};

// timing.json: this process's part of the run (`finished`: ISO time), one field per LoopTiming
// member plus train_steps_per_s and overhead_share.
std::string timing_json(const LoopTiming& timing, int threads, bool resumed,
                        const std::string& finished);

// What metrics.json records of a finished run (pointers: the caller's, alive for the call).
struct RunMetricsRecord {
  const RunConfig* config = nullptr;
  std::string llm_label;
  const RunProgress* progress = nullptr;
  const std::vector<Subtask>* curriculum = nullptr;
  std::vector<int64_t> steps_per_candidate;  // per subtask
  const std::vector<TranscriptRecord>* transcript = nullptr;
  std::string policy;  // the final policy, relative to the run directory
  const FinalMetrics* final = nullptr;
  // The independently trained samples' own metrics (the paper's Gym zero-shot; `final` then
  // pools them): candidate number, metrics.
  std::vector<std::pair<int, FinalMetrics>> samples;
};
// metrics.json: env, method, llm, algo, seed, samples, num_envs, subtasks (name, chosen, failed,
// env steps per candidate), env steps of the chosen lineage and of all candidates, LLM usage, the
// policy, `final` and (samples only) final_pooled_over_samples.
std::string run_metrics_json(const RunMetricsRecord& record);

}  // namespace curricullm
