#include "learners/group_trainer.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <stdexcept>

#include "core/cluster.h"

namespace curricullm {

namespace {

using steady = std::chrono::steady_clock;

double since(steady::time_point t) {
  return std::chrono::duration<double>(steady::now() - t).count();
}

// A failed batch step as bytes, to be thrown again on the other ranks: the kind, then a
// RewardKernelFault's fields or the message.
std::string encode_failure(std::exception_ptr failure) {
  try {
    std::rethrow_exception(failure);
  } catch (const RewardKernelFault& f) {
    return "F" + std::to_string(f.group) + " " + std::to_string(f.begin) + " " +
           std::to_string(f.end) + " " + std::to_string(f.signal);
  } catch (const std::invalid_argument& e) {
    return std::string("I") + e.what();
  } catch (const std::exception& e) {
    return std::string("R") + e.what();
  }
}

[[noreturn]] void throw_failure(const std::string& bytes) {
  const std::string text = bytes.substr(1);
  if (bytes[0] == 'F') {
    int group = 0, begin = 0, end = 0, signal = 0;
    std::sscanf(text.c_str(), "%d %d %d %d", &group, &begin, &end, &signal);
    throw RewardKernelFault(group, begin, end, signal);
  }
  if (bytes[0] == 'I') throw std::invalid_argument(text);
  throw std::runtime_error(text);
}

}  // namespace

std::vector<std::unique_ptr<Learner>> make_group_learners(BatchEnv& batch, const LearnerSpec& spec,
                                                          uint64_t seed) {
  std::vector<std::unique_ptr<Learner>> out;
  for (int g = 0; g < batch.num_groups(); ++g) {
    int begin = batch.group_begin(g), end = begin + batch.group(g).num_envs;
    if (spec.algo == Algo::kPpo)
      out.push_back(
          std::make_unique<PpoLearner>(batch.spec(), begin, end, spec.ppo, seed, g, batch.pool()));
    else
      out.push_back(
          std::make_unique<SacLearner>(batch.spec(), begin, end, spec.sac, seed, g, &batch.pool()));
  }
  return out;
}

GroupTrainer::GroupTrainer(BatchEnv& batch, std::vector<std::unique_ptr<Learner>> learners,
                           int report_every)
    : batch_(batch), learners_(std::move(learners)), report_every_(report_every) {
  if (static_cast<int>(learners_.size()) != batch_.num_groups())
    throw std::invalid_argument("GroupTrainer: " + std::to_string(learners_.size()) +
                                " learners for " + std::to_string(batch_.num_groups()) +
                                " env groups");
  for (int g = 0; g < num_groups(); ++g) {
    int begin = batch_.group_begin(g), end = begin + batch_.group(g).num_envs;
    if (!learners_[g] || learners_[g]->begin() != begin || learners_[g]->end() != end)
      throw std::invalid_argument("GroupTrainer: learner " + std::to_string(g) +
                                  " does not cover env group " + std::to_string(g) + " [" +
                                  std::to_string(begin) + ", " + std::to_string(end) + ")");
  }
  for (int g = 0; g < num_groups(); ++g)
    if (learners_[g]->data_parallel_ranks() > 1 && num_groups() != 1)
      throw std::invalid_argument(
          "GroupTrainer: a data-parallel learner must be the batch's only group");
  if (report_every_ <= 0) {
    if (auto* ppo = dynamic_cast<PpoLearner*>(learners_[0].get()))
      report_every_ = ppo->config().steps_per_env;
    else {
      // About 1000 env steps per report over all ranks' envs (the same rows for any split).
      const int envs = learners_[0]->num_envs() * learners_[0]->data_parallel_ranks();
      report_every_ = std::max(1, (1000 + envs - 1) / envs);
    }
  }
  actions_.assign(static_cast<size_t>(batch_.num_envs()) * batch_.action_dim(), 0.0f);
  const size_t m = batch_.spec().metric_names.size();
  acc_.resize(num_groups());
  metrics_.resize(num_groups());
  for (int g = 0; g < num_groups(); ++g) {
    acc_[g].metrics.assign(m, 0.0);
    metrics_[g].group = g;
    metrics_[g].metric_names = batch_.spec().metric_names;
    metrics_[g].mean_metrics.assign(m, 0.0);
    metrics_[g].loss_names = &learners_[g]->loss_names();
    metrics_[g].losses.assign(learners_[g]->loss_names().size(), 0.0);
  }
  due_.assign(num_groups(), 0);
}

void GroupTrainer::run_phase(int phase) {
  struct Task {
    GroupTrainer* self;
    int phase;
  };
  Task task{this, phase};
  const Task* t = &task;
  batch_.pool().parallel_for(num_groups(), 1, [t](int64_t b, int64_t e) {
    GroupTrainer& self = *t->self;
    for (int64_t g = b; g < e; ++g) {
      Learner& l = *self.learners_[g];
      if (t->phase == 0) {
        l.act(self.batch_, self.actions_.data());
      } else if (t->phase == 1) {
        l.observe(self.batch_);
        Accumulator& a = self.acc_[g];
        const size_t m = a.metrics.size();
        for (int env = l.begin(); env < l.end(); ++env) a.step_reward += self.batch_.reward()[env];
        a.steps += l.num_envs();
        for (int env = l.begin(); env < l.end(); ++env) {
          if (!self.batch_.done(env)) continue;
          const EpisodeRecord& rec = self.batch_.last_episode(env);
          a.episodes += 1;
          a.ret += rec.episode_return;
          a.len += rec.length;
          a.success += rec.success ? 1 : 0;
          const float* mv = self.batch_.last_metrics(env);
          for (size_t k = 0; k < m; ++k) a.metrics[k] += mv[k];
        }
      } else if (l.update_due()) {
        l.update();
      }
    }
  });
}

// The failure is of this rank's envs (a reward kernel fault, an action the batch rejects), but
// all ranks must leave together, or the others would wait in the next collective for ever: one
// allreduce per step says whether any rank failed, and the lowest failing rank's failure is
// thrown on every rank (the same type and message).
void GroupTrainer::step_batch() {
  if (learners_[0]->data_parallel_ranks() == 1) {
    batch_.step(actions_);
    return;
  }
  std::exception_ptr failure;
  try {
    batch_.step(actions_);
  } catch (const std::exception&) {
    failure = std::current_exception();
  }
  const int ranks = cluster_size();
  const int lowest = ranks - static_cast<int>(allreduce_max(failure ? ranks - cluster_rank() : 0));
  if (lowest == ranks) return;
  std::string bytes = cluster_rank() == lowest ? encode_failure(failure) : "";
  broadcast(bytes, lowest);
  if (failure && cluster_rank() == lowest) std::rethrow_exception(failure);
  throw_failure(bytes);
}

// A data-parallel learner's ranks each saw their own envs' episodes: every rank gets the sums
// over all ranks (folded in rank order), so every rank reports the same numbers.
void GroupTrainer::combine_across_ranks(Accumulator& a) {
  const size_t m = a.metrics.size();
  combine_buffer_.resize(6 + m);
  double* v = combine_buffer_.data();
  v[0] = a.episodes, v[1] = a.ret, v[2] = a.len, v[3] = a.success, v[4] = a.step_reward;
  v[5] = static_cast<double>(a.steps);
  std::copy(a.metrics.begin(), a.metrics.end(), v + 6);
  allgather(v, 6 + m, combine_gathered_);
  a = Accumulator{0, 0, 0, 0, 0, 0, std::move(a.metrics)};
  std::fill(a.metrics.begin(), a.metrics.end(), 0.0);
  for (int r = 0; r < cluster_size(); ++r) {
    const double* x = combine_gathered_.data() + (6 + m) * r;
    a.episodes += static_cast<int>(x[0]);
    a.ret += x[1], a.len += x[2], a.success += x[3], a.step_reward += x[4];
    a.steps += static_cast<int64_t>(x[5]);
    for (size_t k = 0; k < m; ++k) a.metrics[k] += x[6 + k];
  }
}

void GroupTrainer::report(const MetricsCallback& callback, double wall, bool& keep_going) {
  ++reports_;
  const int ranks = learners_[0]->data_parallel_ranks();
  const double steps_per_s =
      wall > 0 ? static_cast<double>(interval_steps_) * batch_.num_envs() * ranks / wall : 0.0;
  for (int g = 0; g < num_groups(); ++g) {
    GroupMetrics& m = metrics_[g];
    Accumulator& a = acc_[g];
    if (ranks > 1) combine_across_ranks(a);
    m.iteration = reports_;
    m.env_steps = learners_[g]->env_steps();
    m.episodes = a.episodes;
    double e = a.episodes > 0 ? a.episodes : 1;
    m.mean_return = a.ret / e;
    m.mean_length = a.len / e;
    m.success_rate = a.success / e;
    m.mean_step_reward = a.steps > 0 ? a.step_reward / static_cast<double>(a.steps) : 0.0;
    for (size_t k = 0; k < a.metrics.size(); ++k) m.mean_metrics[k] = a.metrics[k] / e;
    const std::vector<double>& l = learners_[g]->losses();
    std::copy(l.begin(), l.end(), m.losses.begin());
    m.steps_per_s = steps_per_s;
    m.time = interval_time_;
    if (callback && !callback(m)) keep_going = false;
    a.episodes = 0;
    a.ret = a.len = a.success = a.step_reward = 0;
    a.steps = 0;
    std::fill(a.metrics.begin(), a.metrics.end(), 0.0);
  }
  interval_time_ = TimeSplit{};
  interval_steps_ = 0;
}

void GroupTrainer::train(int64_t steps_per_group, const MetricsCallback& callback) {
  if (!started_) {
    batch_.reset();
    for (auto& l : learners_) l->on_reset();
    started_ = true;
  }
  int min_group = batch_.num_envs();
  for (int g = 0; g < num_groups(); ++g) min_group = std::min(min_group, batch_.group(g).num_envs);
  const int64_t steps = (steps_per_group + min_group - 1) / min_group;
  bool keep_going = true;
  steady::time_point interval_start = steady::now();
  for (int64_t s = 0; s < steps && keep_going; ++s) {
    steady::time_point t0 = steady::now();
    run_phase(0);
    double infer = since(t0);
    StageSeconds before = batch_.stage_seconds();
    steady::time_point t1 = steady::now();
    step_batch();
    double env_wall = since(t1);
    const StageSeconds& after = batch_.stage_seconds();
    double phys = after.physics - before.physics, rew = after.reward - before.reward;
    double all =
        phys + rew + (after.features - before.features) + (after.bookkeeping - before.bookkeeping);
    TimeSplit step_time;
    if (all > 0) {
      step_time.physics = env_wall * phys / all;
      step_time.reward = env_wall * rew / all;
    }
    step_time.env_other = env_wall - step_time.physics - step_time.reward;
    steady::time_point t2 = steady::now();
    run_phase(1);
    step_time.inference = infer + since(t2);
    steady::time_point t3 = steady::now();
    run_phase(2);
    step_time.update = since(t3);
    interval_time_ += step_time;
    total_time_ += step_time;
    ++batch_steps_;
    ++interval_steps_;
    if (batch_steps_ % report_every_ == 0) {
      report(callback, since(interval_start), keep_going);
      interval_start = steady::now();
    }
  }
}

}  // namespace curricullm
