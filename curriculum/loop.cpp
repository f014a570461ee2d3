#include "curriculum/loop.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "core/clock.h"
#include "core/cluster.h"
#include "core/io.h"
#include "core/text.h"
#include "curriculum/budgets.h"
#include "curriculum/builtin_designer.h"
#include "curriculum/busy_clock.h"
#include "curriculum/json_util.h"
#include "curriculum/llm_backends.h"
#include "curriculum/prompts.h"
#include "curriculum/repair.h"
#include "curriculum/replay_client.h"
#include "curriculum/report.h"
#include "curriculum/run_config.h"
#include "curriculum/run_events.h"
#include "curriculum/scale_out.h"
#include "curriculum/text_util.h"
#include "curriculum/transcript.h"
#include "kernels/builtin_kernels.h"
#include "kernels/reward_kernel.h"
#include "learners/ppo.h"
#include "learners/sac.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

using steady = SteadyClock;

std::string iso_now() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Step 1's request: the first one a run asks.
ChatRequest curriculum_request(const EnvSpec& spec, const RunConfig& c) {
  return make_request(curriculum_prompt(spec, c.max_tasks, c.protocol), c.model, c.temperature, 1,
                      {"curriculum", 0, 0, 0});
}

// A replay transcript recorded for another env or configuration is refused before the run
// directory is created: its curriculum request (the first of the run) must be one it recorded.
// So is one that does not read, for every method that asks an LLM.
void check_replay_fits(const RunConfig& c) {
  if (!method_uses_llm(c.method) || c.llm.rfind("replay:", 0) != 0) return;
  const std::string path = c.llm.substr(7);
  std::string why;
  try {
    ReplayClient replay = ReplayClient::from_file(path);
    if (c.method != Method::kCurricullm) return;
    const EnvSpec spec = protocol_env_spec(find_env_spec(c.env), c.protocol);
    why = replay.mismatch(curriculum_request(spec, c));
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();  // most start with the file's name and line
    throw std::invalid_argument("--llm replay:" +
                                (what.rfind(path, 0) == 0 ? what : path + ": " + what));
  }
  if (!why.empty()) throw std::invalid_argument(why);
}

// ---------------------------------------------------------------------------------------------
// The loop
// ---------------------------------------------------------------------------------------------

class Loop {
 public:
  Loop(const LoopOptions& options, RunDir dir)
      : options_(options),
        dir_(std::move(dir)),
        config_(dir_.config()),
        spec_(protocol_env_spec(find_env_spec(config_.env), config_.protocol)),
        pool_(options.threads >= 0 ? options.threads : config_.threads),
        ranks_per_candidate_(
            choose_ranks_per_candidate(options.ranks_per_candidate, cluster_world_size(),
                                       config_.samples.value_or(1), std::max(1, config_.shards))) {
    if (method_uses_llm(config_.method)) {
      LlmBackendOptions bo;
      bo.model = config_.model;
      bo.seed = config_.seed;
      bo.max_tasks = config_.max_tasks;
      bo.timeout_s = options_.llm_timeout_s;
      bo.tries = options_.llm_tries;
      bo.log = [this](const std::string& line) { log(line); };
      backend_ = make_llm_client(config_.llm, spec_, bo);
    }
    llm_ = std::make_unique<RunLlm>(backend_.get(), dir_.transcript_path(), llm_clock_,
                                    [this](const std::string& line) { log(line); });
  }

  Protocol protocol() const { return config_.protocol; }

  LoopResult run(bool resumed) {
    steady::time_point start = steady::now();
    LoopResult result;
    result.resumed = resumed;
    RunProgress p = dir_.progress();
    if (p.final_done) {
      result.already_complete = true;
      log("run " + dir_.root() + " is already complete");
    } else {
      if (resumed) log(resume_summary(p));
      if (protocol() == Protocol::kPaper)
        log("protocol paper (" + paper_family(spec_) +
            " family): the official code's prompt rules, agents numbered from 0 and their "
            "statistics from one rollout of " +
            std::to_string(paper_rollout_steps(spec_)) +
            " steps each, the official goal space, normalisation scales, K and HER start");
      if (protocol() == Protocol::kPaper) {
        if (std::string shortfall = paper_budget_shortfall(config_); !shortfall.empty())
          log("protocol paper: this run is below the paper's budget: " + shortfall +
              " (`curricullm experiment --protocol paper` runs the paper's budget)");
      }
      if (!p.curriculum_done) make_curriculum();
      curriculum_ = dir_.read_curriculum();
      check_progress_matches_curriculum();
      const int count = static_cast<int>(curriculum_.size());
      write_run_events(dir_);
      for (int n = dir_.progress().next_subtask(); n <= count; ++n) run_subtask(n);
      finish();
    }
    curriculum_ = dir_.read_curriculum();
    for (int n = 1; n <= static_cast<int>(curriculum_.size()); ++n)
      result.decisions.push_back(dir_.read_decision(n));
    result.final = parse_final_metrics(read_file(dir_.metrics_path()), dir_.metrics_path());
    write_run_events(dir_);  // this and the rest count as `other`
    write_report(dir_.root());
    timing_.total = seconds_since(start);
    timing_.llm = llm_clock_.seconds();
    timing_.compile = compile_clock_.seconds();
    timing_.other =
        std::max(0.0, timing_.total - timing_.llm - timing_.prompt_parse - timing_.compile -
                          timing_.train - timing_.train_setup - timing_.eval);
    // A finished run's timing.json describes the process that did the work; keep it.
    if (!result.already_complete || !file_exists(dir_.root() + "/timing.json"))
      write_timing(resumed);
    result.dir = dir_.root();
    result.config = config_;
    result.llm_label = llm_->label();
    result.curriculum = curriculum_;
    result.timing = timing_;
    return result;
  }

