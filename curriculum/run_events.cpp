#include "curriculum/run_events.h"

#include <sys/stat.h>

#include <ctime>

#include "core/io.h"
#include "curriculum/json_util.h"
#include "curriculum/loop.h"
#include "curriculum/tfevents.h"

namespace curricullm {

namespace {

double mtime_of(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return 0;
  return static_cast<double>(st.st_mtim.tv_sec) + 1e-9 * static_cast<double>(st.st_mtim.tv_nsec);
}

bool skipped_column(const std::string& name) {
  return name == "step" || name == "wall_time" || name.rfind("time_", 0) == 0;
}

void add_csv(EventFileBuilder& events, const std::string& text, const std::string& where, int n,
             int k, int64_t offset) {
  CsvTable t = parse_csv(text, where);
  const int step = t.column("step"), wall = t.column("wall_time");
  if (step < 0) return;
  const std::string suffix = "/candidate_" + std::to_string(k);
  const std::string prefix = "subtask_" + std::to_string(n) + "/";
  for (const std::vector<double>& row : t.rows) {
    std::vector<ScalarValue> values;
    for (size_t c = 0; c < t.header.size(); ++c)
      if (!skipped_column(t.header[c]))
        values.push_back({prefix + t.header[c] + suffix, static_cast<float>(row[c])});
    events.add(wall >= 0 ? row[wall] : 0.0, offset + static_cast<int64_t>(row[step]), values);
  }
}

// A curve.csv (a candidate's or the run's) as scalars "<prefix><column><suffix>" at its
// lineage_step; the bookkeeping columns are not scalars.
void add_curve(EventFileBuilder& events, const std::string& path, const std::string& prefix,
               const std::string& suffix) {
  CsvTable t = parse_csv(read_file(path), path);
  const int x = t.column("lineage_step");
  if (x < 0) return;
  for (const std::vector<double>& row : t.rows) {
    std::vector<ScalarValue> values;
    for (size_t c = 0; c < t.header.size(); ++c) {
      const std::string& h = t.header[c];
      if (h == "lineage_step" || h == "step" || h == "all_candidates_step" || h == "subtask" ||
          h == "candidate")
        continue;
      values.push_back({prefix + h + suffix, static_cast<float>(row[c])});
    }
    events.add(mtime_of(path), static_cast<int64_t>(row[x]), values);
  }
}

std::vector<ScalarValue> stats_scalars(const CandidateStatistics& s, const std::string& prefix,
                                       const std::string& suffix) {
  std::vector<ScalarValue> v;
  v.push_back({prefix + "episode_length" + suffix, static_cast<float>(s.episode_length.mean)});
  if (s.has_success)
    v.push_back({prefix + "success_rate" + suffix, static_cast<float>(s.success_rate)});
  for (const auto& [name, m] : s.metrics)
    v.push_back({prefix + name + suffix, static_cast<float>(m.mean)});
  return v;
}

void add_final(EventFileBuilder& events, const std::string& path, int64_t step) {
  rapidjson::Document d;
  json_parse(d, read_file(path), path);
  if (!d.IsObject()) return;
  auto it = d.FindMember("final");
  if (it == d.MemberEnd() || !it->value.IsObject()) return;
  const rapidjson::Value& f = it->value;
  std::vector<ScalarValue> v;
  auto mean_of = [&](const rapidjson::Value& pair, const std::string& tag) {
    if (pair.IsArray() && pair.Size() == 2 && pair[0].IsNumber())
      v.push_back({tag, static_cast<float>(pair[0].GetDouble())});
  };
  if (auto r = f.FindMember("mean_return"); r != f.MemberEnd())
    mean_of(r->value, "final/mean_return");
  if (auto r = f.FindMember("episode_length"); r != f.MemberEnd())
    mean_of(r->value, "final/episode_length");
  if (auto r = f.FindMember("success_rate"); r != f.MemberEnd() && r->value.IsNumber())
    v.push_back({"final/success_rate", static_cast<float>(r->value.GetDouble())});
  if (auto r = f.FindMember("metrics"); r != f.MemberEnd() && r->value.IsObject())
    for (const auto& m : r->value.GetObject())
      mean_of(m.value, std::string("final/") + m.name.GetString());
  events.add(mtime_of(path), step, v);
}

}  // namespace

int64_t created_unix_seconds(const std::string& iso) {
  std::tm tm{};
  if (!strptime(iso.c_str(), "%Y-%m-%dT%H:%M:%S", &tm)) return 0;
  return static_cast<int64_t>(timegm(&tm));
}

std::string run_events_path(const RunDir& dir) {
  return dir.root() + "/" +
         event_file_name(created_unix_seconds(dir.config().created), "curricullm");
}

size_t write_run_events(const RunDir& dir, const LiveTraining* live) {
  const RunConfig& config = dir.config();
  EventFileBuilder events(static_cast<double>(created_unix_seconds(config.created)));
  RunProgress p = dir.progress();
  const int count = static_cast<int>(p.subtasks.size());
  int64_t offset = 0;
  for (int n = 1; n <= count; ++n) {
    const SubtaskProgress& sp = p.subtasks[n - 1];
    const int64_t steps = subtask_steps_per_candidate(config, n == count);
    const bool in_flight = live && live->subtask == n;
    for (int k = 1; k <= static_cast<int>(sp.candidates.size()) && !in_flight; ++k) {
      CandidateState s = sp.candidates[k - 1].state;
      std::string csv = dir.candidate_file(n, k, "train.csv");
      if ((s == CandidateState::kTrained || s == CandidateState::kEvaluated) && file_exists(csv))
        add_csv(events, read_file(csv), csv, n, k, offset);
    }
    for (int k = 1; k <= static_cast<int>(sp.candidates.size()) && !in_flight; ++k) {
      std::string curve = dir.candidate_file(n, k, "curve.csv");
      CandidateState s = sp.candidates[k - 1].state;
      if ((s == CandidateState::kTrained || s == CandidateState::kEvaluated) && file_exists(curve))
        add_curve(events, curve, "curve/subtask_" + std::to_string(n) + "/",
                  "/candidate_" + std::to_string(k));
    }
    if (in_flight)
      for (size_t i = 0; i < live->agents.size(); ++i)
        add_csv(events, live->csv[i], "live training", n, live->agents[i], offset);
    for (int k = 1; k <= static_cast<int>(sp.candidates.size()); ++k) {
      std::string path = dir.candidate_file(n, k, "stats.json");
      if (sp.candidates[k - 1].state != CandidateState::kEvaluated || !file_exists(path)) continue;
      events.add(mtime_of(path), offset + steps,
                 stats_scalars(dir.read_candidate_stats(n, k), "eval/",
                               "/candidate_" + std::to_string(k)));
    }
    if (sp.chosen > 0) {
      std::string path = dir.candidate_file(n, sp.chosen, "stats.json");
      std::vector<ScalarValue> v{{"chosen/agent", static_cast<float>(sp.chosen)}};
      if (file_exists(path))
        for (const ScalarValue& s :
             stats_scalars(dir.read_candidate_stats(n, sp.chosen), "chosen/", ""))
          v.push_back(s);
      events.add(mtime_of(dir.subtask_dir(n) + "/decision.json"), offset + steps, v);
    }
    offset += steps;
  }
  if (file_exists(dir.root() + "/curve.csv"))
    add_curve(events, dir.root() + "/curve.csv", "curve/", "");
  if (p.final_done && file_exists(dir.metrics_path()))
    add_final(events, dir.metrics_path(), offset);
  write_file_atomic(run_events_path(dir), events.bytes());
  return events.records();
}

}  // namespace curricullm
