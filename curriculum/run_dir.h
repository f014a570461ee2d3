// The run directory (layout of DESIGN.md) and its progress file, which is what `--resume DIR`
// reads to continue after an interruption at any point (kill -9 included).
//
//   DIR/config.json            RunConfig (resolved configuration)
//   DIR/progress.json          RunProgress: what is complete (written last, see below)
//   DIR/transcript.jsonl       every LLM exchange (RecordingClient appends; durable per line)
//   DIR/curriculum.json        the parsed subtasks
//   DIR/subtask_<n>/candidate_<k>/reward.cpp   goal.json   compile.log   (design)
//                                 train.csv    policy.ckpt   curve.csv    (training)
//                                 stats.json                              (evaluation rollouts)
//   DIR/subtask_<n>/decision.json  the chosen candidate and the evaluator's reason
//   DIR/curve.csv              the run's learning curve: the chosen candidates' curve.csv joined
//                              (rewritten after every decision)
//   DIR/metrics.json           final metrics
//   DIR/latest -> subtask_<n>/candidate_<k>/policy.ckpt   the newest completed checkpoint
//   DIR/run.lock               locked (POSIX record lock) by the process working on the run
//   DIR/timing.json, DIR/events.out.tfevents.*, DIR/report.html    (curriculum/loop.h)
// n and k are 1-based (Task n, Agent k).
//
// Every file is written atomically (core/io.h: temp file + fsync + rename). Ordering rule: a
// step's files are written first and progress.json is updated after them, so whatever
// progress.json says is complete is complete on disk; a step in flight when the run died is not
// marked and is redone. Stale temp files ("*.tmp.<pid>") of a killed writer are removed by open().
// RunDir is thread-safe: candidates of one subtask may report from different threads.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "core/env.h"
#include "curriculum/parsers.h"
#include "curriculum/prompts.h"
#include "curriculum/repair.h"
#include "curriculum/run_config.h"
#include "curriculum/statistics.h"

namespace curricullm {

// config.json: RunConfig (run_config.h) as the run directory stores it.
std::string run_config_json(const RunConfig& config);
RunConfig parse_run_config(const std::string& json, const std::string& where);
// Whether config.json's `key` is one the runs of one experiment method differ in: its seed, its
// creation time and its thread count (results depend on none of them but the seed).
bool run_config_key_is_per_run(const std::string& key);
// "<env>__<method>__<seed>__<YYYYmmdd-HHMMSS>" (UTC) for `runs/`.
std::string default_run_name(const RunConfig& config, int64_t unix_seconds);

enum class CandidateState {
  kPending,    // nothing on disk yet
  kDesigned,   // reward.cpp + goal.json written (parsed, not yet checked)
  kCompiled,   // passed the JIT compile + probe (compile.log written)
  kTrained,    // train.csv + policy.ckpt written
  kEvaluated,  // stats.json written
  kFailed,     // never compiled or trained; `reason` says why; never selectable
};
const char* candidate_state_name(CandidateState s);

struct CandidateProgress {
  CandidateState state = CandidateState::kPending;
  std::string reason;        // for kFailed
  int64_t resumed_from = 0;  // env steps of the resume point its training went on from (0: none)
};

struct SubtaskProgress {
  std::vector<CandidateProgress> candidates;  // K entries
  int chosen = 0;                             // decision's agent (1-based); 0 = not decided
};

struct RunProgress {
  bool curriculum_done = false;
  std::vector<SubtaskProgress> subtasks;  // one per curriculum subtask
  bool final_done = false;                // the loop finished (metrics.json written)
  // 1-based index of the first subtask without a decision; subtasks.size() + 1 when all have.
  int next_subtask() const;
};

std::string run_progress_json(const RunProgress& p);
RunProgress parse_run_progress(const std::string& json, const std::string& where);

// Where subtask n, and candidate k of it, keep their files in the run directory `root`, without
// opening the run (RunDir::open tidies a run's stale temporary files, which a live run may be
// writing).
std::string run_subtask_dir(const std::string& root, int n);
std::string run_candidate_dir(const std::string& root, int n, int k);

class RunDir {
 public:
  // Creates `root` (which must not exist or must be empty), writes config.json and an empty
  // progress.json. Throws std::runtime_error naming the directory otherwise.
  static RunDir create(const std::string& root, const RunConfig& config);
  // Opens an existing run for --resume. Throws std::runtime_error naming the missing or invalid
  // file.
  static RunDir open(const std::string& root);

  RunDir(RunDir&& other) noexcept;

  const std::string& root() const { return root_; }
  const RunConfig& config() const { return config_; }
  RunProgress progress() const;

  std::string transcript_path() const { return root_ + "/transcript.jsonl"; }
  std::string metrics_path() const { return root_ + "/metrics.json"; }
  std::string subtask_dir(int n) const;
  std::string candidate_dir(int n, int k) const;
  // e.g. candidate_file(2, 1, "train.csv"), candidate_file(2, 1, "policy.ckpt")
  std::string candidate_file(int n, int k, const std::string& name) const;

  // curriculum.json; sets up K pending candidates per subtask in progress.json.
  void write_curriculum(const std::vector<Subtask>& subtasks);
  std::vector<Subtask> read_curriculum() const;

  // reward.cpp + goal.json (+ compile.log with the diagnostics / failure), then the state:
  // kDesigned (or kCompiled when `compiled`) for an ok design, kFailed with design.failure else.
  void write_candidate_design(int n, const CandidateDesign& design, const EnvSpec& spec,
                              bool compiled);
  // reward.cpp + goal.json read back against `spec` (throws naming the file when invalid).
  TaskCode read_candidate_task_code(int n, int k, const EnvSpec& spec) const;
  void write_compile_log(int n, int k, const std::string& text);
  void write_candidate_stats(int n, int k, const CandidateStatistics& stats);  // -> kEvaluated
  CandidateStatistics read_candidate_stats(int n, int k) const;
  void set_candidate_state(int n, int k, CandidateState state, const std::string& reason = "");
  // Records that candidate (n, k)'s training went on from a resume point at `step`
  // (curriculum/loop_train.h): progress.json's "resumed_from", shown by the report.
  void set_candidate_resumed_from(int n, int k, int64_t step);

  // decision.json, then progress chosen = decision.agent.
  void write_decision(int n, const Decision& decision);
  Decision read_decision(int n) const;

  // The chosen tasks of subtasks 1 .. n-1 as prompts need them (history), from the files.
  std::vector<ChosenTask> history(int n, const EnvSpec& spec) const;

  // metrics.json, then progress final_done.
  void write_metrics(const std::string& json);
  // Points DIR/latest at `checkpoint` (a path inside the run, made relative), atomically.
  void update_latest(const std::string& checkpoint);

 private:
  RunDir(std::string root, RunConfig config, RunProgress progress);
  void save_progress_locked();
  CandidateProgress& candidate_locked(int n, int k);

  std::string root_;
  RunConfig config_;
  RunProgress progress_;
  mutable std::mutex mutex_;
};

// DIR/run.lock holds a POSIX record lock while a process works on the run, so a second
// `run --resume DIR` cannot interleave its writes with a live one. Record locks belong to the
// process (forked compile workers do not inherit them) and vanish when it dies, kill -9
// included. Throws std::runtime_error ("run directory DIR is in use by another curricullm
// process (DIR/run.lock is locked)") when another process holds it.
class RunLock {
 public:
  // Whether another process holds DIR/run.lock now (false when the file does not exist; a lock
  // of this process does not count, as POSIX record locks go).
  static bool held_by_another_process(const std::string& dir);
  explicit RunLock(const std::string& dir);
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace curricullm