 private:
  void log(const std::string& line) {
    if (options_.log) options_.log(line);
  }

  void kill_point(const std::string& point) {
    if (!options_.kill_at.empty() && options_.kill_at == point) {
      log("test hook: kill -9 at " + point);
      std::raise(SIGKILL);
    }
  }

  int subtask_count() const { return static_cast<int>(curriculum_.size()); }

  // progress.json against curriculum.json and config.json: a mismatch (a hand-edited file, or a
  // crash between two writes of an older version) is a clear error naming the files.
  void check_progress_matches_curriculum() const {
    const RunProgress p = dir_.progress();
    const std::string progress = dir_.root() + "/progress.json";
    if (p.subtasks.size() != curriculum_.size())
      throw std::runtime_error(progress + " lists " + std::to_string(p.subtasks.size()) +
                               " subtask(s), " + dir_.root() + "/curriculum.json " +
                               std::to_string(curriculum_.size()) +
                               ": the run directory is inconsistent and cannot be resumed");
    for (size_t n = 0; n < p.subtasks.size(); ++n) {
      const SubtaskProgress& sp = p.subtasks[n];
      if (static_cast<int>(sp.candidates.size()) != *config_.samples)
        throw std::runtime_error(progress + ": subtask " + std::to_string(n + 1) + " lists " +
                                 std::to_string(sp.candidates.size()) + " candidate(s), " +
                                 dir_.root() + "/config.json has samples " +
                                 std::to_string(*config_.samples) +
                                 ": the run directory is inconsistent and cannot be resumed");
      if (sp.chosen < 0 || sp.chosen > static_cast<int>(sp.candidates.size()))
        throw std::runtime_error(progress + ": subtask " + std::to_string(n + 1) +
                                 " chose candidate " + std::to_string(sp.chosen) + " of " +
                                 std::to_string(sp.candidates.size()));
    }
  }
  bool builtin_candidate() const { return !method_uses_llm(config_.method); }
  // The paper's Gym zero-shot baseline: K samples trained independently, no pick; every sample
  // is a result (the final evaluation pools them).
  bool independent_samples() const {
    return config_.method == Method::kZeroshot && protocol() == Protocol::kPaper &&
           paper_family(spec_) == "gym";
  }

  std::string resume_summary(const RunProgress& p) const {
    std::string s = "resuming " + dir_.root() + ": ";
    if (!p.curriculum_done) return s + "the curriculum is not done yet";
    int n = p.next_subtask();
    s += std::to_string(n - 1) + " of " + std::to_string(p.subtasks.size()) + " subtasks decided";
    if (n <= static_cast<int>(p.subtasks.size())) {
      std::map<std::string, int> states;
      for (const CandidateProgress& c : p.subtasks[n - 1].candidates)
        ++states[candidate_state_name(c.state)];
      std::string parts;
      for (const auto& [name, count] : states)
        parts += (parts.empty() ? "" : ", ") + std::to_string(count) + " " + name;
      s += "; subtask " + std::to_string(n) + " candidates: " + parts;
    }
    return s;
  }

  // --- curriculum --------------------------------------------------------------------------

  void make_curriculum() {
    std::vector<Subtask> subtasks;
    if (config_.method == Method::kCurricullm) {
      steady::time_point t0 = steady::now();
      const double llm0 = llm_clock_.seconds();
      ChatRequest request = curriculum_request(spec_, config_);
      CurriculumLimits limits{config_.max_tasks};
      ReplyParser<std::vector<Subtask>> parse = [limits](const std::string& reply) {
        return parse_curriculum(reply, limits);
      };
      Repaired<std::vector<Subtask>> r =
          ask_with_repair<std::vector<Subtask>>(*llm_, request, parse, config_.max_parse_tries);
      if (!r.value)
        throw std::runtime_error("the curriculum reply did not parse after " +
                                 std::to_string(config_.max_parse_tries) + " tries: " + r.error);
      subtasks = *r.value;
      timing_.prompt_parse += seconds_since(t0) - (llm_clock_.seconds() - llm0);
    } else {
      std::string reason =
          "The " + method_name(config_.method) + " baseline trains on the target task only";
      const GoalRanges trained = baseline_goals(), target = spec_.target_ranges();
      if (trained.lo != target.lo || trained.hi != target.hi) {
        std::string ranges = format_goal_block(spec_, trained);  // a line per dimension
        ranges.pop_back();
        for (size_t at = ranges.find('\n'); at != std::string::npos; at = ranges.find('\n', at))
          ranges.replace(at, 1, "; ");
        reason += ", on its reference task's command ranges (" + ranges +
                  "), and is evaluated on the target's";
      }
      subtasks.push_back({"Original task", spec_.target_task, reason + ".", true});
    }
    dir_.write_curriculum(subtasks);
    std::string names;
    for (size_t i = 0; i < subtasks.size(); ++i)
      names += (i ? "; " : "") + std::to_string(i + 1) + ". " + subtasks[i].name;
    log("curriculum (" + llm_->label() + "): " + std::to_string(subtasks.size()) +
        " subtask(s): " + names);
    kill_point("curriculum");
  }

