#include "curriculum/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "core/io.h"
#include "curriculum/budgets.h"
#include "curriculum/json_util.h"
#include "curriculum/loop_train.h"
#include "curriculum/run_dir.h"
#include "curriculum/run_eval.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

const char* kStyle =
    "body{font-family:system-ui,sans-serif;margin:2em;max-width:1100px;color:#222}"
    "h1{font-size:1.5em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}"
    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ddd;padding:.2em .6em;"
    "text-align:left;font-size:.9em}th{background:#f4f4f4}"
    "pre{background:#f7f7f7;border:1px solid #e3e3e3;padding:.6em;overflow-x:auto;font-size:.85em}"
    "details{border:1px solid #ddd;border-radius:4px;padding:.4em .8em;margin:.6em 0}"
    "summary{cursor:pointer;font-weight:600}.failed{color:#b00}.chosen{color:#070}"
    ".muted{color:#777}svg{margin:.3em .6em .3em 0;background:#fff;border:1px solid #eee}";

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::string read_or_empty(const std::string& path) {
  return file_exists(path) ? read_file(path) : std::string();
}

// The files render_report found but could not read (their sections show them as missing): the
// writers replace files atomically, so one that does not parse is damaged, not half-written.
// Set for the duration of one render_report (one thread renders one report).
thread_local std::vector<std::string>* damaged_files = nullptr;

void note_damaged(const std::string& what) {
  if (damaged_files) damaged_files->push_back(what);
}

bool load_json(rapidjson::Document& d, const std::string& path) {
  if (!file_exists(path)) return false;
  try {
    json_parse(d, read_file(path), path);
  } catch (const std::exception& e) {
    note_damaged(e.what());
    return false;
  }
  if (!d.IsObject()) note_damaged(path + ": not a JSON object");
  return d.IsObject();
}

std::string json_scalar_text(const rapidjson::Value& v) {
  if (v.IsString()) return v.GetString();
  if (v.IsBool()) return v.GetBool() ? "true" : "false";
  if (v.IsInt64()) return std::to_string(v.GetInt64());
  if (v.IsUint64()) return std::to_string(v.GetUint64());
  if (v.IsNumber()) return fmt(v.GetDouble());
  if (v.IsArray() && v.Size() == 2 && v[0].IsNumber() && v[1].IsNumber())
    return fmt(v[0].GetDouble()) + " \xC2\xB1 " + fmt(v[1].GetDouble());
  return json_compact(v);
}

// Two-column table of an object's members; nested objects become "key.sub" rows.
void object_rows(std::string& out, const rapidjson::Value& v, const std::string& prefix) {
  for (const auto& m : v.GetObject()) {
    std::string key = prefix + m.name.GetString();
    if (m.value.IsObject()) {
      object_rows(out, m.value, key + ".");
      continue;
    }
    out += "<tr><th>" + html_escape(key) + "</th><td>" + html_escape(json_scalar_text(m.value)) +
           "</td></tr>\n";
  }
}

std::string object_table(const rapidjson::Value& v) {
  std::string out = "<table>\n";
  object_rows(out, v, "");
  return out + "</table>\n";
}

std::string pre(const std::string& text) {
  return "<pre>" + html_escape(text) + "</pre>\n";
}

