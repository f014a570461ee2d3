// Candidates across ranks: under `mpirun -np R curricullm run ...` (core/cluster.h) the K
// candidates of a subtask train on different ranks. Rank 0 runs the whole loop (LLM calls, run
// directory, evaluation, decisions); at each subtask's training it sends the other ranks one
// job (the run's config.json text, the subtask's budget, the initial policy's bytes, each
// candidate's reward snippet or built-in kernel name, goal ranges and seed), every rank trains
// its share with train_candidates (loop_train.h) and rank 0 gathers the outcomes (train.csv
// rows, learning-curve points, failures) and the checkpoints, and writes them where a one-rank
// run writes them.
//
// Split: rank r trains candidates [r K / R, (r + 1) K / R) (rank 0 the fewest, as it also runs
// the loop). A candidate's training is a function of its seed, reward, goals and initial policy
// alone (loop_train.h), so a run gives the same run directory (metrics.json bit for bit) on any
// number of ranks and threads, and `--resume` continues on any number of ranks.
//
// Other ranks own no files: they compile rewards without the disk cache, and the initial policy
// and their trained checkpoints pass through private temporary files (TMPDIR) that are deleted
// at once. A rank that fails (a reward that no longer compiles, a broken batch) exits non-zero,
// and mpirun ends the job naming it.
#pragma once

#include <string>
#include <vector>

#include "core/thread_pool.h"
#include "curriculum/loop_train.h"
#include "curriculum/run_config.h"

namespace curricullm {

// Indices of the candidates rank `rank` of `ranks` trains: [rank K / R, (rank + 1) K / R).
std::vector<int> candidate_split(int candidates, int ranks, int rank);

// Rank 0 of a job of R > 1 ranks: trains `candidates` across the ranks (every candidate needs
// reward_source or builtin_reward). With one rank: train_candidates itself. `config` is the
// run's resolved configuration and `target` whether this is the target task (the budget).
// Callbacks see rank 0's own candidates live; the others' rows arrive at the end.
CandidateTraining train_candidates_across_ranks(const EnvSpec& spec, ThreadPool& pool,
                                                const std::vector<TrainCandidate>& candidates,
                                                const CandidateTrainingOptions& options,
                                                const RunConfig& config, bool target,
                                                const TrainingCallbacks& callbacks = {});

// Ranks > 0: trains the jobs rank 0 sends until it ends them (end_training_jobs).
void serve_training_jobs(ThreadPool& pool);
// Rank 0: tells the other ranks that the run is over (no-op with one rank).
void end_training_jobs();

}  // namespace curricullm
