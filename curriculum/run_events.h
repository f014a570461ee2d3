// The run's TensorBoard scalars: DIR/events.out.tfevents.<created>.curricullm (tfevents.h).
//
// The file is derived data: it is rebuilt from what is complete on disk (train.csv of trained
// candidates, stats.json, decisions, metrics.json) plus the live rows of the training in flight,
// and written atomically, at stage ends and every few seconds during training. So after a kill
// and --resume it holds exactly the completed work plus the redone unit, never duplicates.
//
// Tags (step = env steps of one candidate lineage: the subtask's local step plus the steps of
// the subtasks before it, so curves of consecutive subtasks chain):
//   subtask_<n>/<column>/candidate_<k>   every train.csv column but step, wall_time and the
//                                        time split (mean_return, episode_length, success_rate,
//                                        episodes, env metrics, losses, steps_per_s)
//   eval/<quantity>/candidate_<k>        at the end of subtask n: episode_length, success_rate,
//                                        env metrics of the evaluation rollouts
//   chosen/<quantity>                    the same for the chosen candidate (one curve across the
//                                        curriculum), plus chosen/agent
//   final/<quantity>                     metrics.json's final evaluation
// Wall times: train.csv's wall_time column; for evaluations and decisions the files' mtimes.
#pragma once

#include <string>
#include <vector>

#include "core/env.h"
#include "curriculum/run_dir.h"

namespace curricullm {

// Rows of the training in flight: train.csv text (header + rows) per candidate of `subtask`.
struct LiveTraining {
  int subtask = 0;
  std::vector<int> agents;
  std::vector<std::string> csv;  // one text per agent
};

std::string run_events_path(const RunDir& dir);
// Rebuilds and writes the file; returns the number of records.
size_t write_run_events(const RunDir& dir, const LiveTraining* live = nullptr);

// Unix seconds of RunConfig::created ("2024-05-01T12:00:00Z"); 0 when unparsable.
int64_t created_unix_seconds(const std::string& iso);

}  // namespace curricullm