// `episode_metrics`: the env's per-episode metric columns (besides mean_return, ...);
// `has_success`: whether the env has a success test (without one, success_rate is a column of
// zeros that would read as a policy that never succeeds, so it is not drawn).
std::string candidate_curves(const std::string& csv_path,
                             const std::vector<std::string>& episode_metrics, bool has_success,
                             const std::string& x_column = "step") {
  if (!file_exists(csv_path)) return "<p class=\"muted\">no train.csv</p>\n";
  CsvTable t;
  try {
    t = parse_csv(read_file(csv_path), csv_path);
  } catch (const std::exception& e) {
    note_damaged(e.what());
    return "<p class=\"failed\">" + html_escape(e.what()) + "</p>\n";
  }
  const int step = t.column(x_column);
  if (step < 0 || t.rows.empty()) return "<p class=\"muted\">no rows</p>\n";
  std::vector<double> xs;
  for (const auto& r : t.rows) xs.push_back(r[step]);
  std::string out = "<div>";
  const int episodes = t.column("episodes");
  for (size_t c = 0; c < t.header.size(); ++c) {
    const std::string& name = t.header[c];
    if (name == "step" || name == "lineage_step" || name == "episodes" || name == "wall_time" ||
        name == "steps_per_s" || name.rfind("time_", 0) == 0 ||
        (name == "success_rate" && !has_success))
      continue;
    std::vector<double> px, ys;
    const bool per_episode =
        name == "mean_return" || name == "episode_length" || name == "success_rate" ||
        std::find(episode_metrics.begin(), episode_metrics.end(), name) != episode_metrics.end();
    for (size_t r = 0; r < t.rows.size(); ++r) {
      // Episode means of a report without finished episodes are 0 placeholders: skip them.
      if (per_episode && episodes >= 0 && t.rows[r][episodes] <= 0) continue;
      px.push_back(xs[r]);
      ys.push_back(t.rows[r][c]);
    }
    out += svg_line_chart(name, px, ys);
  }
  return out + "</div>\n";
}

void stats_section(std::string& out, const std::string& path) {
  rapidjson::Document d;
  if (!load_json(d, path)) {
    out += "<p class=\"muted\">no stats.json</p>\n";
    return;
  }
  // Without a success test (has_success false) the file's success_rate is a placeholder 0.
  auto has = d.FindMember("has_success");
  const bool has_success = has == d.MemberEnd() || !has->value.IsBool() || has->value.GetBool();
  out += "<table>\n";
  for (const auto& m : d.GetObject()) {
    std::string key = m.name.GetString();
    if (key == "variables" || key == "agent" || (key == "success_rate" && !has_success)) continue;
    if (m.value.IsObject()) {
      for (const auto& sub : m.value.GetObject())
        out += "<tr><th>" + html_escape(key + " " + sub.name.GetString()) + "</th><td>" +
               html_escape(json_scalar_text(sub.value)) + "</td></tr>\n";
      continue;
    }
    out += "<tr><th>" + html_escape(key) + "</th><td>" + html_escape(json_scalar_text(m.value)) +
           "</td></tr>\n";
  }
  out += "</table>\n";
  auto it = d.FindMember("variables");
  if (it == d.MemberEnd() || !it->value.IsObject() || it->value.MemberCount() == 0) return;
  out += "<table><tr><th>variable</th><th>mean \xC2\xB1 std per component</th></tr>\n";
  for (const auto& v : it->value.GetObject()) {
    std::string cells;
    if (v.value.IsArray())
      for (const auto& c : v.value.GetArray())
        cells += (cells.empty() ? "" : ", ") + json_scalar_text(c);
    out += "<tr><td>" + html_escape(v.name.GetString()) + "</td><td>" + html_escape(cells) +
           "</td></tr>\n";
  }
  out += "</table>\n";
}

void goal_section(std::string& out, const std::string& path) {
  rapidjson::Document d;
  if (!load_json(d, path)) return;
  auto it = d.FindMember("goals");
  if (it == d.MemberEnd() || !it->value.IsArray() || it->value.Size() == 0) return;
  out +=
      "<table><tr><th>goal / command</th><th>lo</th><th>hi</th><th>set by the task code</th>"
      "</tr>\n";
  for (const auto& g : it->value.GetArray()) {
    if (!g.IsObject()) continue;
    auto get = [&](const char* k) {
      auto m = g.FindMember(k);
      return m == g.MemberEnd() ? std::string() : json_scalar_text(m->value);
    };
    out += "<tr><td>" + html_escape(get("name")) + "</td><td>" + html_escape(get("lo")) +
           "</td><td>" + html_escape(get("hi")) + "</td><td>" + html_escape(get("given")) +
           "</td></tr>\n";
  }
  out += "</table>\n";
}

}  // namespace

