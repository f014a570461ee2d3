#include "curriculum/run_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include "curriculum/json_util.h"
#include "curriculum/loop_train.h"
#include "curriculum/prompts.h"
#include "curriculum/run_dir.h"
#include "curriculum/transcript.h"
#include "kernels/reward_kernel.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

// A batch of groups.size() x episodes envs, env i of every group on Rng stream (seed, i).
std::unique_ptr<BatchEnv> rollout_batch(const EnvSpec& spec, ThreadPool& pool,
                                        const std::vector<EnvGroup>& groups, int episodes,
                                        uint64_t seed) {
  const int n = static_cast<int>(groups.size()) * episodes;
  auto batch = std::make_unique<BatchEnv>(
      make_env(spec.name, n), pool, BatchConfig{seed, balanced_block_size(n, pool.threads())});
  batch->set_groups(groups);
  std::vector<RngState> rngs(n);
  for (int i = 0; i < n; ++i) rngs[i] = RngState{seed, static_cast<uint64_t>(i % episodes), 0, 4};
  batch->set_rng_states(rngs);
  return batch;
}

EvalOptions eval_options(const EnvSpec& spec, const RolloutSettings& s) {
  EvalOptions o;
  o.episodes_per_env = 1;
  o.max_steps = rollout_horizon(spec, s);
  o.sample_actions = s.sample_actions;
  o.noise_seed = s.seed;
  return o;
}

// Cut episodes (kCauseRunning) survived the horizon: timeouts.
int episode_cause(const EpisodeRecord& e) {
  return e.cause == kCauseRunning ? static_cast<int>(kCauseTimeout) : static_cast<int>(e.cause);
}

}  // namespace

void check_policy(const EnvSpec& spec, const Policy& p, const std::string& where) {
  const std::string name = where.empty() ? "the policy" : where;
  if (p.env != spec.name)
    throw std::invalid_argument(name + " was trained on '" + p.env + "', not '" + spec.name + "'");
  if (p.obs_dim != spec.obs_dim() || p.action_dim != spec.action_dim)
    throw std::invalid_argument(name + " has obs/action sizes " + std::to_string(p.obs_dim) + "/" +
                                std::to_string(p.action_dim) + ", env '" + spec.name + "' has " +
                                std::to_string(spec.obs_dim()) + "/" +
                                std::to_string(spec.action_dim));
}

bool env_has_success(const EnvSpec& spec) {
  return spec.goal.dim > 0;
}

int rollout_horizon(const EnvSpec& spec, const RolloutSettings& s) {
  return s.horizon > 0 ? std::min(s.horizon, spec.max_episode_steps) : spec.max_episode_steps;
}

GoalRanges rollout_goals(const EnvSpec& spec, const RolloutSettings& s) {
  return s.goals.lo.empty() ? spec.target_ranges() : s.goals;
}

std::vector<CandidateStatistics> evaluate_candidates(const EnvSpec& spec, ThreadPool& pool,
                                                     const std::vector<EvalCandidate>& candidates,
                                                     const RolloutSettings& settings) {
  if (candidates.empty()) return {};
  if (settings.episodes < 1)
    throw std::invalid_argument("evaluation needs at least one episode per candidate");
  const int e = settings.episodes;
  std::vector<EnvGroup> groups;
  std::vector<const Policy*> policies;
  for (const EvalCandidate& c : candidates) {
    check_policy(spec, *c.policy, "candidate " + std::to_string(c.agent) + "'s policy");
    groups.push_back(EnvGroup{e, c.reward, c.goals});
    policies.push_back(c.policy);
  }
  std::unique_ptr<BatchEnv> batch = rollout_batch(spec, pool, groups, e, settings.seed);
  const bool has_success = env_has_success(spec);
  std::vector<StatisticsAccumulator> acc;
  for (size_t g = 0; g < candidates.size(); ++g) acc.emplace_back(spec, has_success);
  const int n = batch->num_envs(), columns = spec.schema.num_columns();
  std::vector<uint8_t> finished(n, 0);
  std::vector<float> row(columns);
  const std::vector<float> view = spec.schema.view_factors();
  auto on_step = [&](const BatchEnv& b) {
    const ColumnStore& state = b.state();
    for (int i = 0; i < n; ++i) {
      if (finished[i]) continue;
      if (b.done(i)) {  // the row already holds the next episode's first state
        finished[i] = 1;
        continue;
      }
      for (int c = 0; c < columns; ++c) row[c] = state.at(c, i) * view[c];
      acc[i / e].add_state(row.data());
    }
  };
  std::vector<EvalResult> results =
      evaluate_policies(*batch, policies, eval_options(spec, settings), on_step);
  const size_t m = spec.metric_names.size();
  std::vector<CandidateStatistics> out;
  for (size_t g = 0; g < candidates.size(); ++g) {
    const EvalResult& r = results[g];
    for (size_t k = 0; k < r.episodes.size(); ++k) {
      const EpisodeRecord& ep = r.episodes[k];
      acc[g].add_episode(ep.length, episode_cause(ep), ep.success,
                         m ? r.metrics.data() + k * m : nullptr);
    }
    out.push_back(acc[g].finish(candidates[g].agent));
  }
  return out;
}

