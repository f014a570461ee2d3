#include "learners/learner.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <stdexcept>

#include "core/cluster.h"
#include "core/io.h"

namespace curricullm {

std::array<uint64_t, 4> rng_words(const Rng& rng) {
  const RngState& st = rng.state();
  return {st.seed, st.stream, st.counter, st.index};
}

Rng rng_from_words(const uint64_t* v, const CheckpointFields& f, const std::string& name) {
  if (v[3] > 4) f.fail("field '" + name + "' is not an Rng state");
  return Rng(RngState{v[0], v[1], v[2], static_cast<uint32_t>(v[3])});
}

void persist(CheckpointFields& f, const std::string& name, Rng& rng) {
  std::array<uint64_t, 4> v = rng_words(rng);
  f.array(name, std::span<uint64_t>(v));
  if (f.loading()) rng = rng_from_words(v.data(), f, name);
}

void write_learner_header(CheckpointWriter& w, Algo algo, const EnvSpec& spec) {
  w.put_string("learner.algo", algo_name(algo));
  w.put_string("learner.env", spec.name);
  w.put_value<int32_t>("learner.obs_dim", spec.obs_dim());
  w.put_value<int32_t>("learner.action_dim", spec.action_dim);
}

void check_learner_header(const CheckpointReader& r, Algo algo, const EnvSpec& spec) {
  if (!r.has("learner.algo")) r.fail("not a learner checkpoint (no 'learner.algo' field)");
  std::string got = r.get_string("learner.algo");
  if (got != algo_name(algo)) r.fail("holds a " + got + " learner, expected " + algo_name(algo));
  int obs = r.get_value<int32_t>("learner.obs_dim"),
      act = r.get_value<int32_t>("learner.action_dim");
  if (obs != spec.obs_dim() || act != spec.action_dim)
    r.fail("trained on '" + r.get_string("learner.env") + "' (obs " + std::to_string(obs) +
           ", actions " + std::to_string(act) + "), not on '" + spec.name + "' (obs " +
           std::to_string(spec.obs_dim()) + ", actions " + std::to_string(spec.action_dim) + ")");
}

ShardLayout make_shard_layout(const std::string& who, int shards, const ShardPlacement& placement,
                              int n) {
  ShardLayout l;
  l.shards = shards;
  l.first = placement.first_shard;
  l.local = placement.local_shards > 0 ? placement.local_shards : shards;
  if (shards < 1 || shards > kMaxFixedPointTerms)
    throw std::invalid_argument(who + ": shards must be 1 to " +
                                std::to_string(kMaxFixedPointTerms) + " (got " +
                                std::to_string(shards) + ")");
  if (l.first < 0 || l.local < 1 || l.first + l.local > shards)
    throw std::invalid_argument(who + ": shards [" + std::to_string(l.first) + ", " +
                                std::to_string(l.first + l.local) + ") of " +
                                std::to_string(shards) + " do not exist");
  if (n % l.local != 0)
    throw std::invalid_argument(who + ": " + std::to_string(n) + " envs do not split into " +
                                std::to_string(l.local) + " equal shards");
  l.shard_envs = n / l.local;
  l.collective = l.local < shards;
  if (l.collective && cluster_size() * l.local != shards)
    throw std::invalid_argument(who + ": " + std::to_string(l.local) + " shards on each of " +
                                std::to_string(cluster_size()) + " ranks is not " +
                                std::to_string(shards) + " shards");
  return l;
}

RankShare rank_share(const std::string& who, int shards, int num_envs) {
  RankShare share;
  share.ranks = cluster_size();
  share.shards = shards > 0 ? shards : share.ranks;
  if (share.shards % share.ranks != 0)
    throw std::invalid_argument(who + ": --shards " + std::to_string(share.shards) +
                                " does not split over " + std::to_string(share.ranks) +
                                " ranks (give a multiple of the rank count)");
  if (num_envs % share.shards != 0)
    throw std::invalid_argument(who + ": --num-envs " + std::to_string(num_envs) +
                                " does not split into " + std::to_string(share.shards) +
                                " equal shards");
  share.envs = num_envs / share.ranks;
  if (share.ranks == 1) return share;  // all shards, placement {0, 0}
  share.first_env = static_cast<uint64_t>(cluster_rank()) * share.envs;
  const int per_rank = share.shards / share.ranks;
  share.placement = {cluster_rank() * per_rank, per_rank};
  return share;
}

std::vector<RngState> env_stream_states(uint64_t seed, uint64_t first_env, int count) {
  std::vector<RngState> states(static_cast<size_t>(count));
  for (int j = 0; j < count; ++j) states[j] = RngState{seed, first_env + j, 0, 4};
  return states;
}

uint64_t shard_stream(int group, int g) {
  return kLearnerStreamBase + static_cast<uint64_t>(group) + (static_cast<uint64_t>(g) << 32);
}

const std::vector<double>& gather_shards(const ShardLayout& layout, const std::vector<double>& mine,
                                         std::vector<double>& all) {
  if (!layout.collective) return mine;
  allgather(mine.data(), mine.size(), all);
  return all;
}

void ShardedMoments::init(int obs_dim, int local_shards) {
  mine.reserve((1 + 2 * static_cast<size_t>(obs_dim)) * local_shards);
  batch.init(obs_dim, true);
}

void update_normalizer_sharded(ObsNormalizer& normalizer, const float* obs,
                               const ShardLayout& layout, ShardedMoments& s) {
  const int d = normalizer.dim;
  const size_t width = 1 + 2 * static_cast<size_t>(d);
  s.mine.assign(width * layout.local, 0.0);
  for (int j = 0; j < layout.local; ++j) {
    double* m = s.mine.data() + width * j;
    m[0] = layout.shard_envs;
    batch_moments(obs + static_cast<size_t>(j) * layout.shard_envs * d, layout.shard_envs, d, d,
                  m + 1, m + 1 + d);
  }
  const std::vector<double>& all = gather_shards(layout, s.mine, s.all);
  // The S batches folded into one, which then joins the running statistics.
  s.batch.count = 0;
  std::fill(s.batch.mean.begin(), s.batch.mean.end(), 0.0);
  std::fill(s.batch.m2.begin(), s.batch.m2.end(), 0.0);
  for (int g = 0; g < layout.shards; ++g) {
    const double* m = all.data() + width * g;
    s.batch.merge(m[0], m + 1, m + 1 + d);
  }
  normalizer.merge(s.batch.count, s.batch.mean.data(), s.batch.m2.data());
  normalizer.refresh();
}

std::vector<std::string> gather_shard_bytes(const ShardLayout& layout,
                                            const std::vector<std::string>& mine) {
  if (!layout.collective) return mine;
  // One message per rank: its shards' byte counts, then their bytes.
  std::string packed;
  for (const std::string& b : mine) {
    const uint64_t size = b.size();
    packed.append(reinterpret_cast<const char*>(&size), sizeof size);
  }
  for (const std::string& b : mine) packed += b;
  std::vector<std::string> out;
  for (const std::string& part : gather(packed)) {
    size_t at = static_cast<size_t>(layout.local) * sizeof(uint64_t);
    for (int j = 0; j < layout.local; ++j) {
      uint64_t size = 0;
      std::memcpy(&size, part.data() + j * sizeof(uint64_t), sizeof size);
      out.push_back(part.substr(at, size));
      at += size;
    }
  }
  return out;
}

void check_ranks_agree(std::initializer_list<std::pair<const void*, size_t>> blocks) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (const auto& [data, bytes] : blocks) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t k = 0; k < bytes; ++k) h = (h ^ p[k]) * 1099511628211ull;
  }
  const double mine[2] = {static_cast<double>(h >> 32), static_cast<double>(h & 0xffffffffu)};
  std::vector<double> all;
  allgather(mine, 2, all);
  for (int r = 1; r < cluster_size(); ++r)
    if (all[2 * r] != all[0] || all[2 * r + 1] != all[1])
      throw ClusterError("data-parallel ranks diverged: rank " + std::to_string(r) +
                         "'s parameters differ from rank 0's");
}

