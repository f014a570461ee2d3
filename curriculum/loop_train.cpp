#include "curriculum/loop_train.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <regex>
#include <stdexcept>

#include "core/clock.h"
#include "core/text.h"
#include "learners/ppo.h"
#include "learners/sac.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

using steady = SteadyClock;

uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::unique_ptr<Learner> make_learner(const EnvSpec& spec, const LearnerSpec& l, int begin, int end,
                                      uint64_t seed, ThreadPool& pool,
                                      const ShardPlacement& placement) {
  if (l.algo == Algo::kPpo)
    return std::make_unique<PpoLearner>(spec, begin, end, l.ppo, seed, 0, pool, placement);
  return std::make_unique<SacLearner>(spec, begin, end, l.sac, seed, 0, &pool, placement);
}

// This rank's part of a candidate's envs and shards when the current cluster group trains it
// data-parallel (cluster_size() ranks, curriculum/scale_out.h); the whole of both otherwise
// (learners/learner.h's rank_share).
RankShare candidate_share(const CandidateTrainingOptions& options) {
  const int shards =
      options.learner.algo == Algo::kPpo ? options.learner.ppo.shards : options.learner.sac.shards;
  return rank_share("train_candidates", shards, options.num_envs);
}

// The env index named by BatchEnv::step's rejection of a non-finite action, or -1.
int rejected_env(const std::string& message) {
  static const std::regex re(R"(BatchEnv::step: action \d+ of env (\d+) is)");
  std::smatch m;
  if (!std::regex_search(message, m, re)) return -1;
  return std::stoi(m[1].str());
}

// Marks candidate `index` failed for `reason` before its group's batch is built again.
void drop(CandidateTraining& out, int index, const std::string& reason,
          const TrainingCallbacks& callbacks) {
  CandidateOutcome& broken = out.outcomes[index];
  broken.ok = false;
  broken.failure = reason;
  broken.rows.clear();
  broken.row_times.clear();
  ++out.attempts;
  if (callbacks.on_restart) callbacks.on_restart();
}

}  // namespace

int balanced_block_size(int num_envs, int threads) {
  const int t = std::max(1, threads);
  const int per_thread = (num_envs + t * 64 - 1) / (t * 64);
  const int blocks = t * per_thread;
  return std::max(1, (num_envs + blocks - 1) / blocks);
}

uint64_t derive_seed(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  uint64_t h = splitmix64(seed);
  h = splitmix64(h ^ a);
  h = splitmix64(h ^ b);
  return splitmix64(h ^ c);
}

int64_t train_steps_per_candidate(const CandidateTrainingOptions& o) {
  if (o.learner.algo != Algo::kPpo) return o.steps;
  const int64_t rollout = static_cast<int64_t>(o.num_envs) * o.learner.ppo.steps_per_env;
  return (o.steps + rollout - 1) / rollout * rollout;
}