  // --- one subtask ---------------------------------------------------------------------------

  void run_subtask(int n) {
    auto states = [&] { return dir_.progress().subtasks[n - 1].candidates; };
    auto any = [&](std::initializer_list<CandidateState> which) {
      for (const CandidateProgress& c : states())
        if (std::find(which.begin(), which.end(), c.state) != which.end()) return true;
      return false;
    };
    log("subtask " + std::to_string(n) + "/" + std::to_string(subtask_count()) + ": " +
        curriculum_[n - 1].name);
    if (any({CandidateState::kPending, CandidateState::kDesigned})) design(n);
    if (any({CandidateState::kCompiled})) train(n);
    if (any({CandidateState::kTrained})) evaluate(n);
    decide(n);
  }

  // The kernel of candidate (n, k), compiled from its reward.cpp (a JIT cache hit after design).
  RewardKernel kernel(int n, int k) {
    if (builtin_candidate())
      return builtin_reward_kernel(builtin_method_reward(spec_, config_.method));
    std::string source = read_file(dir_.candidate_file(n, k, "reward.cpp"));
    CompileResult r;
    {
      BusyScope busy(compile_clock_);
      r = compile_reward(spec_.schema, source, options_.compile);
    }
    if (!r.ok)
      throw std::runtime_error(
          dir_.candidate_file(n, k, "reward.cpp") +
          " compiled during design but not now: " + log_excerpt(r.diagnostics));
    return r.kernel;
  }

  GoalRanges goals(int n, int k) { return dir_.read_candidate_task_code(n, k, spec_).goals; }
  // What a built-in baseline trains on: the human baseline its reference task's ranges
  // (EnvSpec::human_goals), every other one the target's.
  GoalRanges baseline_goals() const {
    return config_.method == Method::kHuman ? spec_.human_ranges() : spec_.target_ranges();
  }

  void design(int n) {
    if (builtin_candidate()) {
      const std::string name = builtin_method_reward(spec_, config_.method);
      CandidateDesign d;
      d.sample = 1;
      d.ok = true;
      d.code.reward_source = std::string(find_builtin_kernel(name)->source);
      d.code.goals = baseline_goals();
      d.code.goal_given.assign(spec_.goal_space.size(), false);
      d.diagnostics = "built-in reward '" + name + "' (compiled ahead of time; no JIT, no LLM)\n";
      dir_.write_candidate_design(n, d, spec_, true);  // compile.log = the note above
      log("  candidate 1: built-in reward " + name);
      kill_point("design:" + std::to_string(n));
      return;
    }
    steady::time_point t0 = steady::now();
    const double llm0 = llm_clock_.seconds(), compile0 = compile_clock_.seconds();
    std::vector<ChosenTask> history = dir_.history(n, spec_);
    ChatRequest request = make_request(
        taskcode_prompt(spec_, curriculum_[n - 1], n, history, protocol()), config_.model,
        config_.temperature, *config_.samples, {"taskcode", n, 0, 0, curriculum_[n - 1].is_target});
    TaskCodeCheck check = [this](const TaskCode& code) {
      BusyScope busy(compile_clock_);
      CompileResult r = compile_reward(spec_.schema, code.reward_source, options_.compile);
      return r.ok ? std::string() : r.diagnostics;
    };
    // The K candidates' parse repair, compile + probe and compile repair run concurrently (the
    // clients and the JIT are thread-safe): K repair conversations cost one's wall time.
    ChatResponse first = llm_->complete(request);
    const RepairLimits limits{config_.max_parse_tries, config_.max_repair_rounds};
    std::vector<CandidateDesign> designs(first.choices.size());
    std::vector<std::exception_ptr> errors(first.choices.size());
    {
      std::vector<std::thread> threads;
      for (size_t k = 0; k < first.choices.size(); ++k)
        threads.emplace_back([&, k] {
          try {
            designs[k] = design_candidate(*llm_, request, first.choices[k], static_cast<int>(k) + 1,
                                          spec_, check, limits);
          } catch (...) {
            errors[k] = std::current_exception();
          }
        });
      for (std::thread& t : threads) t.join();
    }
    for (const std::exception_ptr& e : errors)
      if (e) std::rethrow_exception(e);
    int ok = 0;
    for (const CandidateDesign& d : designs) {
      dir_.write_candidate_design(n, d, spec_, d.ok);
      ok += d.ok ? 1 : 0;
      log("  candidate " + std::to_string(d.sample) + ": " +
          (d.ok ? "compiled" + (d.repair_rounds ? " after " + std::to_string(d.repair_rounds) +
                                                      " repair round(s)"
                                                : std::string())
                : "FAILED: " + log_excerpt(d.failure)));
    }
    // LLM calls and compiles of different candidates may overlap: clamp at 0.
    timing_.prompt_parse += std::max(0.0, seconds_since(t0) - (llm_clock_.seconds() - llm0) -
                                              (compile_clock_.seconds() - compile0));
    kill_point("design:" + std::to_string(n));
  }

