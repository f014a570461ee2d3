// Candidates across ranks: under `mpirun -np R curricullm run ...` (core/cluster.h) the K
// candidates of a subtask train on different ranks. Rank 0 runs the whole loop (LLM calls, run
// directory, evaluation, decisions); at each subtask's training it sends the other ranks one
// job (the run's config.json text, the subtask's budget, the initial policy's bytes, each
// candidate's reward snippet or built-in kernel name, goal ranges and seed), every rank trains
// its share with train_candidates (loop_train.h) and rank 0 gathers the outcomes (train.csv
// rows, learning-curve points, failures) and the checkpoints, and writes them where a one-rank
// run writes them.
//
// Split: the R ranks form G = R / P groups of P consecutive ranks (P = --ranks-per-candidate);
// group g trains candidates [g K / G, (g + 1) K / G) (rank 0's group the fewest, as rank 0 also
// runs the loop). With P = 1 each rank trains its candidates alone (candidates across ranks);
// with P > 1 the group trains each of its candidates data-parallel (loop_train.h: every rank
// steps N / P of the candidate's envs and holds S / P of its S shards, config.json "shards"),
// one candidate after the other. A candidate's training is a function of its seed, reward, goals,
// initial policy and shard count alone, so a run gives the same run directory (metrics.json bit
// for bit) on any number of ranks and threads and any P, and `--resume` continues on any number
// of ranks. Auto choice (no --ranks-per-candidate): P = 1 when the K candidates fill the ranks,
// else the largest P <= R / K that divides R and S. S is the run's configuration (--shards,
// default 1; `run --ranks-per-candidate P` without --shards sets S = P), never the rank count,
// so that launching a run under mpirun changes no result; the loop logs how many ranks idle
// and what --shards would use them.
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
// The candidates world rank `rank`'s group trains (groups of P consecutive ranks).
std::vector<int> group_candidates(int candidates, int ranks, int ranks_per_candidate, int rank);
// P for a run of `candidates` candidates and `shards` shards on `ranks` ranks: `requested` (> 0,
// checked: std::invalid_argument naming --ranks-per-candidate when it does not divide the ranks
// or the shards) or the auto choice above.
int choose_ranks_per_candidate(int requested, int ranks, int candidates, int shards);

// Rank 0 of a job of R > 1 ranks: trains `candidates` across the ranks, P per candidate (every
// candidate needs reward_source or builtin_reward). With one rank: train_candidates itself.
// `config` is the run's resolved configuration and `target` whether this is the target task (the
// budget). Callbacks see rank 0's own candidates live; the others' rows arrive at the end.
CandidateTraining train_candidates_across_ranks(const EnvSpec& spec, ThreadPool& pool,
                                                const std::vector<TrainCandidate>& candidates,
                                                const CandidateTrainingOptions& options,
                                                const RunConfig& config, bool target,
                                                int ranks_per_candidate,
                                                const TrainingCallbacks& callbacks = {});

// Ranks > 0: trains the jobs rank 0 sends until it ends them (end_training_jobs).
void serve_training_jobs(ThreadPool& pool);
// Rank 0: tells the other ranks that the run is over (no-op with one rank).
void end_training_jobs();

}  // namespace curricullm
