// The CurricuLLM loop (Algorithm 1 of ../shared/METHOD.md) and its baselines, on a resumable run
// directory (run_dir.h). `curricullm run` is a thin wrapper around run_loop().
//
// Methods (RunConfig::method):
//   curricullm  LLM curriculum -> per subtask: K task codes (parse repair, JIT compile + probe,
//               compile repair) -> K candidates fine-tuned concurrently from the previous
//               subtask's chosen policy (subtask 1: from scratch) -> evaluation rollouts -> the
//               LLM's decision; the last subtask (the target task) trains final_steps.
//   zeroshot    one subtask = the target task (no curriculum request), K task codes from scratch,
//               the LLM's pick; trains final_steps. Under --protocol paper on a Gym env, as the
//               paper: no pick, the K samples are all results (metrics.json's `final` pools
//               their final evaluations, `final_pooled_over_samples` lists each).
//   human       the env's built-in reward on the target ranges, one candidate, no LLM; it trains
//               on EnvSpec::human_task (humanoid-velocity: the official velocity task, Table I's
//               "Human reward"); every method is evaluated on the env's own task.
//   human-alive the humanoid's second Table I row: the curriculum env config's reward with its
//               alive bonus (EnvSpec::human_alive_reward) on the env's own task.
//   sac / her   goal-conditioned envs only: SAC with the env's dense built-in reward
//               (<env>_dense, else its human reward) / SAC + HER with its sparse one
//               (<env>_sparse); one candidate, no LLM.
//
// Stages of subtask n and what resume redoes (progress.json is written after each stage's
// files, so a stage marked done is on disk):
//   design    every candidate compiled or failed      else: all K designs again (the LLM's
//                                                      answers come back from the transcript)
//   training  every ok candidate trained (one unit)    else: all ok candidates from the saved
//                                                      initial policy
//   eval      every candidate has stats.json           else: all evaluations again
//   decision  decision.json                            else: asked again (transcript)
// then, after the last subtask, the final evaluation (metrics.json). LLM answers on resume come
// from the run's own transcript.jsonl by request hash (only requests never answered go to the
// backend, and only those are appended), so with the same seed and a builtin or replayed LLM a
// resumed run ends with the same metrics.json, byte for byte, as an uninterrupted one.
// Everything wall-clock lives in timing.json (this process's part of the run), never in
// metrics.json.
//
// Failures: a candidate that never parses, compiles or trains is recorded failed with its reason
// (progress.json, compile.log, stats.json) and is never selectable; a decision that names one is
// re-asked. If no candidate of a subtask survives, the run fails naming the reasons. A decision
// that still does not parse after max_parse_tries falls back to the builtin designer's scoring
// rule (the reason says so). With one selectable candidate no evaluator is asked.
// LLM errors (LlmError) end the run with their message; `--resume` continues it.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "curriculum/loop_train.h"
#include "curriculum/parsers.h"
#include "curriculum/run_dir.h"
#include "curriculum/run_eval.h"
#include "jit/compile.h"

namespace curricullm {

// resolve_run_config and applicable_methods are in run_config.h.

// The learner (algorithm and its configuration) of a run: PPO's rsl_rl recipe, or SAC with the
// robotics preset (SacConfig::robotics: tuned for the goal envs; the default) or SB3's defaults
// (sac_preset sb3: utd 1 / num_envs like SB3's train_freq 1 + gradient_steps 1, what the paper
// ran); HER for method her.
LearnerSpec run_learner_spec(const RunConfig& config);
// Training of one subtask's candidates: num_envs, steps (final_steps for the target subtask),
// the learner and the initial checkpoint.
CandidateTrainingOptions subtask_training_options(const RunConfig& config, bool target,
                                                  const std::string& init_checkpoint);
// The env steps each of a subtask's candidates trains (train_steps_per_candidate of the
// options above): what the loop, the experiment's plan and estimate, and events.json count.
int64_t subtask_steps_per_candidate(const RunConfig& config, bool target);

// LoopTiming (timing.json) is in run_eval.h.

struct LoopOptions {
  std::string dir;      // the run directory (created, or continued with resume)
  bool resume = false;  // continue `dir` (its config.json); `config` is then ignored except:
  int threads = -1;     // >= 0: overrides config.threads (results do not depend on it)
  // Under mpirun: ranks that train one candidate together (0: choose_ranks_per_candidate's
  // choice). Placement only, as threads: not in config.json.
  int ranks_per_candidate = 0;
  RunConfig config;  // a fresh run's resolved configuration (resolve_run_config)
  // --llm openai: how to reach the server, not what the run is (not in config.json; a resume
  // takes them from its own flags).
  int llm_timeout_s = 300;  // per HTTP call
  int llm_tries = 6;        // HTTP calls per request, the first included
  CompileOptions compile;
  std::function<void(const std::string&)> log;     // one line per event (stage, decision, ...)
  std::function<void(const std::string&)> status;  // live status line; null: training progress
                                                   // goes to `log` every 25 %
  // Test hook: "design:N", "train:N:R" (report R of subtask N's training), "eval:N", "decision:N"
  // or "final": the process kills itself with SIGKILL there (after that point's files).
  std::string kill_at;
};

struct LoopResult {
  std::string dir;
  RunConfig config;
  std::string llm_label;
  std::vector<Subtask> curriculum;
  std::vector<Decision> decisions;  // one per subtask
  FinalMetrics final;
  LoopTiming timing;
  bool resumed = false;
  bool already_complete = false;  // resumed a finished run: nothing was redone
};

// Runs (or resumes) the loop to the end; writes metrics.json, timing.json, the TensorBoard file
// and report.html. Throws std::invalid_argument only for usage errors (the configuration, checked
// before any work) and std::runtime_error (or LlmError) for failures of the work, whatever the
// exception type inside.
LoopResult run_loop(const LoopOptions& options);

}  // namespace curricullm