void save_learner_checkpoint(const std::string& path, Algo algo, const EnvSpec& spec,
                             const Policy& policy,
                             const std::function<void(CheckpointFields&)>& fields,
                             bool collective) {
  CheckpointWriter w;
  write_learner_header(w, algo, spec);
  policy.save(w);
  CheckpointFields f(w);
  fields(f);
  if (!collective || cluster_root()) w.save(path);
}

std::string read_checkpoint_bytes_everywhere(const std::string& path) {
  // The first byte says whether rank 0 could read the file; the rest is the file or the error.
  std::string message;
  if (cluster_root()) {
    try {
      message = "1" + read_file(path);
    } catch (const std::exception& e) {
      message = std::string("0") + e.what();
    }
  }
  broadcast(message);
  if (message.empty() || message[0] != '1') throw CheckpointError(message.substr(1));
  return message.substr(1);
}

void load_learner_checkpoint(const std::string& path, Algo algo, const EnvSpec& spec,
                             const std::function<void(CheckpointFields&)>& fields,
                             bool collective) {
  std::optional<CheckpointReader> reader;
  if (collective && cluster_size() > 1)
    reader.emplace(path, read_checkpoint_bytes_everywhere(path));
  else
    reader.emplace(path);
  check_learner_header(*reader, algo, spec);
  CheckpointFields f(*reader);
  fields(f);
}