int paper_rollout_steps(const EnvSpec& spec) {
  // METHOD.md: Gym 7000 steps of env 0, humanoid 1000.
  return paper_family(spec) == "gym" ? 7000 : 1000;
}

std::vector<CandidateStatistics> paper_rollout_statistics(
    const EnvSpec& spec, ThreadPool& pool, const std::vector<EvalCandidate>& candidates, int steps,
    uint64_t seed) {
  if (candidates.empty()) return {};
  if (steps < 1) throw std::invalid_argument("a paper rollout needs at least one step");
  std::vector<EnvGroup> groups;
  std::vector<const Policy*> policies;
  for (const EvalCandidate& c : candidates) {
    check_policy(spec, *c.policy, "candidate " + std::to_string(c.agent) + "'s policy");
    groups.push_back(EnvGroup{1, c.reward, c.goals});
    policies.push_back(c.policy);
  }
  std::unique_ptr<BatchEnv> batch = rollout_batch(spec, pool, groups, 1, seed);
  std::vector<StatisticsAccumulator> acc;
  for (size_t g = 0; g < candidates.size(); ++g) acc.emplace_back(spec, false);
  std::vector<float> row(spec.schema.num_columns());
  const std::vector<float> view = spec.schema.view_factors();  // the values reward code saw
  auto on_step = [&](const BatchEnv& b) {
    for (int i = 0; i < b.num_envs(); ++i) {
      for (size_t c = 0; c < row.size(); ++c)
        row[c] = b.state().at(static_cast<int>(c), i) * view[c];
      acc[i].add_state(row.data());
    }
  };
  EvalOptions o;
  o.episodes_per_env = steps;  // never the limit: `steps` is
  o.max_steps = steps;
  std::vector<EvalResult> results = evaluate_policies(*batch, policies, o, on_step);
  std::vector<CandidateStatistics> out;
  const std::vector<float> no_metrics(spec.metric_names.size(), 0.0f);  // cleared below
  for (size_t g = 0; g < candidates.size(); ++g) {
    int ended = 0;
    for (const EpisodeRecord& ep : results[g].episodes)
      if (ep.cause != kCauseRunning) {
        acc[g].add_episode(ep.length, ep.cause, false, no_metrics.data());
        ++ended;
      }
    if (ended == 0) acc[g].add_episode(steps, kCauseTimeout, false, no_metrics.data());
    CandidateStatistics s = acc[g].finish(candidates[g].agent);
    s.terminations.clear();
    s.metrics.clear();
    out.push_back(std::move(s));
  }
  return out;
}

TargetEvaluator::TargetEvaluator(const EnvSpec& spec, ThreadPool& pool, int groups,
                                 const RolloutSettings& settings)
    : spec_(spec), settings_(settings) {
  if (settings.episodes < 1 || groups < 1)
    throw std::invalid_argument("a target-task evaluation needs >= 1 policy and >= 1 episode");
  if (spec.human_reward.empty())
    throw std::invalid_argument("env '" + spec.name + "' has no built-in reward to evaluate with");
  RewardKernel human = builtin_reward_kernel(spec.human_reward);
  std::vector<EnvGroup> g(groups,
                          EnvGroup{settings.episodes, human.fn(), rollout_goals(spec, settings)});
  batch_ = rollout_batch(spec, pool, g, settings.episodes, settings.seed);
  rngs_ = batch_->rng_states();
}

TargetEvaluator::~TargetEvaluator() = default;