  std::vector<int> ok_candidates(int n) const {
    std::vector<int> out;
    const RunProgress p = dir_.progress();
    const auto& cands = p.subtasks[n - 1].candidates;
    for (size_t k = 0; k < cands.size(); ++k)
      if (cands[k].state != CandidateState::kFailed && cands[k].state != CandidateState::kPending)
        out.push_back(static_cast<int>(k) + 1);
    return out;
  }

  std::string init_checkpoint(int n) const {
    if (n == 1) return "";
    return dir_.candidate_file(n - 1, dir_.read_decision(n - 1).agent, "policy.ckpt");
  }

  int64_t subtask_steps(int n) const {
    return subtask_steps_per_candidate(config_, n == subtask_count());
  }

  // Env steps of the chosen lineage before subtask n (its predecessors' steps per candidate).
  int64_t lineage_offset(int n) const {
    int64_t offset = 0;
    for (int i = 1; i < n; ++i) offset += subtask_steps(i);
    return offset;
  }

  // Lineage steps between learning-curve points: --eval-every, or 20 points over the run.
  int64_t curve_every() const {
    if (config_.curve_episodes <= 0) return 0;
    if (config_.eval_every > 0) return config_.eval_every;
    const int64_t total = lineage_offset(subtask_count() + 1);
    return std::max<int64_t>(1, (total + 19) / 20);
  }

  CurveSettings curve_settings(int n) const {
    CurveSettings c;
    c.every = curve_every();
    c.offset = lineage_offset(n);
    c.rollouts = {config_.curve_episodes,
                  config_.eval_horizon,
                  derive_seed(config_.seed, kSeedCurve, 0, 0),
                  {}};
    return c;
  }

  // DIR/curve.csv: the chosen candidates' curves of the decided subtasks, joined; the x axes are
  // the lineage's env steps and the env steps of every candidate trained so far.
  void write_run_curve() {
    if (config_.curve_episodes <= 0) return;
    const RunProgress p = dir_.progress();
    std::string out =
        "lineage_step,all_candidates_step,subtask,candidate,success_rate,"
        "mean_return,episode_length";
    for (const std::string& m : spec_.metric_names) out += "," + m;
    out += "\n";
    int64_t all_before = 0;
    for (int n = 1; n <= static_cast<int>(p.subtasks.size()); ++n) {
      const SubtaskProgress& sp = p.subtasks[n - 1];
      if (sp.chosen == 0) break;
      int trained = 0;
      for (const CandidateProgress& c : sp.candidates)
        trained += c.state == CandidateState::kFailed ? 0 : 1;
      const std::string path = dir_.candidate_file(n, sp.chosen, "curve.csv");
      CsvTable t = parse_csv(read_file(path), path);
      for (const std::vector<double>& row : t.rows) {
        const int64_t step = static_cast<int64_t>(row[1]);
        out += std::to_string(static_cast<int64_t>(row[0])) + "," +
               std::to_string(all_before + step * trained) + "," + std::to_string(n) + "," +
               std::to_string(sp.chosen);
        for (size_t c = 2; c < row.size(); ++c) out += "," + format_g6(row[c]);
        out += "\n";
      }
      all_before += subtask_steps(n) * trained;
    }
    write_file_atomic(dir_.root() + "/curve.csv", out);
  }

