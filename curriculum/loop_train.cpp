#include "curriculum/loop_train.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <iterator>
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

// One train.csv row, flat: the fixed values, then the metrics and the losses.
constexpr size_t kRowFixed = 13;
void flatten_row(const GroupMetrics& m, std::vector<double>& out) {
  const TimeSplit& t = m.time;
  for (double v :
       {static_cast<double>(m.iteration), static_cast<double>(m.env_steps),
        static_cast<double>(m.episodes), m.mean_return, m.mean_length, m.success_rate,
        m.mean_step_reward, m.steps_per_s, t.physics, t.reward, t.env_other, t.inference, t.update})
    out.push_back(v);
  out.insert(out.end(), m.mean_metrics.begin(), m.mean_metrics.end());
  out.insert(out.end(), m.losses.begin(), m.losses.end());
}
GroupMetrics unflatten_row(const double* v, size_t metrics, size_t losses, const EnvSpec& spec) {
  GroupMetrics m;
  m.iteration = static_cast<int64_t>(v[0]);
  m.env_steps = static_cast<int64_t>(v[1]);
  m.episodes = static_cast<int>(v[2]);
  m.mean_return = v[3], m.mean_length = v[4], m.success_rate = v[5];
  m.mean_step_reward = v[6], m.steps_per_s = v[7];
  m.time = TimeSplit{v[8], v[9], v[10], v[11], v[12]};
  m.metric_names = spec.metric_names;
  m.mean_metrics.assign(v + kRowFixed, v + kRowFixed + metrics);
  m.losses.assign(v + kRowFixed + metrics, v + kRowFixed + metrics + losses);
  return m;
}

// Resume points (loop_train.h): resume_<step>.ckpt + resume_<step>.rows in a candidate's dir.
std::string resume_file(const std::string& dir, int64_t step, const char* ext) {
  return dir + "/resume_" + std::to_string(step) + ext;
}

// Removes every resume_* file of `dir` but those of the steps `keep`.
void remove_resume_points(const std::string& dir, std::initializer_list<int64_t> keep) {
  namespace fs = std::filesystem;
  std::error_code ec;
  std::vector<fs::path> doomed;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    bool kept = false;
    for (int64_t step : keep) kept |= name.rfind("resume_" + std::to_string(step) + ".", 0) == 0;
    if (name.rfind("resume_", 0) == 0 && !kept) doomed.push_back(e.path());
  }
  for (const fs::path& f : doomed) fs::remove(f, ec);
}

// The newest step below `steps` at which every candidate of `active` has a resume point; 0 when
// there is none (or a candidate keeps no resume points).
int64_t common_resume_step(const std::vector<TrainCandidate>& candidates,
                           const std::vector<int>& active, int64_t steps) {
  std::vector<int64_t> common;
  for (size_t a = 0; a < active.size(); ++a) {
    const std::string& dir = candidates[active[a]].resume_dir;
    if (dir.empty()) return 0;
    std::vector<int64_t> mine = resume_steps(dir);
    std::sort(mine.begin(), mine.end());
    if (a == 0) {
      common = mine;
    } else {
      std::vector<int64_t> both;
      std::set_intersection(common.begin(), common.end(), mine.begin(), mine.end(),
                            std::back_inserter(both));
      common = both;
    }
  }
  while (!common.empty() && common.back() >= steps) common.pop_back();
  return common.empty() ? 0 : common.back();
}

}  // namespace

std::vector<int64_t> resume_steps(const std::string& dir) {
  namespace fs = std::filesystem;
  static const std::regex re(R"(resume_(\d+)\.rows)");
  std::vector<int64_t> out;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (!std::regex_match(name, m, re)) continue;
    const int64_t step = std::stoll(m[1].str());
    if (fs::exists(resume_file(dir, step, ".ckpt"))) out.push_back(step);
  }
  return out;
}

int balanced_block_size(int num_envs, int threads) {
  const int t = std::max(1, threads);
  const int per_thread = (num_envs + t * 64 - 1) / (t * 64);
  const int blocks = t * per_thread;
  return std::max(1, (num_envs + blocks - 1) / blocks);
}