std::vector<EvalResult> TargetEvaluator::evaluate(const std::vector<const Policy*>& policies) {
  for (const Policy* p : policies) check_policy(spec_, *p, "");
  batch_->set_rng_states(rngs_);
  return evaluate_policies(*batch_, policies, eval_options(spec_, settings_));
}

namespace {

// The metrics of `episodes` (with their env metrics, EnvSpec::metric_names per episode).
FinalMetrics final_metrics_of(const EnvSpec& spec, const std::vector<EpisodeRecord>& episodes,
                              const std::vector<float>& episode_metrics, int horizon) {
  FinalMetrics f;
  f.env = spec.name;
  f.episodes = static_cast<int>(episodes.size());
  f.horizon = horizon;
  f.has_success = env_has_success(spec);
  std::vector<double> returns, lengths;
  std::vector<int> causes(kFirstEnvCause + spec.termination_causes.size(), 0);
  int successes = 0;
  for (const EpisodeRecord& ep : episodes) {
    returns.push_back(ep.episode_return);
    lengths.push_back(ep.length);
    ++causes[episode_cause(ep)];
    successes += ep.success ? 1 : 0;
  }
  f.episode_return = mean_and_std(returns);
  f.episode_length = mean_and_std(lengths);
  const double e = f.episodes > 0 ? f.episodes : 1;
  f.success_rate = successes / e;
  for (int c = kCauseTimeout; c < static_cast<int>(causes.size()); ++c)
    f.terminations.emplace_back(spec.cause_name(c), causes[c] / e);
  const size_t m = spec.metric_names.size();
  for (size_t j = 0; j < m; ++j) {
    std::vector<double> v;
    for (size_t k = 0; k < episodes.size(); ++k) v.push_back(episode_metrics[k * m + j]);
    f.metrics.emplace_back(spec.metric_names[j], mean_and_std(v));
  }
  return f;
}

}  // namespace

FinalMetrics evaluate_final(const EnvSpec& spec, ThreadPool& pool, const Policy& policy,
                            const RolloutSettings& settings, const std::string& policy_path) {
  return evaluate_final_pooled(spec, pool, {&policy}, settings, {policy_path}, nullptr);
}

FinalMetrics evaluate_final_pooled(const EnvSpec& spec, ThreadPool& pool,
                                   const std::vector<const Policy*>& policies,
                                   const RolloutSettings& settings,
                                   const std::vector<std::string>& policy_paths,
                                   std::vector<FinalMetrics>* each) {
  if (policies.empty()) throw std::invalid_argument("a final evaluation needs >= 1 policy");
  for (size_t i = 0; i < policies.size(); ++i)
    check_policy(spec, *policies[i], i < policy_paths.size() ? policy_paths[i] : "");
  if (settings.episodes < 1)
    throw std::invalid_argument("--episodes must be >= 1 (got " +
                                std::to_string(settings.episodes) + ")");
  if (spec.human_reward.empty())
    throw std::invalid_argument("env '" + spec.name + "' has no built-in reward to evaluate with");
  RewardKernel human = builtin_reward_kernel(spec.human_reward);
  const int horizon = rollout_horizon(spec, settings);
  std::vector<EpisodeRecord> all_episodes;
  std::vector<float> all_metrics;
  if (each) each->clear();
  // One batch per policy on the same seed: every policy meets the same starts and goals.
  for (const Policy* policy : policies) {
    std::unique_ptr<BatchEnv> batch = rollout_batch(
        spec, pool, {EnvGroup{settings.episodes, human.fn(), rollout_goals(spec, settings)}},
        settings.episodes, settings.seed);
    const std::vector<const Policy*> one{policy};
    EvalResult r = evaluate_policies(*batch, one, eval_options(spec, settings))[0];
    if (each) each->push_back(final_metrics_of(spec, r.episodes, r.metrics, horizon));
    all_episodes.insert(all_episodes.end(), r.episodes.begin(), r.episodes.end());
    all_metrics.insert(all_metrics.end(), r.metrics.begin(), r.metrics.end());
  }
  return final_metrics_of(spec, all_episodes, all_metrics, horizon);
}