  void training_progress(int n, int candidates, int64_t step, int64_t steps, double steps_per_s,
                         int& last_quarter) {
    // The ETA is the whole run's remaining training (this subtask's and every later one's at K
    // candidates), not the subtask's: a long run's user plans by it. Evaluations are not in it.
    int64_t remaining = (steps - step) * candidates;
    for (int i = n + 1; i <= subtask_count(); ++i) remaining += subtask_steps(i) * *config_.samples;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "subtask %d/%d training %d candidate(s): %lld/%lld steps each, %.0f env steps/s "
                  "in all, run's training ETA %s",
                  n, subtask_count(), candidates, static_cast<long long>(step),
                  static_cast<long long>(steps), steps_per_s,
                  duration_text(steps_per_s > 0 ? remaining / steps_per_s : -1).c_str());
    if (options_.status) {
      options_.status(buf);
      return;
    }
    int quarter = static_cast<int>(4 * step / std::max<int64_t>(1, steps));
    if (quarter > last_quarter) {
      last_quarter = quarter;
      log(std::string("  ") + buf);
    }
  }

  void train(int n) {
    std::vector<int> agents = ok_candidates(n);
    CandidateTrainingOptions options =
        subtask_training_options(config_, n == subtask_count(), init_checkpoint(n));
    options.curve = curve_settings(n);
    std::vector<RewardKernel> kernels;  // alive while training
    std::vector<TrainCandidate> cands;
    for (int k : agents) {
      kernels.push_back(kernel(n, k));
      cands.push_back({k, kernels.back().fn(), goals(n, k),
                       derive_seed(config_.seed, kSeedTrain, static_cast<uint64_t>(n),
                                   static_cast<uint64_t>(k)),
                       dir_.candidate_file(n, k, "policy.ckpt"), "", "", dir_.candidate_dir(n, k)});
      // What another rank needs to make the same kernel (curriculum/scale_out.h).
      if (builtin_candidate())
        cands.back().builtin_reward = builtin_method_reward(spec_, config_.method);
      else
        cands.back().reward_source = read_file(dir_.candidate_file(n, k, "reward.cpp"));
    }
    // Under mpirun the candidates train across the ranks; rank 0's share reports live, and its
    // last candidate drives the progress line.
    const int ranks = cluster_world_size();
    const std::vector<int> local =
        group_candidates(static_cast<int>(agents.size()), ranks, ranks_per_candidate_, 0);
    const int progress_index = local.empty() ? -1 : local.back();
    const int64_t steps = train_steps_per_candidate(options);
    // A resume point every 10 % of the subtask (loop_train.h): a killed run's --resume goes on
    // from the newest one instead of training the subtask again from its start. Not under
    // mpirun, where only rank 0 has the run directory.
    options.resume_every = ranks > 1 ? 0 : std::max<int64_t>(1, steps / 10);
    log("  training " + std::to_string(cands.size()) + " candidate(s) x " +
        std::to_string(options.num_envs) + " envs, " + std::to_string(steps) + " steps each (" +
        algo_name(*config_.algo) +
        (n > 1 ? ", fine-tuned from subtask " + std::to_string(n - 1) + "'s choice"
               : ", from scratch") +
        (config_.shards > 1 ? ", " + std::to_string(config_.shards) + " shards each" : "") +
        (ranks > 1 ? ", across " + std::to_string(ranks) + " ranks" +
                         (ranks_per_candidate_ > 1
                              ? " (" + std::to_string(ranks_per_candidate_) + " per candidate)"
                              : "")
                   : "") +
        ")");
    const int idle = std::max(0, ranks / ranks_per_candidate_ - static_cast<int>(cands.size())) *
                     ranks_per_candidate_;
    if (idle > 0)
      log("  " + std::to_string(idle) + " of " + std::to_string(ranks) +
          " ranks idle: more candidates (--samples) or, on a new run, --shards P with P ranks "
          "per candidate (shards are part of the configuration: they change the results)");
    LiveTraining live;
    live.subtask = n;
    live.agents = agents;
    std::string header;
    steady::time_point last_events = steady::now();
    int last_quarter = 0;
    TrainingCallbacks callbacks;
    callbacks.on_report = [&](int index, const GroupMetrics& m) {
      if (live.csv.empty()) {
        header = train_csv_header(spec_, *m.loss_names) + "\n";
        live.csv.assign(agents.size(), header);
      }
      live.csv[index] += train_csv_row(m, unix_time_s()) + "\n";
      if (index == progress_index) {
        training_progress(n, static_cast<int>(agents.size()), m.env_steps, steps, m.steps_per_s,
                          last_quarter);
        if (seconds_since(last_events) > 10) {
          write_run_events(dir_, &live);
          last_events = steady::now();
        }
      }
      if (index == 0) kill_point("train:" + std::to_string(n) + ":" + std::to_string(m.iteration));
    };
    bool resume_logged = false;
    callbacks.on_resume = [&](int index, const CandidateOutcome& restored) {
      header = train_csv_header(spec_, restored.losses) + "\n";
      if (live.csv.empty()) live.csv.assign(agents.size(), header);
      live.csv[index] = train_csv_text(spec_, restored);
      if (!resume_logged && !restored.rows.empty()) {
        resume_logged = true;
        log("  resuming at step " + std::to_string(restored.rows.back().env_steps) + " of " +
            std::to_string(steps) +
            " (the candidates' resume points; their envs start new episodes)");
      }
    };
    callbacks.on_restart = [&] {
      live.csv.assign(agents.size(), header);
      log("  a candidate broke down; training the others again");
    };
    CandidateTraining t =
        train_candidates_across_ranks(spec_, pool_, cands, options, config_, n == subtask_count(),
                                      ranks_per_candidate_, callbacks);
    if (options_.status) options_.status("");
    timing_.train += t.train_s - t.curve_s;
    timing_.eval += t.curve_s;
    steady::time_point t0 = steady::now();
    for (size_t i = 0; i < t.outcomes.size(); ++i) {
      const CandidateOutcome& o = t.outcomes[i];
      if (!o.ok) continue;
      write_file_atomic(dir_.candidate_file(n, o.agent, "train.csv"), train_csv_text(spec_, o));
      if (options.curve.every > 0) {
        std::string curve = curve_csv_header(spec_) + "\n";
        for (const CurvePoint& pt : o.curve)
          curve += curve_csv_row(pt, options.curve.offset) + "\n";
        write_file_atomic(dir_.candidate_file(n, o.agent, "curve.csv"), curve);
      }
      timing_.train_env_steps += o.env_steps - t.resumed_from;  // this process's steps
    }
    for (const CandidateOutcome& o : t.outcomes) {
      if (o.ok) {
        if (t.resumed_from > 0) dir_.set_candidate_resumed_from(n, o.agent, t.resumed_from);
        dir_.set_candidate_state(n, o.agent, CandidateState::kTrained);
      } else {
        dir_.set_candidate_state(n, o.agent, CandidateState::kFailed, o.failure);
        log("  candidate " + std::to_string(o.agent) + " FAILED: " + log_excerpt(o.failure));
      }
    }
    timing_.train_setup += t.setup_s + t.save_s + seconds_since(t0);
    char buf[160];
    std::snprintf(
        buf, sizeof buf, "  trained in %.1f s (%.0f env steps/s over all candidates)", t.train_s,
        t.train_s > 0 ? (steps - t.resumed_from) * static_cast<double>(cands.size()) / t.train_s
                      : 0.0);
    log(buf);
    write_run_events(dir_);
  }

  void evaluate(int n) {
    steady::time_point t0 = steady::now();
    const auto cands = dir_.progress().subtasks[n - 1].candidates;
    std::vector<int> agents = ok_candidates(n);
    std::vector<Policy> policies;
    policies.reserve(agents.size());
    std::vector<RewardKernel> kernels;
    std::vector<EvalCandidate> eval;
    for (int k : agents) {
      policies.push_back(load_policy(dir_.candidate_file(n, k, "policy.ckpt")));
      kernels.push_back(kernel(n, k));
    }
    for (size_t i = 0; i < agents.size(); ++i)
      eval.push_back({agents[i], &policies[i], kernels[i].fn(), goals(n, agents[i])});
    RolloutSettings settings{config_.eval_episodes,
                             config_.eval_horizon,
                             derive_seed(config_.seed, kSeedEval, static_cast<uint64_t>(n), 0),
                             {}};
    std::vector<CandidateStatistics> stats;
    try {
      stats = protocol() == Protocol::kPaper
                  ? paper_rollout_statistics(spec_, pool_, eval, paper_rollout_steps(spec_),
                                             settings.seed)
                  : evaluate_candidates(spec_, pool_, eval, settings);
    } catch (const RewardKernelFault& f) {
      // The candidate's own reward faulted in its evaluation rollouts: it fails, the others are
      // evaluated again without it (their statistics do not depend on who else is evaluated).
      if (f.group < 0 || f.group >= static_cast<int>(agents.size())) throw;
      const int agent = agents[f.group];
      const std::string reason = std::string("evaluation broke down: ") + f.what();
      dir_.set_candidate_state(n, agent, CandidateState::kFailed, reason);
      log("  candidate " + std::to_string(agent) + " FAILED: " + log_excerpt(reason));
      timing_.eval += seconds_since(t0);
      evaluate(n);
      return;
    }
    timing_.eval += seconds_since(t0);
    size_t next = 0;
    for (int k = 1; k <= static_cast<int>(cands.size()); ++k) {
      if (next < agents.size() && agents[next] == k) {
        dir_.write_candidate_stats(n, k, stats[next++]);
        if (next == 1) kill_point("eval:" + std::to_string(n));
      } else {
        dir_.write_candidate_stats(n, k, failed_candidate(k, cands[k - 1].reason));
      }
    }
    for (const CandidateStatistics& s : stats) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "  candidate %d: episode length %.1f +- %.1f", s.agent,
                    s.episode_length.mean, s.episode_length.std);
      std::string line = buf;
      for (const auto& [name, m] : s.metrics) {
        std::snprintf(buf, sizeof buf, ", %s %.3g", name.c_str(), m.mean);
        line += buf;
      }
      log(line);
    }
  }

  void decide(int n) {
    const int k_count = static_cast<int>(dir_.progress().subtasks[n - 1].candidates.size());
    std::vector<CandidateStatistics> stats;
    std::vector<bool> selectable;
    std::vector<std::string> failures;
    const auto progress = dir_.progress().subtasks[n - 1].candidates;
    for (int k = 1; k <= k_count; ++k) {
      const CandidateProgress& c = progress[k - 1];
      CandidateStatistics s = c.state == CandidateState::kFailed ? failed_candidate(k, c.reason)
                                                                 : dir_.read_candidate_stats(n, k);
      selectable.push_back(!s.failed);
      if (s.failed) failures.push_back("candidate " + std::to_string(k) + ": " + s.failure);
      stats.push_back(std::move(s));
    }
    const int alive = static_cast<int>(std::count(selectable.begin(), selectable.end(), true));
    if (alive == 0) {
      std::string all;
      for (const std::string& f : failures) all += "\n  " + f;
      throw std::runtime_error("subtask " + std::to_string(n) + ": every candidate failed:" + all);
    }
    StatisticsReport report = make_report(spec_, config_.eval_episodes, stats);
    report.max_episode_steps = rollout_horizon(spec_, {1, config_.eval_horizon, 0, {}});
    if (protocol() == Protocol::kPaper) {  // the official code's Step 3 (run_eval.h)
      const bool gym = paper_family(spec_) == "gym";
      report.paper_rollout_steps = paper_rollout_steps(spec_);
      report.paper_std = gym;
      report.paper_episode_length = !gym;
    }
    // The evaluator sees agents numbered as the protocol says; `report` stays 1-based for the
    // builtin fallback rule.
    const int first_number = protocol() == Protocol::kPaper ? 0 : 1;
    StatisticsReport numbered = report;
    numbered.first_agent_number = first_number;
    Decision decision;
    if (independent_samples()) {
      decision.agent = static_cast<int>(std::find(selectable.begin(), selectable.end(), true) -
                                        selectable.begin()) +
                       1;
      decision.reason =
          "No pick (the paper's Gym zero-shot baseline): the samples are trained independently "
          "and the final evaluation pools every one that trained; this agent is only the "
          "policy `latest` points to.";
    } else if (alive == 1) {
      decision.agent = static_cast<int>(std::find(selectable.begin(), selectable.end(), true) -
                                        selectable.begin()) +
                       1;
      decision.reason = builtin_candidate()
                            ? "The only candidate: the " + method_name(config_.method) +
                                  " baseline's built-in reward."
                            : "The only candidate that compiled and trained (no evaluator asked).";
    } else {
      steady::time_point t0 = steady::now();
      const double llm0 = llm_clock_.seconds();
      ChatRequest request =
          make_request(evaluation_prompt(spec_, curriculum_[n - 1], n, dir_.history(n, spec_),
                                         numbered, protocol()),
                       config_.model, config_.temperature, 1,
                       {"evaluation", n, 0, 0, curriculum_[n - 1].is_target});
      ReplyParser<Decision> parse = [selectable, first_number](const std::string& reply) {
        return parse_decision(reply, selectable, first_number);
      };
      Repaired<Decision> r =
          ask_with_repair<Decision>(*llm_, request, parse, config_.max_parse_tries);
      if (r.value) {
        decision = *r.value;
      } else {
        ParseResult<Decision> rule = parse_decision(
            builtin_evaluation_reply(report, n == 1 && !curriculum_[n - 1].is_target), selectable);
        if (!rule.ok())
          throw std::runtime_error("subtask " + std::to_string(n) + ": " + rule.error);
        decision = *rule.value;
        decision.reason = "Fallback: the evaluator's reply did not parse after " +
                          std::to_string(config_.max_parse_tries) + " tries (" + r.error +
                          "); chosen by the builtin scoring rule. " + decision.reason;
      }
      timing_.prompt_parse += seconds_since(t0) - (llm_clock_.seconds() - llm0);
    }
    dir_.write_decision(n, decision);
    dir_.update_latest(dir_.candidate_file(n, decision.agent, "policy.ckpt"));
    write_run_curve();
    log("  decision: agent " + std::to_string(decision.agent) + ": " +
        log_excerpt(decision.reason));
    write_run_events(dir_);
    kill_point("decision:" + std::to_string(n));
  }

  // --- the end -------------------------------------------------------------------------------

  void finish() {
    const int last = subtask_count();
    const int chosen = dir_.read_decision(last).agent;
    const std::string path = dir_.candidate_file(last, chosen, "policy.ckpt");
    steady::time_point t0 = steady::now();
    RolloutSettings settings{config_.final_episodes,
                             config_.eval_horizon,
                             derive_seed(config_.seed, kSeedFinal, 0, 0),
                             {}};
    std::vector<int> agents = {chosen};
    if (independent_samples()) agents = ok_candidates(last);
    std::vector<Policy> policies;
    std::vector<std::string> paths;
    for (int k : agents) {
      paths.push_back(dir_.candidate_file(last, k, "policy.ckpt"));
      policies.push_back(load_policy(paths.back()));
    }
    std::vector<const Policy*> pointers;
    for (const Policy& p : policies) pointers.push_back(&p);
    std::vector<FinalMetrics> each;
    FinalMetrics final = evaluate_final_pooled(spec_, pool_, pointers, settings, paths, &each);
    timing_.eval += seconds_since(t0);
    std::vector<std::pair<int, FinalMetrics>> samples;
    if (independent_samples())
      for (size_t i = 0; i < agents.size(); ++i) samples.emplace_back(agents[i], each[i]);
    dir_.write_metrics(metrics_json(final, path, samples));
    log("final (target task, " + std::to_string(final.episodes) + " episodes" +
        (samples.empty() ? std::string()
                         : ", pooled over " + std::to_string(samples.size()) + " samples") +
        "): " + final_metrics_text(final));
    kill_point("final");
  }

  std::string metrics_json(const FinalMetrics& final, const std::string& policy_path,
                           const std::vector<std::pair<int, FinalMetrics>>& samples) {
    RunMetricsRecord r;
    r.config = &config_;
    r.llm_label = llm_->label();
    const RunProgress p = dir_.progress();
    r.progress = &p;
    r.curriculum = &curriculum_;
    for (int n = 1; n <= subtask_count(); ++n) r.steps_per_candidate.push_back(subtask_steps(n));
    const std::vector<TranscriptRecord> transcript = read_transcript(dir_.transcript_path());
    r.transcript = &transcript;
    r.policy = policy_path.substr(dir_.root().size() + 1);
    r.final = &final;
    r.samples = samples;
    return run_metrics_json(r);
  }

  void write_timing(bool resumed) {
    write_file_atomic(dir_.root() + "/timing.json",
                      timing_json(timing_, pool_.threads(), resumed, iso_now()));
  }

  const LoopOptions& options_;
  RunDir dir_;
  RunConfig config_;
  const EnvSpec spec_;  // the env's, with the goal space the run's protocol offers
  ThreadPool pool_;
  int ranks_per_candidate_;  // under mpirun (curriculum/scale_out.h); 1 on one rank
  LoopTiming timing_;
  BusyClock llm_clock_, compile_clock_;
  std::unique_ptr<LlmClient> backend_;
  std::unique_ptr<RunLlm> llm_;  // the run's stack over backend_ (llm_backends.h)
  std::vector<Subtask> curriculum_;
};

}  // namespace