CandidateTraining train_candidates(const EnvSpec& spec, ThreadPool& pool,
                                   const std::vector<TrainCandidate>& candidates,
                                   const CandidateTrainingOptions& options,
                                   const TrainingCallbacks& callbacks) {
  if (options.num_envs < 1) throw std::invalid_argument("num_envs must be >= 1");
  if (options.steps < 1) throw std::invalid_argument("training steps must be >= 1");
  const RankShare share = candidate_share(options);
  if (share.ranks > 1 && candidates.size() > 1) {
    // A data-parallel learner must be its batch's only group: one candidate after the other.
    CandidateTraining out;
    for (size_t i = 0; i < candidates.size(); ++i) {
      TrainingCallbacks one;
      if (callbacks.on_report)
        one.on_report = [&](int, const GroupMetrics& m) {
          callbacks.on_report(static_cast<int>(i), m);
        };
      one.on_restart = callbacks.on_restart;
      CandidateTraining t = train_candidates(spec, pool, {candidates[i]}, options, one);
      out.outcomes.push_back(std::move(t.outcomes[0]));
      out.setup_s += t.setup_s, out.train_s += t.train_s, out.save_s += t.save_s;
      out.curve_s += t.curve_s;
      out.time += t.time;
      out.attempts += t.attempts - 1;
    }
    return out;
  }
  CandidateTraining out;
  for (const TrainCandidate& c : candidates) {
    CandidateOutcome o;
    o.agent = c.agent;
    o.ok = true;
    out.outcomes.push_back(std::move(o));
  }
  const int n = share.envs;  // this rank's envs per candidate
  const int64_t steps = train_steps_per_candidate(options);
  // Every rank takes its envs' share of the steps (n divides the whole candidate's, rounded up:
  // the same batch steps as on one rank).
  const int64_t rank_steps = (steps + share.ranks - 1) / share.ranks;
  for (;;) {
    std::vector<int> active;  // indices into candidates
    for (size_t i = 0; i < candidates.size(); ++i)
      if (out.outcomes[i].ok) active.push_back(static_cast<int>(i));
    if (active.empty()) return out;
    steady::time_point t0 = steady::now();
    const int g_count = static_cast<int>(active.size());
    BatchEnv batch(
        make_env(spec.name, g_count * n, EnvOptions{"", options.env_task}), pool,
        BatchConfig{candidates[0].seed, balanced_block_size(g_count * n, pool.threads())});
    std::vector<EnvGroup> groups;
    std::vector<RngState> rngs;  // each group's envs on their candidate's streams 0 .. n - 1
    std::vector<std::unique_ptr<Learner>> learners;
    for (int g = 0; g < g_count; ++g) {
      const TrainCandidate& c = candidates[active[g]];
      groups.push_back(EnvGroup{n, c.reward, c.goals});
      const std::vector<RngState> streams = env_stream_states(c.seed, share.first_env, n);
      rngs.insert(rngs.end(), streams.begin(), streams.end());
      learners.push_back(options.make_learner
                             ? options.make_learner(active[g], g * n, (g + 1) * n, c.seed)
                             : make_learner(spec, options.learner, g * n, (g + 1) * n, c.seed, pool,
                                            share.placement));
      if (!options.init_checkpoint.empty()) learners.back()->init_from(options.init_checkpoint);
    }
    batch.set_groups(groups);
    batch.set_rng_states(rngs);
    // SAC reports about every 1000 env steps per group; a denser curve needs denser reports
    // (they change train.csv's rows, never the training). PPO reports after every rollout.
    int report_every = 0;
    const int all = options.num_envs;  // all ranks' envs: a batch step is `all` env steps
    if (options.learner.algo == Algo::kSac && options.curve.every > 0)
      report_every = static_cast<int>(
          std::clamp<int64_t>((options.curve.every + all - 1) / all, 1, (1000 + all - 1) / all));
    GroupTrainer trainer(batch, std::move(learners), report_every);
    for (int g = 0; g < g_count; ++g) {
      CandidateOutcome& o = out.outcomes[active[g]];
      o.rows.clear();
      o.row_times.clear();
      o.curve.clear();
      o.losses = trainer.learner(g).loss_names();
    }
    const CurveSettings& cs = options.curve;
    std::unique_ptr<TargetEvaluator> evaluator;
    if (cs.every > 0)
      evaluator = std::make_unique<TargetEvaluator>(spec, pool, g_count, cs.rollouts);
    int64_t next_point =
        cs.every > 0 ? (cs.offset / std::max<int64_t>(1, cs.every) + 1) * cs.every : 0;
    auto curve_point = [&](int64_t step) {
      steady::time_point tc = steady::now();
      std::vector<Policy> policies;
      for (int g = 0; g < g_count; ++g) policies.push_back(trainer.learner(g).policy());
      std::vector<const Policy*> ptrs;
      for (const Policy& p : policies) ptrs.push_back(&p);
      std::vector<EvalResult> r = evaluator->evaluate(ptrs);
      for (int g = 0; g < g_count; ++g)
        out.outcomes[active[g]].curve.push_back(
            {step, r[g].success_rate, r[g].mean_return, r[g].mean_length, r[g].mean_metrics});
      out.curve_s += seconds_since(tc);
    };
    out.setup_s += seconds_since(t0);
    steady::time_point t1 = steady::now();
    try {
      if (evaluator && cs.offset == 0) curve_point(0);
      trainer.train(rank_steps, [&](const GroupMetrics& m) {
        CandidateOutcome& o = out.outcomes[active[m.group]];
        o.rows.push_back(m);
        o.row_times.push_back(unix_time_s());
        if (callbacks.on_report) callbacks.on_report(active[m.group], m);
        if (evaluator && m.group + 1 == g_count && cs.offset + m.env_steps >= next_point) {
          curve_point(m.env_steps);
          while (next_point <= cs.offset + m.env_steps) next_point += cs.every;
        }
        return true;
      });
      if (evaluator) {
        const int64_t done = trainer.learner(0).env_steps();
        const auto& curve = out.outcomes[active[0]].curve;
        if (curve.empty() || curve.back().step != done) curve_point(done);
      }
    } catch (const RewardKernelFault& e) {
      // A kernel that faults fails its candidate; the others start again without it.
      if (e.group < 0 || e.group >= g_count) throw;
      out.train_s += seconds_since(t1);
      drop(out, active[e.group], std::string("training broke down: ") + e.what(), callbacks);
      continue;
    } catch (const std::invalid_argument& e) {
      int env = rejected_env(e.what());
      if (env < 0 || env >= g_count * n) throw;
      out.train_s += seconds_since(t1);
      drop(out, active[env / n], std::string("training broke down: ") + e.what(), callbacks);
      continue;
    }
    out.train_s += seconds_since(t1);
    out.time = trainer.total_time();
    steady::time_point t2 = steady::now();
    for (int g = 0; g < g_count; ++g) {
      CandidateOutcome& o = out.outcomes[active[g]];
      o.env_steps = trainer.learner(g).env_steps();
      trainer.save(g, candidates[active[g]].checkpoint);
    }
    out.save_s += seconds_since(t2);
    return out;
  }
}