std::string html_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string svg_line_chart(const std::string& title, const std::vector<double>& xs,
                           const std::vector<double>& ys) {
  ChartSeries s;
  s.x = xs;
  s.y = ys;
  return svg_series_chart(title, "steps", {s}, 300, 150);
}

std::string svg_series_chart(const std::string& title, const std::string& x_label,
                             const std::vector<ChartSeries>& series, int width, int height) {
  static const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                   "#9467bd", "#8c564b", "#e377c2", "#17becf"};
  const double w = width, h = height, left = 52, right = 10, top = 22, bottom = 40;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
                "viewBox=\"0 0 %d %d\">",
                width, height, width, height);
  std::string out = buf;
  out += "<text x=\"4\" y=\"15\" font-size=\"12\" font-weight=\"600\">" + html_escape(title) +
         "</text>";
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (const ChartSeries& s : series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
      double lo = i < s.lo.size() && std::isfinite(s.lo[i]) ? s.lo[i] : s.y[i];
      double hi = i < s.hi.size() && std::isfinite(s.hi[i]) ? s.hi[i] : s.y[i];
      y0 = std::min({y0, s.y[i], lo}), y1 = std::max({y1, s.y[i], hi});
    }
  if (!(x0 <= x1))
    return out + "<text x=\"" + std::to_string(width / 2 - 25) + "\" y=\"" +
           std::to_string(height / 2) + "\" font-size=\"11\" fill=\"#999\">no data</text></svg>";
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y0 -= 0.5, y1 += 0.5;
  auto sx = [&](double x) { return left + (x - x0) / (x1 - x0) * (w - left - right); };
  auto sy = [&](double y) { return h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom); };
  std::snprintf(buf, sizeof buf,
                "<rect x=\"%g\" y=\"%g\" width=\"%g\" height=\"%g\" fill=\"none\" "
                "stroke=\"#ccc\"/>",
                left, top, w - left - right, h - top - bottom);
  out += buf;
  for (size_t k = 0; k < series.size(); ++k) {
    const ChartSeries& s = series[k];
    const char* colour = kColours[k % 8];
    std::vector<size_t> ok;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) ok.push_back(i);
    if (ok.empty()) continue;
    if (s.lo.size() == s.y.size() && s.hi.size() == s.y.size()) {
      std::string band;
      for (size_t i : ok) {
        std::snprintf(buf, sizeof buf, "%s%.1f,%.1f", band.empty() ? "" : " ", sx(s.x[i]),
                      sy(s.hi[i]));
        band += buf;
      }
      for (auto it = ok.rbegin(); it != ok.rend(); ++it) {
        std::snprintf(buf, sizeof buf, " %.1f,%.1f", sx(s.x[*it]), sy(s.lo[*it]));
        band += buf;
      }
      out += std::string("<polygon fill=\"") + colour +
             "\" fill-opacity=\"0.18\" stroke=\"none\" " + "points=\"" + band + "\"/>";
    }
    std::string points;
    for (size_t i : ok) {
      std::snprintf(buf, sizeof buf, "%s%.1f,%.1f", points.empty() ? "" : " ", sx(s.x[i]),
                    sy(s.y[i]));
      points += buf;
    }
    out += std::string("<polyline fill=\"none\" stroke=\"") + colour +
           "\" stroke-width=\"1.8\" points=\"" + points + "\"/>";
    if (ok.size() == 1) {
      std::snprintf(buf, sizeof buf, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3\" fill=\"%s\"/>",
                    sx(s.x[ok[0]]), sy(s.y[ok[0]]), colour);
      out += buf;
    }
    if (s.name.empty()) continue;  // a single unnamed series needs no legend
    // legend, top-left inside the plot
    std::snprintf(buf, sizeof buf,
                  "<rect x=\"%.1f\" y=\"%.1f\" width=\"10\" height=\"3\" fill=\"%s\"/>", left + 6,
                  top + 8 + 13.0 * k, colour);
    out += buf;
    std::snprintf(buf, sizeof buf, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"10\">", left + 20,
                  top + 12 + 13.0 * k);
    out += buf + html_escape(s.name) + "</text>";
  }
  auto label = [&](double x, double y, const std::string& text, const char* anchor) {
    std::snprintf(buf, sizeof buf,
                  "<text x=\"%.1f\" y=\"%.1f\" font-size=\"9\" fill=\"#555\" "
                  "text-anchor=\"%s\">",
                  x, y, anchor);
    out += buf + html_escape(text) + "</text>";
  };
  label(left - 3, top + 8, fmt(y1), "end");
  label(left - 3, h - bottom, fmt(y0), "end");
  label(left, h - bottom + 12, fmt(x0), "start");
  label(w - right, h - bottom + 12, fmt(x1), "end");
  label((left + w - right) / 2, h - 8, x_label, "middle");
  return out + "</svg>";
}