int64_t train_steps_per_candidate(const CandidateTrainingOptions& o) {
  if (o.learner.algo != Algo::kPpo) return o.steps;
  const int64_t rollout = static_cast<int64_t>(o.num_envs) * o.learner.ppo.steps_per_env;
  return (o.steps + rollout - 1) / rollout * rollout;
}

void candidate_outcome_fields(CheckpointFields& f, const std::string& p, const EnvSpec& spec,
                              CandidateOutcome& o) {
  f.value(p + "agent", o.agent);
  uint8_t ok = o.ok ? 1 : 0;
  f.value(p + "ok", ok);
  o.ok = ok != 0;
  f.text(p + "failure", o.failure);
  std::string losses;
  for (const std::string& l : o.losses) losses += l + "\n";
  f.text(p + "losses", losses);
  o.losses.clear();
  for (size_t a = 0; a < losses.size();) {
    const size_t e = losses.find('\n', a);
    o.losses.push_back(losses.substr(a, e - a));
    a = e + 1;
  }
  f.value(p + "env_steps", o.env_steps);
  const size_t metrics = spec.metric_names.size();
  const size_t stride = kRowFixed + metrics + o.losses.size();
  std::vector<double> rows;
  for (const GroupMetrics& m : o.rows) flatten_row(m, rows);
  f.sized_vector(p + "rows", rows);
  if (rows.size() % stride != 0) f.fail("field '" + p + "rows' is not whole rows");
  o.rows.clear();
  for (size_t a = 0; a < rows.size(); a += stride)
    o.rows.push_back(unflatten_row(rows.data() + a, metrics, o.losses.size(), spec));
  f.sized_vector(p + "row_times", o.row_times);
  const size_t point = 4 + metrics;
  std::vector<double> curve;
  for (const CurvePoint& c : o.curve) {
    for (double v : {static_cast<double>(c.step), c.success_rate, c.mean_return, c.mean_length})
      curve.push_back(v);
    curve.insert(curve.end(), c.metrics.begin(), c.metrics.end());
  }
  f.sized_vector(p + "curve", curve);
  if (curve.size() % point != 0) f.fail("field '" + p + "curve' is not whole points");
  o.curve.clear();
  for (size_t a = 0; a < curve.size(); a += point) {
    const double* v = curve.data() + a;
    o.curve.push_back(
        {static_cast<int64_t>(v[0]), v[1], v[2], v[3], std::vector<double>(v + 4, v + point)});
  }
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
  int64_t origin = -1;  // the resume point of the first attempt (0: none), see below
  for (;;) {
    std::vector<int> active;  // indices into candidates
    for (size_t i = 0; i < candidates.size(); ++i)
      if (out.outcomes[i].ok) active.push_back(static_cast<int>(i));
    if (active.empty()) return out;
    steady::time_point t0 = steady::now();
    const int g_count = static_cast<int>(active.size());
    // Resume points: one rank only (a data-parallel learner's envs are spread over the ranks).
    // After a breakdown the others start again from where this call started (`origin`, whose
    // files are kept), not from a point of the broken attempt: what they learn must not depend
    // on the broken candidate.
    const bool keep_resume_points = options.resume_every > 0 && share.ranks == 1;
    if (origin < 0) origin = keep_resume_points ? common_resume_step(candidates, active, steps) : 0;
    const int64_t resumed = origin;
    out.resumed_from = resumed;
    BatchEnv batch(
        make_env(spec.name, g_count * n, EnvOptions{"", options.env_task}), pool,
        BatchConfig{candidates[0].seed, balanced_block_size(g_count * n, pool.threads())});
    std::vector<EnvGroup> groups;
    std::vector<RngState> rngs;  // each group's envs on their candidate's streams 0 .. n - 1
    std::vector<std::unique_ptr<Learner>> learners;
    for (int g = 0; g < g_count; ++g) {
      const TrainCandidate& c = candidates[active[g]];
      groups.push_back(EnvGroup{n, c.reward, c.goals});
      // A resumed training's envs start new episodes on streams of their own.
      const std::vector<RngState> streams =
          resumed > 0
              ? env_stream_states(
                    derive_seed(c.seed, kSeedResume, static_cast<uint64_t>(resumed), 0), 0, n)
              : env_stream_states(c.seed, share.first_env, n);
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
    if (resumed > 0) {
      for (int g = 0; g < g_count; ++g) {
        const std::string& dir = candidates[active[g]].resume_dir;
        const std::string ckpt = resume_file(dir, resumed, ".ckpt");
        const std::string rows = resume_file(dir, resumed, ".rows");
        CandidateOutcome& o = out.outcomes[active[g]];
        try {
          trainer.load(g, ckpt);
          CheckpointReader r(rows);
          CheckpointFields f(r);
          CandidateOutcome restored;
          candidate_outcome_fields(f, "", spec, restored);
          o.rows = std::move(restored.rows);
          o.row_times = std::move(restored.row_times);
          o.curve = std::move(restored.curve);
        } catch (const CheckpointError& e) {
          throw std::runtime_error(std::string(e.what()) +
                                   " (a resume point of an interrupted training: delete " + dir +
                                   "/resume_* to train this candidate from its start)");
        }
        if (callbacks.on_resume) callbacks.on_resume(active[g], o);
      }
    }
    int64_t next_resume =
        keep_resume_points ? (resumed / options.resume_every + 1) * options.resume_every : 0;
    auto save_resume_points = [&](int64_t step) {
      steady::time_point ts = steady::now();
      for (int g = 0; g < g_count; ++g) {
        const TrainCandidate& c = candidates[active[g]];
        if (c.resume_dir.empty()) continue;
        trainer.save(g, resume_file(c.resume_dir, step, ".ckpt"));
        CandidateOutcome o = out.outcomes[active[g]];
        CheckpointWriter w;
        CheckpointFields f(w);
        candidate_outcome_fields(f, "", spec, o);
        w.save(resume_file(c.resume_dir, step, ".rows"));
      }
      // Only once every candidate has its new point (a kill in between leaves the older ones).
      for (int g = 0; g < g_count; ++g) {
        const TrainCandidate& c = candidates[active[g]];
        if (!c.resume_dir.empty()) remove_resume_points(c.resume_dir, {step, origin});
      }
      out.save_s += seconds_since(ts);
    };
    const CurveSettings& cs = options.curve;
    std::unique_ptr<TargetEvaluator> evaluator;
    if (cs.every > 0)
      evaluator = std::make_unique<TargetEvaluator>(spec, pool, g_count, cs.rollouts);
    int64_t next_point =
        cs.every > 0 ? ((cs.offset + resumed) / std::max<int64_t>(1, cs.every) + 1) * cs.every : 0;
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
      if (evaluator && cs.offset == 0 && resumed == 0) curve_point(0);
      trainer.train(rank_steps - resumed, [&](const GroupMetrics& m) {
        CandidateOutcome& o = out.outcomes[active[m.group]];
        o.rows.push_back(m);
        o.row_times.push_back(unix_time_s());
        if (callbacks.on_report) callbacks.on_report(active[m.group], m);
        if (evaluator && m.group + 1 == g_count && cs.offset + m.env_steps >= next_point) {
          curve_point(m.env_steps);
          while (next_point <= cs.offset + m.env_steps) next_point += cs.every;
        }
        if (keep_resume_points && m.group + 1 == g_count && m.env_steps >= next_resume &&
            m.env_steps < steps) {
          save_resume_points(m.env_steps);
          while (next_resume <= m.env_steps) next_resume += options.resume_every;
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
    for (const TrainCandidate& c : candidates)
      if (!c.resume_dir.empty()) remove_resume_points(c.resume_dir, {});
    out.save_s += seconds_since(t2);
    return out;
  }
}

std::string train_csv_text(const EnvSpec& spec, const CandidateOutcome& o) {
  std::string csv = train_csv_header(spec, o.losses) + "\n";
  for (size_t r = 0; r < o.rows.size(); ++r) csv += train_csv_row(o.rows[r], o.row_times[r]) + "\n";
  return csv;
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
