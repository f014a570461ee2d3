// Experiments: many runs compared — methods x seeds on one env, each run a resumable run
// directory (loop.h), aggregated into the paper's figures and tables.
//
//   DIR/experiment.json         the plan: env, methods, seeds, budget, every run's configuration
//   DIR/runs/<method>__seed<s>/  one run directory per (method, seed) (run_dir.h)
//   DIR/runs/<method>__seed<s>.log   what that run printed
//   DIR/results.json            per method: the learning curve as mean +- std over seeds at each
//                               x, the final metrics as mean +- std over seeds, env steps and
//                               wall time per run, the runs' configuration
//   DIR/results.csv             the same numbers in long form
//                               (method,kind,quantity,x,runs,mean,std)
//   DIR/results.html            self-contained page: one figure per quantity with a band per
//                               method (success rate vs env steps as the paper's Fig. 5), the
//                               final-metrics table (as Table I), the methods' configurations,
//                               links to every run's report
//
// Running: each run is a child process (`curricullm run`, or `run --resume` when its directory
// exists and is unfinished; finished runs are skipped), at most `jobs` at once, each with
// `threads` threads (default: the cores split between the jobs). A run's results depend on its
// seed and configuration only (never on threads), so they do not depend on `jobs` either. A run
// that fails or is killed is reported and the others go on; re-running the same command resumes
// it, so an experiment can span several sittings. A SIGINT, SIGTERM or SIGHUP to the experiment
// reaches its running runs and starts no other (they resume later); an unfinished run that
// another process holds (its run.lock, e.g. a second sitting with --only) is left to it, not
// failed. The same flags with more --seeds or more
// --methods extend it: the stored plan's runs must each be in the new plan unchanged (same name,
// configuration and env steps); their finished runs are kept and experiment.json is rewritten.
//
// Aggregation (one value per run, then across runs): a run's curve is its curve.csv (x = the
// chosen lineage's env steps); the grid is the union of every run's x; at a grid point x a run
// contributes its last point at or before x (a step function), and only while x is within the
// run's own range (runs of different lengths: later points have fewer runs, counted in `runs`).
// Mean and population std over the contributing runs. Final metrics: each run's metrics.json
// means (Table I's convention), then mean and population std across runs.
//
// Budgets: `small` fits this 2-core machine (the whole fetch-push experiment of 4 methods x 5
// seeds in about an hour); `paper` is the official code's (METHOD.md). Explicit budget flags
// override the preset field by field. Baselines get the same lineage env steps as curricullm
// (its subtasks' steps summed), as the paper's x axis compares them.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "curriculum/run_dir.h"