std::string run_curve_section(const std::string& dir, bool has_success) {
  const std::string path = dir + "/curve.csv";
  if (!file_exists(path))
    return "<p class=\"muted\">no curve.csv yet (written after each decision; "
           "--curve-episodes 0 turns it off)</p>\n";
  CsvTable t;
  try {
    t = parse_csv(read_file(path), path);
  } catch (const std::exception& e) {
    note_damaged(e.what());
    return "<p class=\"failed\">" + html_escape(e.what()) + "</p>\n";
  }
  const int x = t.column("lineage_step");
  if (x < 0 || t.rows.empty()) return "<p class=\"muted\">curve.csv has no points</p>\n";
  std::vector<size_t> shown;  // columns of the table; charts for those after the first four
  for (size_t c = 0; c < t.header.size(); ++c)
    if (has_success || t.header[c] != "success_rate") shown.push_back(c);
  std::string out =
      "<p>The target task (target ranges, the env's own success test and metrics, return = its "
      "built-in reward) evaluated during training with deterministic actions on the same env "
      "streams at every point; x = env steps of the chosen lineage (the steps of every "
      "candidate are in the table).</p>\n<div>";
  for (size_t c : shown) {
    const std::string& h = t.header[c];
    if (h == "lineage_step" || h == "all_candidates_step" || h == "subtask" || h == "candidate")
      continue;
    ChartSeries s;
    s.name = h;
    for (const auto& r : t.rows) s.x.push_back(r[x]), s.y.push_back(r[c]);
    out += svg_series_chart(h, "env steps (chosen lineage)", {s}, 340, 200);
  }
  out += "</div>\n<details><summary>Curve points</summary><table>\n<tr>";
  for (size_t c : shown) out += "<th>" + html_escape(t.header[c]) + "</th>";
  out += "</tr>\n";
  for (const auto& r : t.rows) {
    out += "<tr>";
    for (size_t c : shown) out += "<td>" + fmt(r[c]) + "</td>";
    out += "</tr>\n";
  }
  return out + "</table></details>\n";
}