std::string final_metrics_json(const FinalMetrics& f) {
  rapidjson::StringBuffer b;
  rapidjson::Writer<rapidjson::StringBuffer> w(b);
  auto pair = [&](const MeanStd& m) {
    w.StartArray();
    w.Double(m.mean);
    w.Double(m.std);
    w.EndArray();
  };
  w.StartObject();
  json_key_string(w, "env", f.env);
  w.Key("episodes");
  w.Int(f.episodes);
  w.Key("horizon");
  w.Int(f.horizon);
  w.Key("mean_return");
  pair(f.episode_return);
  w.Key("episode_length");
  pair(f.episode_length);
  if (f.has_success) {
    w.Key("success_rate");
    w.Double(f.success_rate);
  }
  w.Key("terminations");
  w.StartObject();
  for (const auto& [cause, fraction] : f.terminations) {
    w.Key(cause.c_str());
    w.Double(fraction);
  }
  w.EndObject();
  w.Key("metrics");
  w.StartObject();
  for (const auto& [name, m] : f.metrics) {
    w.Key(name.c_str());
    pair(m);
  }
  w.EndObject();
  w.EndObject();
  return std::string(b.GetString(), b.GetSize());
}

FinalMetrics parse_final_metrics(const std::string& json, const std::string& where) {
  rapidjson::Document d;
  json_parse(d, json, where);
  if (!d.IsObject()) throw std::runtime_error(where + ": not a JSON object");
  const rapidjson::Value* f = &d;
  if (auto it = d.FindMember("final"); it != d.MemberEnd()) f = &it->value;
  if (!f->IsObject()) throw std::runtime_error(where + ": \"final\" is not an object");
  auto pair = [&](const rapidjson::Value& v, const std::string& what) {
    if (!v.IsArray() || v.Size() != 2 || !v[0].IsNumber() || !v[1].IsNumber())
      throw std::runtime_error(where + ": " + what + " is not [mean, std]");
    return MeanStd{v[0].GetDouble(), v[1].GetDouble()};
  };
  FinalMetrics m;
  m.env = json_get_string(*f, "env", where, "");
  m.episodes = static_cast<int>(json_get_int(*f, "episodes", where, 0));
  m.horizon = static_cast<int>(json_get_int(*f, "horizon", where, 0));
  m.episode_return = pair(json_require(*f, "mean_return", where), "mean_return");
  m.episode_length = pair(json_require(*f, "episode_length", where), "episode_length");
  if (auto it = f->FindMember("success_rate"); it != f->MemberEnd()) {
    m.has_success = true;
    m.success_rate = json_get_double(*f, "success_rate", where, 0);
  }
  if (auto it = f->FindMember("terminations"); it != f->MemberEnd() && it->value.IsObject())
    for (const auto& t : it->value.GetObject())
      m.terminations.emplace_back(t.name.GetString(), t.value.IsNumber() ? t.value.GetDouble() : 0);
  if (auto it = f->FindMember("metrics"); it != f->MemberEnd() && it->value.IsObject())
    for (const auto& t : it->value.GetObject())
      m.metrics.emplace_back(t.name.GetString(), pair(t.value, t.name.GetString()));
  return m;
}

std::string final_metrics_text(const FinalMetrics& f) {
  auto ms = [](const MeanStd& m) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.4g \xC2\xB1 %.3g", m.mean, m.std);
    return std::string(buf);
  };
  std::string s =
      "mean return " + ms(f.episode_return) + ", episode length " + ms(f.episode_length) + " steps";
  if (f.has_success) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f%%", 100 * f.success_rate);
    s += ", success " + std::string(buf);
  }
  for (const auto& [name, m] : f.metrics) s += ", " + name + " " + ms(m);
  s += " (" + std::to_string(f.episodes) + " episodes)";
  return s;
}