namespace {

// The policy's checkpoint fields, "policy.*", in file order: the one list save and load walk.
void policy_fields(CheckpointFields& f, Policy& p) {
  std::string kind = algo_name(p.algo);
  f.text("policy.algo", kind);
  if (f.loading()) {
    const std::optional<Algo> algo = parse_algo(kind);
    if (!algo) f.fail("unknown policy kind '" + kind + "'");
    p.algo = *algo;
  }
  f.text("policy.env", p.env);
  f.value("policy.obs_dim", p.obs_dim);
  f.value("policy.action_dim", p.action_dim);
  persist_architecture(f, "policy", "policy", p.actor);
  if (f.loading()) {
    const int want_out = p.algo == Algo::kSac ? 2 * p.action_dim : p.action_dim;
    if (p.actor.in_dim() != p.obs_dim || p.actor.out_dim() != want_out)
      f.fail("policy network " + p.actor.describe() + " does not fit obs " +
             std::to_string(p.obs_dim) + " / actions " + std::to_string(p.action_dim));
    p.params.assign(p.actor.num_params(), 0.0f);
    p.normalizer.init(p.obs_dim, false);
  }
  f.vector("policy.params", p.params);
  persist(f, "policy.norm", p.normalizer);
  // Optional (PPO's log-std): written when the policy has one, read when the file has it.
  if (f.loading() ? f.has("policy.log_std") : !p.log_std.empty()) {
    if (f.loading()) {
      if (p.algo != Algo::kPpo) f.fail("a " + kind + " policy holds no policy.log_std");
      p.log_std.assign(p.action_dim, 0.0f);
    }
    f.vector("policy.log_std", p.log_std);
  }
  if (f.loading()) {
    // A diverged training's weights pass the checksum; refused here by name rather than as a
    // NaN action deep inside a rollout.
    auto check_finite = [&f](const char* field, auto begin, auto end) {
      for (auto it = begin; it != end; ++it)
        if (!std::isfinite(*it))
          f.fail(std::string("field '") + field + "' holds a non-finite value at index " +
                 std::to_string(it - begin) + " (a diverged training?)");
    };
    check_finite("policy.params", p.params.begin(), p.params.end());
    check_finite("policy.norm.count", &p.normalizer.count, &p.normalizer.count + 1);
    check_finite("policy.norm.mean", p.normalizer.mean.begin(), p.normalizer.mean.end());
    check_finite("policy.norm.m2", p.normalizer.m2.begin(), p.normalizer.m2.end());
    check_finite("policy.log_std", p.log_std.begin(), p.log_std.end());
  }
}

}  // namespace

void Policy::save(CheckpointWriter& w) const {
  CheckpointFields f(w);  // writing leaves the policy as it is
  policy_fields(f, const_cast<Policy&>(*this));
}

