#include "curriculum/run_dir.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <regex>
#include <stdexcept>

#include "core/io.h"
#include "curriculum/json_util.h"
#include "curriculum/text_util.h"

namespace curricullm {

namespace fs = std::filesystem;
using Pretty = rapidjson::PrettyWriter<rapidjson::StringBuffer>;

namespace {

std::string finish(rapidjson::StringBuffer& b) {
  return std::string(b.GetString(), b.GetSize()) + "\n";
}

const char* kStateNames[] = {"pending", "designed", "compiled", "trained", "evaluated", "failed"};

CandidateState parse_state(const std::string& s, const std::string& where) {
  for (int i = 0; i < 6; ++i)
    if (s == kStateNames[i]) return static_cast<CandidateState>(i);
  throw std::runtime_error(where + ": unknown candidate state '" + s + "'");
}

}  // namespace

const char* candidate_state_name(CandidateState s) {
  return kStateNames[static_cast<int>(s)];
}

// ---------------------------------------------------------------------------------------------
// config.json / progress.json
// ---------------------------------------------------------------------------------------------

namespace {

// A named choice (method, protocol, algo) read as `text`: a name outside `names` is an error
// naming the key and the choices.
template <class Parse>
auto parse_named(const JsonFields& f, const char* key, const std::string& text, Parse parse,
                 const std::vector<std::string>& names) {
  if (auto parsed = parse(text)) return *parsed;
  throw std::runtime_error(f.where() + ": \"" + key + "\" is '" + text + "' (expected " +
                           join(names, ", ") + ")");
}

// A record's JSON text: `fields` walks a copy of `value` (field lists take references; writing
// changes nothing).
template <class T, class Fields>
std::string record_json(T value, Fields fields) {
  rapidjson::StringBuffer b;
  Pretty w(b);
  w.StartObject();
  JsonFields f(w);
  fields(f, value);
  w.EndObject();
  return finish(b);
}

// A record read from its JSON text by the same field list; `value` holds the fallbacks of
// fields the list reads with "keep what is there".
template <class T, class Fields>
T parse_record(const std::string& json, const std::string& where, Fields fields, T value = T{}) {
  rapidjson::Document d;
  json_parse(d, json, where);
  if (!d.IsObject()) throw std::runtime_error(where + ": not a JSON object");
  JsonFields f(d, where);
  fields(f, value);
  return value;
}

// config.json's keys that differ between the runs of one method of an experiment.
constexpr const char* kThreadsKey = "threads";
constexpr const char* kSeedKey = "seed";
constexpr const char* kCreatedKey = "created";

// config.json's fields in file order: the one list run_config_json and parse_run_config use.
// Fallbacks are what runs made before a key existed did.
void config_fields(JsonFields& f, RunConfig& c) {
  f.text("env", c.env, "");
  if (f.reading() && c.env.empty()) throw std::runtime_error(f.where() + ": missing \"env\"");
  std::string method = method_name(c.method), protocol = protocol_name(c.protocol);
  f.text("method", method, "curricullm");
  if (f.reading()) c.method = parse_named(f, "method", method, parse_method, method_names());
  f.text("protocol", protocol, "full");
  if (f.reading())
    c.protocol = parse_named(f, "protocol", protocol, find_protocol, protocol_names());
  f.text("llm", c.llm, c.llm);
  f.text("model", c.model, c.model);
  f.real("temperature", c.temperature, c.temperature);
  // "" is an unresolved configuration's "not given".
  std::string algo = c.algo ? algo_name(*c.algo) : "";
  f.text("algo", algo, "ppo");
  if (f.reading())
    c.algo = algo.empty()
                 ? std::nullopt
                 : std::optional<Algo>(parse_named(f, "algo", algo, parse_algo, algo_names()));
  // Only SAC runs have one; SAC runs made before presets existed used SB3's defaults.
  if (f.reading() || !c.sac_preset.empty())
    f.text("sac_preset", c.sac_preset, c.algo == Algo::kSac ? "sb3" : "");
  if (f.reading() || !c.ppo_options.empty()) f.texts("ppo", c.ppo_options);
  if (f.reading() || !c.sac_options.empty()) f.texts("sac", c.sac_options);
  // 0 is an unresolved configuration's "not given".
  int samples = c.samples.value_or(0);
  f.integer("samples", samples, 3);
  if (f.reading()) c.samples = samples != 0 ? std::optional<int>(samples) : std::nullopt;
  f.integer("max_tasks", c.max_tasks, c.max_tasks);
  f.integer("max_parse_tries", c.max_parse_tries, c.max_parse_tries);
  f.integer("max_repair_rounds", c.max_repair_rounds, c.max_repair_rounds);
  f.integer("num_envs", c.num_envs, c.num_envs);
  // Written only when > 1, so that earlier runs' config.json (no shards) stay what they were.
  if (f.reading() || c.shards > 1) f.integer("shards", c.shards, 1);
  f.integer("steps_per_subtask", c.steps_per_subtask, c.steps_per_subtask);
  f.integer("final_steps", c.final_steps, c.final_steps);
  f.integer("eval_episodes", c.eval_episodes, c.eval_episodes);
  f.integer("eval_horizon", c.eval_horizon, c.eval_horizon);
  f.integer("final_episodes", c.final_episodes, c.final_episodes);
  f.integer("eval_every", c.eval_every, c.eval_every);
  f.integer("curve_episodes", c.curve_episodes, 0);  // runs before learning curves had none
  f.integer(kThreadsKey, c.threads, c.threads);
  f.unsigned_integer(kSeedKey, c.seed, c.seed);
  f.text(kCreatedKey, c.created, "");
}

}  // namespace

bool run_config_key_is_per_run(const std::string& key) {
  return key == kThreadsKey || key == kSeedKey || key == kCreatedKey;
}

std::string run_config_json(const RunConfig& c) {
  return record_json(c, config_fields);
}

RunConfig parse_run_config(const std::string& json, const std::string& where) {
  return parse_record<RunConfig>(json, where, config_fields);
}

std::string default_run_name(const RunConfig& c, int64_t unix_seconds) {
  std::time_t t = static_cast<std::time_t>(unix_seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
  return c.env + "__" + method_name(c.method) + "__" + std::to_string(c.seed) + "__" + stamp;
}

int RunProgress::next_subtask() const {
  for (size_t i = 0; i < subtasks.size(); ++i)
    if (subtasks[i].chosen == 0) return static_cast<int>(i) + 1;
  return static_cast<int>(subtasks.size()) + 1;
}

namespace {

// progress.json's fields in file order: the one list run_progress_json and parse_run_progress
// use. "subtask" (1-based) is written for readers of the file and ignored on reading (the
// array's order is the subtasks').
void progress_fields(JsonFields& f, RunProgress& p) {
  int version = 1;
  f.integer("version", version, 0);
  if (version != 1) throw std::runtime_error(f.where() + ": unsupported progress version");
  f.boolean("curriculum_done", p.curriculum_done, false);
  int number = 0;
  f.objects("subtasks", p.subtasks, [&number](JsonFields& s, SubtaskProgress& sp) {
    ++number;
    s.integer("subtask", number, number);
    s.integer("chosen", sp.chosen, 0);
    s.objects("candidates", sp.candidates, [](JsonFields& c, CandidateProgress& cp) {
      std::string state = candidate_state_name(cp.state);
      c.text("state", state, "pending");
      if (c.reading()) cp.state = parse_state(state, c.where());
      if (c.reading() || !cp.reason.empty()) c.text("reason", cp.reason, "");
      if (c.reading() || cp.resumed_from > 0) c.integer("resumed_from", cp.resumed_from, 0);
    });
  });
  f.boolean("final_done", p.final_done, false);
}

// curriculum.json's fields: the one list write_curriculum and read_curriculum use ("subtask",
// 1-based, is written for readers of the file; the array's order is the curriculum's).
void curriculum_fields(JsonFields& f, std::vector<Subtask>& subtasks) {
  int number = 0;
  f.objects("subtasks", subtasks, [&number](JsonFields& s, Subtask& t) {
    ++number;
    s.integer("subtask", number, number);
    s.text("name", t.name, "");
    s.text("description", t.description, "");
    s.text("reason", t.reason, "");
    s.boolean("is_target", t.is_target, false);
  });
}

// decision.json's fields: the one list write_decision and read_decision use.
void decision_fields(JsonFields& f, int subtask, Decision& d) {
  f.integer("subtask", subtask, subtask);
  f.integer("agent", d.agent, 0);
  f.text("reason", d.reason, "");
  if (f.reading() && d.agent < 1)
    throw std::runtime_error(f.where() + ": missing or invalid \"agent\"");
}

}  // namespace

std::string run_progress_json(const RunProgress& p) {
  return record_json(p, progress_fields);
}

RunProgress parse_run_progress(const std::string& json, const std::string& where) {
  return parse_record<RunProgress>(json, where, progress_fields);
}

namespace {

// stats.json's fields in file order: the one list write_candidate_stats and read_candidate_stats
// use ("failure" only for a failed candidate).
void stats_fields(JsonFields& f, CandidateStatistics& s) {
  f.integer("agent", s.agent, s.agent);
  f.boolean("failed", s.failed, false);
  if (f.reading() || s.failed) f.text("failure", s.failure, "");
  f.integer("episodes", s.episodes, 0);
  f.mean_std("episode_length", s.episode_length);
  auto first = [](auto& named) -> std::string& { return named.first; };
  f.keyed("terminations", s.terminations, first,
          [](JsonFields& g, const char* cause, auto& t) { g.real(cause, t.second, 0); });
  f.boolean("has_success", s.has_success, false);
  f.real("success_rate", s.success_rate, 0);
  f.keyed("metrics", s.metrics, first,
          [](JsonFields& g, const char* metric, auto& m) { g.mean_std(metric, m.second); });
  f.keyed(
      "variables", s.variables, [](VariableStatistics& v) -> std::string& { return v.name; },
      [](JsonFields& g, const char* name, VariableStatistics& v) {
        g.mean_std_array(name, v.components);
      });
}

// goal.json: one record per goal-space entry, in the goal space's order.
struct GoalRecord {
  std::string name;
  double lo = 0, hi = 0;
  bool given = true;  // a file written before "given" existed: every range was the LLM's
};

void goal_file_fields(JsonFields& f, std::vector<GoalRecord>& goals) {
  f.objects("goals", goals, [](JsonFields& g, GoalRecord& r) {
    g.text("name", r.name, "");
    g.real("lo", r.lo, 0);
    g.real("hi", r.hi, 0);
    g.boolean("given", r.given, true);
  });
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// RunDir
// ---------------------------------------------------------------------------------------------

RunDir::RunDir(std::string root, RunConfig config, RunProgress progress)
    : root_(std::move(root)), config_(std::move(config)), progress_(std::move(progress)) {}

RunDir::RunDir(RunDir&& o) noexcept
    : root_(std::move(o.root_)), config_(std::move(o.config_)), progress_(std::move(o.progress_)) {}

RunDir RunDir::create(const std::string& root, const RunConfig& config) {
  std::error_code ec;
  if (fs::exists(root, ec) && !(fs::is_directory(root, ec) && fs::is_empty(root, ec)))
    throw std::runtime_error("run directory " + root +
                             " already exists and is not empty (use --resume " + root +
                             " to continue it)");
  make_directories(root);
  RunDir dir(root, config, RunProgress{});
  write_file_atomic(root + "/config.json", run_config_json(config));
  std::lock_guard<std::mutex> lock(dir.mutex_);
  dir.save_progress_locked();
  return dir;
}

RunDir RunDir::open(const std::string& root) {
  std::error_code ec;
  // The directory given is the user's input (std::invalid_argument: a usage error in the CLI);
  // a damaged file inside it is the run's (std::runtime_error).
  if (!fs::is_directory(root, ec))
    throw std::invalid_argument("cannot resume " + root + ": not a directory");
  std::string config_path = root + "/config.json", progress_path = root + "/progress.json";
  if (!fs::exists(config_path, ec))
    throw std::invalid_argument("cannot resume " + root + ": not a run directory (no config.json)");
  RunConfig config = parse_run_config(read_file(config_path), config_path);
  RunProgress progress = parse_run_progress(read_file(progress_path), progress_path);
  // Temp files of a writer killed between write and rename: never complete, safe to remove.
  static const std::regex stale(R"(.*\.tmp\.\d+$)");
  for (auto it = fs::recursive_directory_iterator(root, ec); !ec && it != fs::end(it);
       it.increment(ec))
    if (it->is_regular_file(ec) && std::regex_match(it->path().filename().string(), stale))
      fs::remove(it->path(), ec);
  return RunDir(root, std::move(config), std::move(progress));
}

RunProgress RunDir::progress() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return progress_;
}

std::string run_subtask_dir(const std::string& root, int n) {
  return root + "/subtask_" + std::to_string(n);
}

std::string run_candidate_dir(const std::string& root, int n, int k) {
  return run_subtask_dir(root, n) + "/candidate_" + std::to_string(k);
}

std::string RunDir::subtask_dir(int n) const {
  return run_subtask_dir(root_, n);
}

std::string RunDir::candidate_dir(int n, int k) const {
  return run_candidate_dir(root_, n, k);
}

std::string RunDir::candidate_file(int n, int k, const std::string& name) const {
  return candidate_dir(n, k) + "/" + name;
}

void RunDir::save_progress_locked() {
  write_file_atomic(root_ + "/progress.json", run_progress_json(progress_));
}

CandidateProgress& RunDir::candidate_locked(int n, int k) {
  if (n < 1 || n > static_cast<int>(progress_.subtasks.size()))
    throw std::out_of_range(root_ + ": no subtask " + std::to_string(n));
  auto& cands = progress_.subtasks[n - 1].candidates;
  if (k < 1 || k > static_cast<int>(cands.size()))
    throw std::out_of_range(root_ + ": subtask " + std::to_string(n) + " has no candidate " +
                            std::to_string(k));
  return cands[k - 1];
}

void RunDir::write_curriculum(const std::vector<Subtask>& subtasks) {
  write_file_atomic(root_ + "/curriculum.json", record_json(subtasks, curriculum_fields));
  std::lock_guard<std::mutex> lock(mutex_);
  progress_.curriculum_done = true;
  progress_.subtasks.assign(subtasks.size(), SubtaskProgress{});
  for (SubtaskProgress& s : progress_.subtasks)
    s.candidates.assign(std::max(1, config_.samples.value_or(1)), CandidateProgress{});
  save_progress_locked();
}

std::vector<Subtask> RunDir::read_curriculum() const {
  std::string path = root_ + "/curriculum.json";
  return parse_record<std::vector<Subtask>>(read_file(path), path, curriculum_fields);
}

void RunDir::write_candidate_design(int n, const CandidateDesign& design, const EnvSpec& spec,
                                    bool compiled) {
  const int k = design.sample;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    candidate_locked(n, k);  // validates n, k before anything is written
  }
  if (design.ok || !design.code.reward_source.empty()) {
    write_file_atomic(candidate_file(n, k, "reward.cpp"), design.code.reward_source);
    GoalRanges goals = design.code.goals.lo.empty() ? spec.target_ranges() : design.code.goals;
    std::vector<GoalRecord> records;
    for (size_t g = 0; g < spec.goal_space.size(); ++g)
      records.push_back({spec.goal_space[g].name, goals.lo[g], goals.hi[g],
                         g < design.code.goal_given.size() && design.code.goal_given[g]});
    write_file_atomic(candidate_file(n, k, "goal.json"), record_json(records, goal_file_fields));
  }
  std::string log = design.diagnostics;
  if (!design.ok)
    log += (log.empty() ? "" : "\n") + std::string("FAILED: ") + design.failure + "\n";
  if (!log.empty() || design.ok) write_compile_log(n, k, log);
  std::lock_guard<std::mutex> lock(mutex_);
  CandidateProgress& c = candidate_locked(n, k);
  c.state = design.ok ? (compiled ? CandidateState::kCompiled : CandidateState::kDesigned)
                      : CandidateState::kFailed;
  c.reason = design.ok ? "" : design.failure;
  save_progress_locked();
}

TaskCode RunDir::read_candidate_task_code(int n, int k, const EnvSpec& spec) const {
  TaskCode code;
  code.reward_source = read_file(candidate_file(n, k, "reward.cpp"));
  std::string path = candidate_file(n, k, "goal.json");
  const std::vector<GoalRecord> records =
      parse_record<std::vector<GoalRecord>>(read_file(path), path, goal_file_fields);
  // The ranges go through the goal-block parser, so a file's ranges obey the same rules (known
  // names, lo <= hi, inside the goal space) as an LLM's.
  std::string body;
  code.goal_given.assign(spec.goal_space.size(), false);
  for (const GoalRecord& g : records)
    body += g.name + ": [" + format_number(static_cast<float>(g.lo)) + ", " +
            format_number(static_cast<float>(g.hi)) + "]\n";
  ParseResult<TaskCode> parsed = parse_goal_lines(body, spec);
  if (!parsed.ok()) throw std::runtime_error(path + ": " + parsed.error);
  code.goals = parsed.value->goals;
  for (size_t g = 0; g < records.size() && g < code.goal_given.size(); ++g)
    code.goal_given[g] = records[g].given;
  return code;
}

void RunDir::write_compile_log(int n, int k, const std::string& text) {
  write_file_atomic(candidate_file(n, k, "compile.log"), text);
}

void RunDir::write_candidate_stats(int n, int k, const CandidateStatistics& s) {
  write_file_atomic(candidate_file(n, k, "stats.json"), record_json(s, stats_fields));
  std::lock_guard<std::mutex> lock(mutex_);
  CandidateProgress& c = candidate_locked(n, k);
  if (s.failed) {
    c.state = CandidateState::kFailed;
    c.reason = s.failure;
  } else {
    c.state = CandidateState::kEvaluated;
  }
  save_progress_locked();
}

CandidateStatistics RunDir::read_candidate_stats(int n, int k) const {
  std::string path = candidate_file(n, k, "stats.json");
  CandidateStatistics s;
  s.agent = k;  // the fallback of a file without "agent"
  return parse_record(read_file(path), path, stats_fields, s);
}

void RunDir::set_candidate_state(int n, int k, CandidateState state, const std::string& reason) {
  std::lock_guard<std::mutex> lock(mutex_);
  CandidateProgress& c = candidate_locked(n, k);
  c.state = state;
  c.reason = reason;
  save_progress_locked();
}

void RunDir::set_candidate_resumed_from(int n, int k, int64_t step) {
  std::lock_guard<std::mutex> lock(mutex_);
  candidate_locked(n, k).resumed_from = step;
  save_progress_locked();
}

void RunDir::write_decision(int n, const Decision& decision) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    candidate_locked(n, decision.agent);
  }
  write_file_atomic(
      subtask_dir(n) + "/decision.json",
      record_json(decision, [n](JsonFields& f, Decision& d) { decision_fields(f, n, d); }));
  std::lock_guard<std::mutex> lock(mutex_);
  progress_.subtasks[n - 1].chosen = decision.agent;
  save_progress_locked();
}