std::string run_metrics_json(const RunMetricsRecord& r) {
  const RunConfig& c = *r.config;
  rapidjson::Document d(rapidjson::kObjectType);
  auto& a = d.GetAllocator();
  auto str = [&](const std::string& s) { return rapidjson::Value(s.c_str(), a); };
  d.AddMember("env", str(c.env), a);
  d.AddMember("method", str(method_name(c.method)), a);
  d.AddMember("llm", str(r.llm_label), a);
  d.AddMember("algo", str(c.algo ? algo_name(*c.algo) : ""), a);
  d.AddMember("seed", rapidjson::Value(static_cast<uint64_t>(c.seed)), a);
  d.AddMember("samples", c.samples.value_or(0), a);
  d.AddMember("num_envs", c.num_envs, a);
  rapidjson::Value subtasks(rapidjson::kArrayType);
  int64_t lineage = 0, total = 0;
  for (int n = 1; n <= static_cast<int>(r.curriculum->size()); ++n) {
    rapidjson::Value s(rapidjson::kObjectType);
    const SubtaskProgress& sp = r.progress->subtasks[n - 1];
    s.AddMember("subtask", n, a);
    s.AddMember("name", str((*r.curriculum)[n - 1].name), a);
    s.AddMember("chosen", sp.chosen, a);
    rapidjson::Value failed(rapidjson::kArrayType);
    int trained = 0;
    for (size_t k = 0; k < sp.candidates.size(); ++k) {
      if (sp.candidates[k].state == CandidateState::kFailed)
        failed.PushBack(static_cast<int>(k) + 1, a);
      else
        ++trained;
    }
    s.AddMember("failed", failed, a);
    const int64_t steps = r.steps_per_candidate[n - 1];
    s.AddMember("env_steps_per_candidate", static_cast<int64_t>(steps), a);
    lineage += steps;
    total += steps * trained;
    subtasks.PushBack(s, a);
  }
  d.AddMember("subtasks", subtasks, a);
  d.AddMember("env_steps_chosen_lineage", static_cast<int64_t>(lineage), a);
  d.AddMember("env_steps_all_candidates", static_cast<int64_t>(total), a);
  Usage usage;
  int64_t failed_exchanges = 0;
  for (const TranscriptRecord& t : *r.transcript) {
    usage += t.usage;
    failed_exchanges += t.error.empty() ? 0 : 1;
  }
  rapidjson::Value llm(rapidjson::kObjectType);
  llm.AddMember("exchanges", static_cast<int64_t>(r.transcript->size()), a);
  llm.AddMember("failed_exchanges", static_cast<int64_t>(failed_exchanges), a);
  llm.AddMember("prompt_tokens", static_cast<int64_t>(usage.prompt_tokens), a);
  llm.AddMember("completion_tokens", static_cast<int64_t>(usage.completion_tokens), a);
  d.AddMember("llm_usage", llm, a);
  d.AddMember("policy", str(r.policy), a);
  rapidjson::Document f;
  json_parse(f, final_metrics_json(*r.final), "final metrics");
  rapidjson::Value fv(f, a);
  d.AddMember("final", fv, a);
  if (!r.samples.empty()) {
    rapidjson::Value list(rapidjson::kArrayType);
    for (const auto& [agent, m] : r.samples) {
      rapidjson::Document one;
      json_parse(one, final_metrics_json(m), "sample final metrics");
      rapidjson::Value item(rapidjson::kObjectType);
      item.AddMember("candidate", agent, a);
      item.AddMember("final", rapidjson::Value(one, a), a);
      list.PushBack(item, a);
    }
    d.AddMember("final_pooled_over_samples", list, a);
  }
  rapidjson::StringBuffer b;
  rapidjson::PrettyWriter<rapidjson::StringBuffer> w(b);
  d.Accept(w);
  return std::string(b.GetString(), b.GetSize()) + "\n";
}

double LoopTiming::overhead_share() const {
  double work = total - llm;
  return work > 0 ? std::max(0.0, work - train) / work : 0.0;
}

std::string timing_json(const LoopTiming& t, int threads, bool resumed,
                        const std::string& finished) {
  rapidjson::StringBuffer b;
  rapidjson::PrettyWriter<rapidjson::StringBuffer> w(b);
  auto num = [&](const char* k, double v) {
    w.Key(k);
    w.Double(v);
  };
  w.StartObject();
  w.Key("resumed");
  w.Bool(resumed);
  json_key_string(w, "finished", finished);
  w.Key("threads");
  w.Int(threads);
  num("total_s", t.total);
  num("llm_s", t.llm);
  num("prompt_parse_s", t.prompt_parse);
  num("compile_s", t.compile);
  num("train_s", t.train);
  num("train_setup_s", t.train_setup);
  num("eval_s", t.eval);
  num("other_s", t.other);
  w.Key("train_env_steps");
  w.Int64(t.train_env_steps);
  num("train_steps_per_s", t.train > 0 ? t.train_env_steps / t.train : 0.0);
  num("overhead_share", t.overhead_share());
  w.EndObject();
  return std::string(b.GetString(), b.GetSize()) + "\n";
}

}  // namespace curricullm
