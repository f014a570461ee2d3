#include "curriculum/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "core/io.h"
#include "curriculum/json_util.h"
#include "curriculum/loop_train.h"
#include "curriculum/run_dir.h"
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

bool load_json(rapidjson::Document& d, const std::string& path) {
  if (!file_exists(path)) return false;
  try {
    json_parse(d, read_file(path), path);
  } catch (const std::exception&) {
    return false;
  }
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
  rapidjson::StringBuffer b;
  rapidjson::Writer<rapidjson::StringBuffer> w(b);
  v.Accept(w);
  return std::string(b.GetString(), b.GetSize());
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

// `episode_metrics`: the env's per-episode metric columns (besides mean_return, ...).
std::string candidate_curves(const std::string& csv_path,
                             const std::vector<std::string>& episode_metrics) {
  if (!file_exists(csv_path)) return "<p class=\"muted\">no train.csv</p>\n";
  CsvTable t;
  try {
    t = parse_csv(read_file(csv_path), csv_path);
  } catch (const std::exception& e) {
    return "<p class=\"failed\">" + html_escape(e.what()) + "</p>\n";
  }
  const int step = t.column("step");
  if (step < 0 || t.rows.empty()) return "<p class=\"muted\">train.csv has no rows</p>\n";
  std::vector<double> xs;
  for (const auto& r : t.rows) xs.push_back(r[step]);
  std::string out = "<div>";
  const int episodes = t.column("episodes");
  for (size_t c = 0; c < t.header.size(); ++c) {
    const std::string& name = t.header[c];
    if (name == "step" || name == "episodes" || name == "wall_time" || name == "steps_per_s" ||
        name.rfind("time_", 0) == 0)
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
  out += "<table>\n";
  for (const auto& m : d.GetObject()) {
    std::string key = m.name.GetString();
    if (key == "variables" || key == "agent") continue;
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
  const double w = 300, h = 150, left = 48, right = 8, top = 20, bottom = 22;
  std::string out =
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"300\" height=\"150\" "
      "viewBox=\"0 0 300 150\"><text x=\"4\" y=\"14\" font-size=\"11\">" +
      html_escape(title) + "</text>";
  std::vector<double> px, py;
  for (size_t i = 0; i < xs.size() && i < ys.size(); ++i)
    if (std::isfinite(xs[i]) && std::isfinite(ys[i])) px.push_back(xs[i]), py.push_back(ys[i]);
  if (px.empty())
    return out + "<text x=\"110\" y=\"80\" font-size=\"11\" fill=\"#999\">no data</text></svg>";
  double x0 = *std::min_element(px.begin(), px.end()), x1 = *std::max_element(px.begin(), px.end());
  double y0 = *std::min_element(py.begin(), py.end()), y1 = *std::max_element(py.begin(), py.end());
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y0 -= 0.5, y1 += 0.5;
  auto sx = [&](double x) { return left + (x - x0) / (x1 - x0) * (w - left - right); };
  auto sy = [&](double y) { return h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom); };
  char buf[128];
  std::snprintf(
      buf, sizeof buf,
      "<rect x=\"%g\" y=\"%g\" width=\"%g\" height=\"%g\" fill=\"none\" stroke=\"#ccc\"/>", left,
      top, w - left - right, h - top - bottom);
  out += buf;
  std::string points;
  for (size_t i = 0; i < px.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.1f,%.1f", i ? " " : "", sx(px[i]), sy(py[i]));
    points += buf;
  }
  out +=
      "<polyline fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"1.5\" points=\"" + points + "\"/>";
  if (px.size() == 1) {
    std::snprintf(buf, sizeof buf, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"2.5\" fill=\"#1f77b4\"/>",
                  sx(px[0]), sy(py[0]));
    out += buf;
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
  label(left, h - 8, fmt(x0), "start");
  label(w - right, h - 8, fmt(x1) + " steps", "end");
  return out + "</svg>";
}

std::string render_report(const std::string& dir) {
  const std::string config_path = dir + "/config.json";
  if (!file_exists(config_path))
    throw std::runtime_error(dir + " is not a run directory (no config.json)");
  RunConfig config = parse_run_config(read_file(config_path), config_path);
  std::vector<std::string> metric_names;
  try {
    metric_names = find_env_spec(config.env).metric_names;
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

  std::string out = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" +
                    html_escape("CurricuLLM run " + config.env + " / " + config.method) +
                    "</title>\n<style>" + kStyle + "</style></head><body>\n";
  out += "<h1>CurricuLLM run: " + html_escape(config.env) + " / " + html_escape(config.method) +
         " / seed " + std::to_string(config.seed) + "</h1>\n";
  out += "<p>Run directory <code>" + html_escape(dir) + "</code>; LLM: " + html_escape(llm) +
         "; created " + html_escape(config.created) + ".</p>\n";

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
      goal_section(out, cdir + "/goal.json");
      std::string reward = read_or_empty(cdir + "/reward.cpp");
      if (!reward.empty()) out += "<h4>Reward code (reward.cpp)</h4>\n" + pre(reward);
      std::string log = read_or_empty(cdir + "/compile.log");
      out += "<h4>Compile log</h4>\n" + (log.empty()
                                             ? std::string("<p class=\"muted\">empty (compiled "
                                                           "cleanly)</p>\n")
                                             : pre(log));
      out += "<h4>Training curves (train.csv)</h4>\n" +
             candidate_curves(cdir + "/train.csv", metric_names);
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

std::string write_report(const std::string& dir) {
  std::string path = dir + "/report.html";
  write_file_atomic(path, render_report(dir));
  return path;
}

}  // namespace curricullm