LearnerSpec run_learner_spec(const RunConfig& c) {
  LearnerSpec l;
  if (!c.algo) throw std::logic_error("run_learner_spec: the run configuration is not resolved");
  l.algo = *c.algo;
  if (l.algo == Algo::kPpo) {
    for (const std::string& option : c.ppo_options) set_ppo_option(l.ppo, option);
    // Work buffers sized to what one update slice really processes (a minibatch / slices): the
    // default 512-sample chunk costs ~20 MB of zeroed workspace per learner and ~70 ms to build
    // on this machine, for slices of 48 samples at 64 envs. Chunks never split a slice either
    // way, so the update does the same arithmetic.
    const int64_t minibatch =
        static_cast<int64_t>(c.num_envs) * l.ppo.steps_per_env / std::max(1, l.ppo.minibatches);
    const int64_t per_slice = (minibatch + l.ppo.slices - 1) / std::max(1, l.ppo.slices);
    l.ppo.chunk = static_cast<int>(std::clamp<int64_t>(per_slice, 32, 512));
  }
  if (l.algo == Algo::kSac) {
    if (c.sac_preset == "robotics") {
      l.sac = SacConfig::robotics();
    } else {
      l.sac = SacConfig::sb3();
      l.sac.utd_ratio = 1.0f / static_cast<float>(std::max(1, c.num_envs));
    }
    l.sac.her = c.method == Method::kHer;
    // The official code's HER baseline starts learning after 16000 env steps.
    if (l.sac.her && c.protocol == Protocol::kPaper) l.sac.learning_starts = 16000;
    for (const std::string& option : c.sac_options) set_sac_option(l.sac, option);
  }
  // A configuration read from an earlier config.json has no shards: 1.
  l.ppo.shards = l.sac.shards = std::max(1, c.shards);
  return l;
}