std::string curve_csv_header(const EnvSpec& spec) {
  std::string h = "lineage_step,step,success_rate,mean_return,episode_length";
  for (const std::string& m : spec.metric_names) h += "," + m;
  return h;
}

std::string curve_csv_row(const CurvePoint& p, int64_t offset) {
  std::string r = std::to_string(offset + p.step) + "," + std::to_string(p.step) + "," +
                  format_g6(p.success_rate) + "," + format_g6(p.mean_return) + "," +
                  format_g6(p.mean_length);
  for (double v : p.metrics) r += "," + format_g6(v);
  return r;
}

int CsvTable::column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

CsvTable parse_csv(const std::string& text, const std::string& where) {
  CsvTable t;
  size_t pos = 0;
  int line_number = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> cells;
    size_t a = 0;
    for (;;) {
      size_t comma = line.find(',', a);
      cells.push_back(line.substr(a, comma == std::string::npos ? std::string::npos : comma - a));
      if (comma == std::string::npos) break;
      a = comma + 1;
    }
    if (t.header.empty()) {
      t.header = std::move(cells);
      continue;
    }
    if (cells.size() != t.header.size())
      throw std::runtime_error(where + ":" + std::to_string(line_number) + ": " +
                               std::to_string(cells.size()) + " cells, the header has " +
                               std::to_string(t.header.size()));
    std::vector<double> row;
    for (const std::string& c : cells) {
      char* stop = nullptr;
      double v = std::strtod(c.c_str(), &stop);
      if (c.empty() || *stop)
        throw std::runtime_error(where + ":" + std::to_string(line_number) + ": '" + c +
                                 "' is not a number");
      row.push_back(v);
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

}  // namespace curricullm