Policy Policy::load(const CheckpointReader& r) {
  Policy p;
  CheckpointFields f(r);
  policy_fields(f, p);
  // A PPO learner file from before policy.log_std: its parameters are PpoLearner's layout
  // (actor, critic, log-std), taken only when they begin with this policy's actor.
  if (p.algo == Algo::kPpo && p.log_std.empty() && r.has("ppo.params")) {
    FloatBuffer all(r.count<float>("ppo.params"));
    r.get("ppo.params", std::span<float>(all));
    const size_t actor = p.params.size(), a_dim = static_cast<size_t>(p.action_dim);
    if (all.size() >= actor + a_dim && std::equal(p.params.begin(), p.params.end(), all.begin())) {
      p.log_std.assign(all.end() - p.action_dim, all.end());
      for (float v : p.log_std)
        if (!std::isfinite(v)) f.fail("field 'ppo.params' holds a non-finite log-std");
    }
  }
  return p;
}

Policy make_policy(Algo algo, const EnvSpec& spec, const Mlp& actor, const float* params,
                   const ObsNormalizer& normalizer, const float* log_std) {
  Policy p;
  p.algo = algo;
  p.env = spec.name;
  p.obs_dim = spec.obs_dim();
  p.action_dim = spec.action_dim;
  p.actor = actor;
  p.params.assign(params, params + actor.num_params());
  p.normalizer = normalizer;
  if (log_std) p.log_std.assign(log_std, log_std + spec.action_dim);
  return p;
}

Policy load_policy(const std::string& path) {
  return Policy::load(CheckpointReader(path));
}

PolicyRunner::PolicyRunner(const Policy& policy, int max_batch) : policy_(policy) {
  max_batch = std::clamp(max_batch, 1, 512);  // chunks: cache-sized, GEMM blocks on the stack
  ws_.resize(policy.actor, max_batch);
  input_.assign(static_cast<size_t>(policy.obs_dim) * max_batch, 0.0f);
}

void PolicyRunner::act(const float* obs, int n, int stride, float* actions) {
  run(obs, n, stride, nullptr, actions);
}

void PolicyRunner::sample(const float* obs, int n, int stride, Rng* rngs, float* actions) {
  if (!policy_.can_sample()) throw std::invalid_argument(kPolicyCannotSample);
  run(obs, n, stride, rngs, actions);
}

void PolicyRunner::run(const float* obs, int n, int stride, Rng* rngs, float* actions) {
  const int a_dim = policy_.action_dim, out_dim = policy_.actor.out_dim();
  const bool sac = policy_.algo == Algo::kSac;
  for (int start = 0; start < n; start += ws_.max_batch) {
    int c = std::min(ws_.max_batch, n - start);
    policy_.normalizer.normalize(obs + static_cast<size_t>(start) * stride, c, stride,
                                 input_.data());
    const float* out = mlp_forward(policy_.actor, policy_.params.data(), input_.data(), c, ws_);
    for (int j = 0; j < c; ++j) {
      const float* row = out + static_cast<size_t>(j) * out_dim;
      float* a = actions + static_cast<size_t>(start + j) * a_dim;
      for (int k = 0; k < a_dim; ++k) {
        float u = row[k];
        if (rngs) {
          const float log_std =
              sac ? std::clamp(row[a_dim + k], kSacLogStdMin, kSacLogStdMax) : policy_.log_std[k];
          u += std::exp(log_std) * rngs[start + j].normal();
        }
        a[k] = sac ? std::tanh(u) : u;
      }
    }
  }
}

