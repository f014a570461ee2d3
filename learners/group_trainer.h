// GroupTrainer: trains K learners concurrently in ONE BatchEnv, one learner per env group.
//
// The CurricuLLM loop trains K candidate task codes of a subtask at once: the batch is split into
// K contiguous groups (BatchEnv::set_groups: each group its own reward kernel and goal ranges),
// and group k is driven by learners[k] (a copy of the previous subtask's chosen policy, via
// Learner::init_from). `curricullm train` is the K = 1 case of the same code path.
//
// One batch step: act() of every learner as parallel TBB tasks (each writes its rows of the
// shared action buffer) -> one BatchEnv::step -> observe() of every learner (parallel) ->
// update() of every learner whose update is due (parallel; a learner's own update splits further
// over the same pool). K groups cost throughput, not K x wall time.
//
// Reports: every `report_every` batch steps (default: a PPO rollout length, or about 1000 env
// steps per group for SAC) the callback gets one GroupMetrics per group: its finished episodes
// since the last report, the learner's losses, env steps/s and the batch's wall-time split
// (physics / reward kernel / other env stages / policy inference / update; the env step's wall
// time is split by the batch's per-stage thread-seconds). The callback returns false to stop.
// Data-parallel learners (Learner::data_parallel_ranks() > 1, the batch's only group): each
// rank steps its own envs; reports sum the episodes of all ranks (every rank gets the same
// GroupMetrics) and steps_per_s counts all ranks' envs. A batch step that fails on one rank
// (a reward kernel fault, a rejected action) throws the same failure on every rank (one small
// allreduce per step decides), so no rank is left waiting in a collective.
// Allocation: the learners' act/observe/update and the trainer's phases allocate nothing after
// warm-up (reports reuse their buffers); BatchEnv::step itself is core's (see core/batch_env.h).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/batch_env.h"
#include "learners/learner.h"
#include "learners/ppo.h"
#include "learners/sac.h"

namespace curricullm {

struct TimeSplit {  // wall seconds
  double physics = 0, reward = 0, env_other = 0, inference = 0, update = 0;
  double total() const { return physics + reward + env_other + inference + update; }
  TimeSplit& operator+=(const TimeSplit& o) {
    physics += o.physics, reward += o.reward, env_other += o.env_other;
    inference += o.inference, update += o.update;
    return *this;
  }
};

struct GroupMetrics {
  int group = 0;
  int64_t iteration = 0;  // reports so far (1-based)
  int64_t env_steps = 0;  // this group's env steps so far
  int episodes = 0;       // episodes finished since the last report
  double mean_return = 0, mean_length = 0, success_rate = 0;  // over those (0 when none)
  double mean_step_reward = 0;  // mean reward per env step since the last report (all steps)
  std::vector<std::string> metric_names;  // EnvSpec::metric_names
  std::vector<double> mean_metrics;
  const std::vector<std::string>* loss_names = nullptr;
  std::vector<double> losses;  // the learner's last update
  double steps_per_s = 0;      // whole batch env steps per wall second, since the last report
  TimeSplit time;              // since the last report
};
using MetricsCallback = std::function<bool(const GroupMetrics&)>;

struct LearnerSpec {
  Algo algo = Algo::kPpo;
  PpoConfig ppo;
  SacConfig sac;
};
// One learner per group of the batch (group g gets Rng stream kLearnerStreamBase + g).
std::vector<std::unique_ptr<Learner>> make_group_learners(BatchEnv& batch, const LearnerSpec& spec,
                                                          uint64_t seed);

class GroupTrainer {
 public:
  // learners[g] must cover exactly group g of the batch. report_every: batch steps between
  // reports (0: derived from the learners).
  GroupTrainer(BatchEnv& batch, std::vector<std::unique_ptr<Learner>> learners,
               int report_every = 0);

  // Runs until every group has taken `steps_per_group` more env steps (rounded up to whole
  // batch steps) or the callback returns false. Resets the batch on the first call.
  void train(int64_t steps_per_group, const MetricsCallback& callback = nullptr);

  int num_groups() const { return static_cast<int>(learners_.size()); }
  Learner& learner(int g) { return *learners_[g]; }
  int report_every() const { return report_every_; }
  int64_t batch_steps() const { return batch_steps_; }
  // Per-group checkpoints (Learner::save / load), and fine-tuning from another checkpoint.
  void save(int g, const std::string& path) const { learners_[g]->save(path); }
  void load(int g, const std::string& path) { learners_[g]->load(path); }
  void init_from(int g, const std::string& path) { learners_[g]->init_from(path); }
  // Cumulative wall-time split since construction.
  const TimeSplit& total_time() const { return total_time_; }

 private:
  void run_phase(int phase);
  void step_batch();
  void report(const MetricsCallback& callback, double wall, bool& keep_going);

  BatchEnv& batch_;
  std::vector<std::unique_ptr<Learner>> learners_;
  int report_every_;
  bool started_ = false;
  int64_t batch_steps_ = 0;
  std::vector<float> actions_;
  // per-group episode accumulators since the last report
  struct Accumulator {
    int episodes = 0;
    double ret = 0, len = 0, success = 0;
    double step_reward = 0;
    int64_t steps = 0;
    std::vector<double> metrics;
  };
  std::vector<Accumulator> acc_;
  void combine_across_ranks(Accumulator& a);
  std::vector<double> combine_buffer_, combine_gathered_;
  std::vector<GroupMetrics> metrics_;
  std::vector<uint8_t> due_;
  TimeSplit interval_time_, total_time_;
  int64_t interval_steps_ = 0, reports_ = 0;
};

}  // namespace curricullm