Decision RunDir::read_decision(int n) const {
  std::string path = subtask_dir(n) + "/decision.json";
  return parse_record<Decision>(read_file(path), path,
                                [n](JsonFields& f, Decision& d) { decision_fields(f, n, d); });
}

std::vector<ChosenTask> RunDir::history(int n, const EnvSpec& spec) const {
  std::vector<Subtask> curriculum = read_curriculum();
  std::vector<ChosenTask> out;
  for (int i = 1; i < n && i <= static_cast<int>(curriculum.size()); ++i) {
    Decision d = read_decision(i);
    TaskCode code = read_candidate_task_code(i, d.agent, spec);
    out.push_back({curriculum[i - 1], code.reward_source, format_goal_block(spec, code.goals)});
  }
  return out;
}

void RunDir::write_metrics(const std::string& json) {
  write_file_atomic(metrics_path(), json);
  std::lock_guard<std::mutex> lock(mutex_);
  progress_.final_done = true;
  save_progress_locked();
}

void RunDir::update_latest(const std::string& checkpoint) {
  std::error_code ec;
  fs::path target = fs::path(checkpoint).lexically_relative(fs::path(root_));
  if (target.empty()) target = checkpoint;
  std::string link = root_ + "/latest", tmp = link + ".tmp." + std::to_string(::getpid());
  fs::remove(tmp, ec);
  fs::create_symlink(target, tmp, ec);
  if (ec) throw std::runtime_error("cannot create symlink " + tmp + ": " + ec.message());
  fs::rename(tmp, link, ec);
  if (ec) throw std::runtime_error("cannot rename onto " + link + ": " + ec.message());
}

RunLock::RunLock(const std::string& dir) : path_(dir + "/run.lock") {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("cannot open " + path_ + ": " + std::strerror(errno));
  struct flock lock {};
  lock.l_type = F_WRLCK;
  lock.l_whence = SEEK_SET;
  if (::fcntl(fd_, F_SETLK, &lock) != 0) {
    ::close(fd_);
    throw std::runtime_error("run directory " + dir + " is in use by another curricullm process (" +
                             path_ + " is locked)");
  }
}

bool RunLock::held_by_another_process(const std::string& dir) {
  const std::string path = dir + "/run.lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return false;
  struct flock lock {};
  lock.l_type = F_WRLCK;
  lock.l_whence = SEEK_SET;
  const bool held = ::fcntl(fd, F_GETLK, &lock) == 0 && lock.l_type != F_UNLCK;
  ::close(fd);
  return held;
}

RunLock::~RunLock() {
  ::close(fd_);
}

}  // namespace curricullm