CandidateTrainingOptions subtask_training_options(const RunConfig& c, bool target,
                                                  const std::string& init_checkpoint) {
  CandidateTrainingOptions o;
  o.learner = run_learner_spec(c);
  o.num_envs = c.num_envs;
  o.steps = target ? c.final_steps : c.steps_per_subtask;
  o.init_checkpoint = init_checkpoint;
  if (c.method == Method::kHuman) o.env_task = find_env_spec(c.env).human_task;
  return o;
}

int64_t subtask_steps_per_candidate(const RunConfig& config, bool target) {
  return train_steps_per_candidate(subtask_training_options(config, target, ""));
}

namespace {

// A resumed run's config.json must hold what `run` writes, a resolved configuration: resolving it
// again must give it back unchanged and pass resolve_run_config's checks (which hold the flags'
// ranges). A value that fails either is refused naming the file before any work; before,
// final_episodes 0 failed after the training naming `--episodes`, and threads -7 was taken.
void check_resumed_config(const RunDir& dir) {
  const std::string path = dir.root() + "/config.json";
  RunConfig resolved;
  try {
    resolved = resolve_run_config(dir.config());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path +
                                ": its configuration is refused as `run` would refuse "
                                "the flag: " +
                                e.what());
  }
  rapidjson::Document stored, again;
  json_parse(stored, run_config_json(dir.config()), path);
  json_parse(again, run_config_json(resolved), path);
  for (auto m = stored.MemberBegin(); m != stored.MemberEnd(); ++m) {
    const auto other = again.FindMember(m->name);
    if (other != again.MemberEnd() && other->value == m->value) continue;
    throw std::invalid_argument(
        path + ": \"" + m->name.GetString() + "\" is " + json_compact(m->value) +
        (other == again.MemberEnd() ? std::string()
                                    : ", where a run writes " + json_compact(other->value)) +
        " (the file holds the run's resolved configuration; it cannot be resumed as edited)");
  }
}

}  // namespace

LoopResult run_loop(const LoopOptions& options) {
  if (options.dir.empty()) throw std::invalid_argument("run: no run directory given");
  // Usage errors (std::invalid_argument) can only come from the configuration, checked here
  // first; whatever fails after that is a failure of the work, so an invalid_argument thrown
  // deep inside (a learner, the batch) must not pass for a bad flag.
  auto work = [](Loop& loop, bool resumed) {
    try {
      return loop.run(resumed);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(e.what());
    }
  };
  if (options.resume) {
    if (!file_exists(options.dir + "/config.json")) RunDir::open(options.dir);  // names the error
    RunLock lock(options.dir);
    RunDir dir = RunDir::open(options.dir);
    check_resumed_config(dir);
    if (options.log) options.log("resuming " + options.dir);
    Loop loop(options, std::move(dir));
    return work(loop, true);
  }
  RunConfig config = resolve_run_config(options.config);
  if (config.created.empty()) config.created = iso_now();
  check_replay_fits(config);
  RunDir dir = RunDir::create(options.dir, config);
  RunLock lock(options.dir);
  if (options.log) options.log("run directory " + options.dir);
  Loop loop(options, std::move(dir));
  return work(loop, false);
}

}  // namespace curricullm