namespace curricullm {

// A RunConfig with every budget field "not given" (nullopt or 0), to fill with explicit flags.
RunConfig no_overrides();
// One method's runs at one budget, before resolve_run_config: fields of `overrides` left as in
// no_overrides() are the budget's.
RunConfig budget_config(const std::string& env, Method method, const std::string& budget,
                        const RunConfig& overrides);

struct ExperimentPlan {
  std::string env;
  std::vector<Method> methods;
  std::vector<uint64_t> seeds;
  std::string budget = "small";          // small | paper
  RunConfig overrides = no_overrides();  // explicit budget flags
};

struct PlannedRun {
  std::string name;                          // <method>__seed<s>
  RunConfig config;                          // resolved
  int64_t lineage_steps = 0, all_steps = 0;  // planned env steps
};
// Every run of the plan, resolved (usage errors: std::invalid_argument naming the flag).
std::vector<PlannedRun> plan_runs(const ExperimentPlan& plan);

struct ExperimentOptions {
  std::string dir;
  ExperimentPlan plan;
  int jobs = 1;
  int threads = 0;         // per run; 0 = max(1, cores / jobs)
  std::string executable;  // the curricullm binary that runs each `run`
  // Words put before the executable of every run, e.g. {"mpirun", "-np", "4", "--bind-to",
  // "none"}: each run then spans that launcher's ranks (curriculum/scale_out.h); its results
  // are the same as without it. The first word is looked up in PATH.
  std::vector<std::string> launcher;
  // Runs are run_loop calls in this process, one at a time (`mpirun -np R curricullm experiment`:
  // each run's candidates train across the job's R ranks; the other ranks serve them, see
  // curriculum/scale_out.h); jobs must be 1 and launcher empty. Results are the same.
  bool in_process = false;
  bool estimate = true;  // measure a short warm-up and print the estimated wall time
  // Run names (`<method>__seed<s>`) to run in this sitting; empty: every unfinished run. The
  // others stay planned for a later sitting (e.g. seed 2 before seed 1, or seeds split between
  // machines whose run directories are copied together); results aggregate the finished ones.
  std::vector<std::string> only;
  std::function<void(const std::string&)> log;
};

struct ExperimentResult {
  int runs = 0, skipped = 0, completed = 0;
  int deferred = 0;                 // unfinished runs that `only` left for a later sitting
  std::vector<std::string> failed;  // "<name>: <why>"
  // Unfinished runs that another curricullm process holds (their run.lock), left to it.
  std::vector<std::string> elsewhere;
  // A SIGINT, SIGTERM or SIGHUP to the experiment (0: none): no run started after it, and the
  // running ones, stopped by the same signal, are `interrupted` (the same command resumes them).
  int stop_signal = 0;
  std::vector<std::string> interrupted;
  int not_started = 0;       // runs to do that the stop kept from starting
  std::string results_json;  // path
};

// The usage errors of an experiment, before any work: options, every run's configuration, and
// an existing DIR planned differently and not extended by this plan (std::invalid_argument
// naming the flag or the file).
// Returns the planned runs.
std::vector<PlannedRun> check_experiment(const ExperimentOptions& options);
// Where a planned run of the experiment in `dir` stands, for `--plan`: "not started",
// "finished", or what an unfinished run was doing ("designing its curriculum", "subtask 3 of
// 4, resume point at 600000 of 1000000 env steps per candidate", "evaluating its final policy")
// followed by " (running)" when another process holds its run.lock, else " (interrupted)".
std::string run_status(const std::string& dir, const PlannedRun& run);
// Env steps over all candidates that planned run `run` of the experiment in `dir` still has to
// train: none when finished, its whole plan when not started or still designing its
// curriculum, else what its unfinished candidates lack of their subtasks' steps (counted from
// their newest resume points).
int64_t steps_left(const std::string& dir, const PlannedRun& run);
// The wall time of runs taking `seconds` each when they start in order, each as soon as one of
// `jobs` slots is free (as run_experiment starts them): at least the longest run.
double scheduled_wall_seconds(const std::vector<double>& seconds, int jobs);
// Runs (or continues) the experiment (check_experiment first), then aggregates whatever runs
// have finished.
ExperimentResult run_experiment(const ExperimentOptions& options);
// Aggregates DIR's finished runs into results.json, results.csv and results.html.
void write_experiment_results(const std::string& dir);
// One experiment of a combined report. A non-empty label names its methods "<method> [label]"
// in the results, so that two experiments of one method (e.g. curricullm with other fine-tune
// options) show as two series; a label holds no ',', '"', '[', ']' or control character
// (results.csv stays plain).
struct ExperimentInput {
  std::string dir;
  std::string label;
};
// The same over several experiments on one env (e.g. the baselines run as a second experiment
// beside curricullm's), into OUT/results.*: their methods in the order given, each (labelled)
// method from one experiment only (std::invalid_argument naming both experiment.json files
// otherwise, or the one whose env differs). Over one experiment with OUT = its DIR, the
// single-DIR results. Each method's entry also records its runs' configuration (its first
// planned run's "config" in experiment.json, as the run's config.json holds it, less seed,
// created and threads), and results.html lists them.
void write_experiment_results(const std::vector<ExperimentInput>& experiments,
                              const std::string& out);
// Throws std::invalid_argument naming the label when it is empty or holds a refused character.
void check_experiment_label(const std::string& label);

// --- the aggregation maths (exposed for tests) ---------------------------------------------
struct RunCurve {
  std::vector<double> x, y;  // x ascending
};
struct BandPoint {
  double x = 0;
  int runs = 0;
  double mean = 0, std = 0;
};
std::vector<BandPoint> aggregate_curves(const std::vector<RunCurve>& runs);
struct MeanStdN {
  int runs = 0;
  double mean = 0, std = 0;
};
MeanStdN mean_std_over_runs(const std::vector<double>& values);

}  // namespace curricullm