std::string render_report(const std::string& dir) {
  const std::string config_path = dir + "/config.json";
  if (!file_exists(config_path))
    throw std::runtime_error(dir + " is not a run directory (no config.json)");
  RunConfig config = parse_run_config(read_file(config_path), config_path);
  std::vector<std::string> metric_names;
  bool has_success = true;  // an env this build does not know: show every column
  try {
    const EnvSpec& spec = find_env_spec(config.env);
    metric_names = spec.metric_names;
    has_success = env_has_success(spec);
  } catch (const std::exception&) {
  }
  RunProgress progress;
  if (file_exists(dir + "/progress.json"))
    progress = parse_run_progress(read_file(dir + "/progress.json"), dir + "/progress.json");
  rapidjson::Document metrics;
  const bool finished = load_json(metrics, dir + "/metrics.json");
  std::string llm = config.llm;
  if (finished)
    if (auto it = metrics.FindMember("llm"); it != metrics.MemberEnd() && it->value.IsString())
      llm = it->value.GetString();

  std::string out =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" +
      html_escape("CurricuLLM run " + config.env + " / " + method_name(config.method)) +
      "</title>\n<style>" + kStyle + "</style></head><body>\n";
  out += "<h1>CurricuLLM run: " + html_escape(config.env) + " / " +
         html_escape(method_name(config.method)) + " / seed " + std::to_string(config.seed) +
         "</h1>\n";
  out += "<p>Run directory <code>" + html_escape(dir) + "</code>; LLM: " + html_escape(llm) +
         "; protocol " + html_escape(protocol_name(config.protocol)) + "; created " +
         html_escape(config.created) + ".</p>\n";

  if (config.protocol == Protocol::kPaper)
    if (std::string shortfall = paper_budget_shortfall(config); !shortfall.empty())
      out += "<p><strong>Protocol paper, below the paper's budget:</strong> " +
             html_escape(shortfall) + ".</p>\n";
  out += "<h2 id=\"config\">Configuration</h2>\n";
  rapidjson::Document cfg;
  if (load_json(cfg, config_path)) out += object_table(cfg);

  out += "<h2 id=\"final-metrics\">Final metrics</h2>\n";
  if (finished) {
    out +=
        "<p>The chosen policy on the target task (target command/goal ranges; return = the "
        "env's built-in reward).</p>\n";
    if (auto it = metrics.FindMember("final"); it != metrics.MemberEnd() && it->value.IsObject())
      out += object_table(it->value);
    rapidjson::Document rest;
    rest.CopyFrom(metrics, rest.GetAllocator());
    rest.RemoveMember("final");
    rest.RemoveMember("subtasks");
    out += object_table(rest);
  } else {
    out += "<p class=\"muted\">not finished: no metrics.json yet</p>\n";
  }

  out +=
      "<h2 id=\"curve\">Learning curve (target task)</h2>\n" + run_curve_section(dir, has_success);

  out += "<h2 id=\"curriculum\">Curriculum</h2>\n";
  rapidjson::Document curriculum;
  std::vector<std::string> names;
  if (load_json(curriculum, dir + "/curriculum.json") && curriculum.HasMember("subtasks") &&
      curriculum["subtasks"].IsArray()) {
    out += "<ol>\n";
    for (const auto& s : curriculum["subtasks"].GetArray()) {
      auto get = [&](const char* k) {
        auto m = s.FindMember(k);
        return m != s.MemberEnd() && m->value.IsString() ? std::string(m->value.GetString())
                                                         : std::string();
      };
      names.push_back(get("name"));
      out += "<li><a href=\"#subtask-" + std::to_string(names.size()) + "\"><b>" +
             html_escape(get("name")) + "</b></a>: " + html_escape(get("description")) +
             "<br><span class=\"muted\">Reason: " + html_escape(get("reason")) + "</span></li>\n";
    }
    out += "</ol>\n";
  } else {
    out += "<p class=\"muted\">no curriculum yet</p>\n";
  }

  for (size_t i = 0; i < progress.subtasks.size(); ++i) {
    const int n = static_cast<int>(i) + 1;
    const SubtaskProgress& sp = progress.subtasks[i];
    const std::string sdir = dir + "/subtask_" + std::to_string(n);
    out += "<h2 id=\"subtask-" + std::to_string(n) + "\">Subtask " + std::to_string(n) +
           (i < names.size() ? ": " + html_escape(names[i]) : "") + "</h2>\n";
    rapidjson::Document decision;
    if (load_json(decision, sdir + "/decision.json")) {
      std::string reason = decision.HasMember("reason") && decision["reason"].IsString()
                               ? decision["reason"].GetString()
                               : "";
      out += "<p class=\"chosen\"><b>Decision: Agent " + std::to_string(sp.chosen) +
             "</b></p><p>Reason: " + html_escape(reason) + "</p>\n";
    } else {
      out += "<p class=\"muted\">no decision yet</p>\n";
    }
    for (size_t k = 0; k < sp.candidates.size(); ++k) {
      const int agent = static_cast<int>(k) + 1;
      const CandidateProgress& c = sp.candidates[k];
      const std::string cdir = sdir + "/candidate_" + std::to_string(agent);
      const bool chosen = sp.chosen == agent;
      out += std::string("<details id=\"candidate-") + std::to_string(n) + "-" +
             std::to_string(agent) + "\"" + (chosen ? " open" : "") + "><summary>Candidate " +
             std::to_string(agent) + " — " + candidate_state_name(c.state) +
             (chosen ? " <span class=\"chosen\">(chosen)</span>" : "") + "</summary>\n";
      if (c.state == CandidateState::kFailed)
        out += "<p class=\"failed\">FAILED: " + html_escape(c.reason) + "</p>\n";
      if (c.resumed_from > 0)
        out += "<p class=\"muted\">Training resumed at env step " + std::to_string(c.resumed_from) +
               " from a resume point (its envs started new episodes there; not bitwise an "
               "uninterrupted run).</p>\n";
      goal_section(out, cdir + "/goal.json");
      std::string reward = read_or_empty(cdir + "/reward.cpp");
      if (!reward.empty()) out += "<h4>Reward code (reward.cpp)</h4>\n" + pre(reward);
      std::string log = read_or_empty(cdir + "/compile.log");
      out += "<h4>Compile log</h4>\n" + (log.empty()
                                             ? std::string("<p class=\"muted\">empty (compiled "
                                                           "cleanly)</p>\n")
                                             : pre(log));
      out += "<h4>Training curves (train.csv)</h4>\n" +
             candidate_curves(cdir + "/train.csv", metric_names, has_success);
      if (file_exists(cdir + "/curve.csv"))
        out += "<h4>Target-task curve (curve.csv)</h4>\n" +
               candidate_curves(cdir + "/curve.csv", metric_names, has_success, "lineage_step");
      out += "<h4>Evaluation statistics (stats.json)</h4>\n";
      stats_section(out, cdir + "/stats.json");
      out += "</details>\n";
    }
  }

  out += "<h2 id=\"timing\">Timing</h2>\n";
  rapidjson::Document timing;
  if (load_json(timing, dir + "/timing.json")) {
    out += "<p>Wall-clock seconds of the last process that worked on the run.</p>\n" +
           object_table(timing);
  } else {
    out += "<p class=\"muted\">no timing.json yet</p>\n";
  }
  out += "</body></html>\n";
  return out;
}

std::string write_report(const std::string& dir, std::vector<std::string>* damaged) {
  std::vector<std::string> found;
  damaged_files = &found;
  std::string html;
  try {
    html = render_report(dir);
  } catch (...) {
    damaged_files = nullptr;
    throw;
  }
  damaged_files = nullptr;
  if (!found.empty()) {  // said first, where a reader looks
    std::string note =
        "<div class=\"failed\"><p>Files of this run that could not be read "
        "(their sections show them as missing):</p><ul>\n";
    for (const std::string& f : found) note += "<li>" + html_escape(f) + "</li>\n";
    const size_t body = html.find("<body>");
    html.insert(body == std::string::npos ? 0 : body + 6, note + "</ul></div>\n");
  }
  const std::string path = dir + "/report.html";
  write_file_atomic(path, html);
  if (damaged) *damaged = found;
  return path;
}

}  // namespace curricullm