std::vector<EvalResult> evaluate_policies(BatchEnv& batch, std::span<const Policy* const> policies,
                                          const EvalOptions& options,
                                          const std::function<void(const BatchEnv&)>& on_step) {
  const int groups = batch.num_groups();
  if (static_cast<int>(policies.size()) != groups)
    throw std::invalid_argument("evaluate_policies: " + std::to_string(policies.size()) +
                                " policies for " + std::to_string(groups) + " env groups");
  const EnvSpec& spec = batch.spec();
  for (const Policy* p : policies)
    if (!p || p->obs_dim != spec.obs_dim() || p->action_dim != spec.action_dim)
      throw std::invalid_argument("evaluate_policies: a policy does not fit env '" + spec.name +
                                  "'");
  const int n = batch.num_envs(), a_dim = spec.action_dim, o_dim = spec.obs_dim();
  const size_t m = spec.metric_names.size();
  std::vector<std::unique_ptr<PolicyRunner>> runners;
  for (int g = 0; g < groups; ++g) {
    runners.push_back(std::make_unique<PolicyRunner>(*policies[g], batch.group(g).num_envs));
    if (options.sample_actions && !policies[g]->can_sample())
      throw std::invalid_argument(kPolicyCannotSample);
  }
  std::vector<Rng> noise;  // per env, keyed by its index within its group (as its env stream)
  if (options.sample_actions)
    for (int i = 0; i < n; ++i)
      noise.emplace_back(
          options.noise_seed,
          kEvalNoiseStreamBase + static_cast<uint64_t>(i - batch.group_begin(batch.group_of(i))));
  std::vector<EvalResult> results(groups);
  std::vector<int> recorded(n, 0);
  std::vector<float> actions(static_cast<size_t>(n) * a_dim, 0.0f);
  auto record = [&](int env, const EpisodeRecord& ep, const float* metrics) {
    EvalResult& r = results[batch.group_of(env)];
    r.episodes.push_back(ep);
    r.metrics.insert(r.metrics.end(), metrics, metrics + m);
    ++recorded[env];
  };
  batch.reset();
  for (int step = 0;; ++step) {
    bool all = std::all_of(recorded.begin(), recorded.end(),
                           [&](int c) { return c >= options.episodes_per_env; });
    if (all || (options.max_steps > 0 && step >= options.max_steps)) break;
    for (int g = 0; g < groups; ++g) {
      int b = batch.group_begin(g);
      const float* obs = batch.obs() + static_cast<size_t>(b) * o_dim;
      float* out = actions.data() + static_cast<size_t>(b) * a_dim;
      if (options.sample_actions)
        runners[g]->sample(obs, batch.group(g).num_envs, o_dim, noise.data() + b, out);
      else
        runners[g]->act(obs, batch.group(g).num_envs, o_dim, out);
    }
    batch.step(actions);
    if (on_step) on_step(batch);
    for (int i = 0; i < n; ++i)
      if (batch.done(i) && recorded[i] < options.episodes_per_env)
        record(i, batch.last_episode(i), batch.last_metrics(i));
  }
  if (options.max_steps > 0) {
    std::vector<float> partial(m);
    for (int i = 0; i < n; ++i)
      if (recorded[i] < options.episodes_per_env && batch.episode_length()[i] > 0) {
        EpisodeRecord ep{batch.episode_return()[i], batch.episode_length()[i], kCauseRunning,
                         static_cast<bool>(batch.success()[i]), false};
        if (m) batch.instances().episode_metrics(i, partial.data());
        record(i, ep, partial.data());
      }
  }
  for (EvalResult& r : results) {
    r.mean_metrics.assign(m, 0.0);
    size_t e = r.episodes.size();
    if (e == 0) continue;
    for (size_t k = 0; k < e; ++k) {
      r.mean_return += r.episodes[k].episode_return;
      r.mean_length += r.episodes[k].length;
      r.success_rate += r.episodes[k].success ? 1 : 0;
      for (size_t j = 0; j < m; ++j) r.mean_metrics[j] += r.metrics[k * m + j];
    }
    r.mean_return /= e, r.mean_length /= e, r.success_rate /= e;
    for (double& v : r.mean_metrics) v /= e;
  }
  return results;
}

EvalResult evaluate_policy(BatchEnv& batch, const Policy& policy, const EvalOptions& options) {
  std::vector<const Policy*> ps(batch.num_groups(), &policy);
  std::vector<EvalResult> per_group = evaluate_policies(batch, ps, options);
  if (per_group.size() == 1) return per_group[0];
  EvalResult all;  // every group ran the same policy: pool their episodes
  const size_t m = batch.spec().metric_names.size();
  all.mean_metrics.assign(m, 0.0);
  for (const EvalResult& r : per_group) {
    all.episodes.insert(all.episodes.end(), r.episodes.begin(), r.episodes.end());
    all.metrics.insert(all.metrics.end(), r.metrics.begin(), r.metrics.end());
  }
  const size_t e = all.episodes.size();
  for (size_t k = 0; k < e; ++k) {
    all.mean_return += all.episodes[k].episode_return / e;
    all.mean_length += static_cast<double>(all.episodes[k].length) / e;
    all.success_rate += (all.episodes[k].success ? 1.0 : 0.0) / e;
    for (size_t j = 0; j < m; ++j) all.mean_metrics[j] += all.metrics[k * m + j] / e;
  }
  return all;
}

}  // namespace curricullm
