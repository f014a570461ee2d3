#include "curriculum/statistics.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <regex>

#include "curriculum/text_util.h"

namespace curricullm {

MeanStd mean_and_std(const std::vector<double>& values) {
  if (values.empty()) return {};
  double n = 0, mean = 0, m2 = 0;
  for (double x : values) {
    n += 1;
    double d = x - mean;
    mean += d / n;
    m2 += d * (x - mean);
  }
  return {mean, std::sqrt(m2 / n)};
}

namespace {

const char* kPlusMinus = " \xC2\xB1 ";  // " ± "

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  std::string s = buf;
  return s == "-0" ? "0" : s;
}

std::string mean_std(const MeanStd& m) {
  return num(m.mean) + kPlusMinus + num(m.std);
}

std::string percent(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", 100.0 * fraction);
  return buf;
}

}  // namespace

namespace {

std::string format_paper_statistics(const StatisticsReport& report) {
  std::string out = "Rollout statistics (one rollout of " +
                    std::to_string(report.paper_rollout_steps) + " steps per agent):\n";
  auto value = [&](const MeanStd& m) { return report.paper_std ? mean_std(m) : num(m.mean); };
  for (const CandidateStatistics& a : report.agents) {
    out += "Agent " + std::to_string(a.agent - 1 + report.first_agent_number) + ":";
    if (a.failed) {
      out += " FAILED (" + flatten_lines(a.failure) + "). Do not choose this agent.\n";
      continue;
    }
    out += "\n";
    if (report.paper_episode_length)
      out += "  episode length: " + num(a.episode_length.mean) + " steps\n";
    for (const VariableStatistics& v : a.variables) {
      std::vector<std::string> parts;
      for (const MeanStd& c : v.components) parts.push_back(value(c));
      out += "  " + v.name + ": " + (parts.size() == 1 ? parts[0] : "[" + join(parts, ", ") + "]") +
             "\n";
    }
  }
  return out;
}

}  // namespace

std::string format_statistics(const StatisticsReport& report) {
  if (report.paper_rollout_steps > 0) return format_paper_statistics(report);
  std::string out = "Rollout statistics (" + std::to_string(report.episodes_per_agent) +
                    " episodes per agent; max episode length " +
                    std::to_string(report.max_episode_steps) +
                    " steps = " + num(report.max_episode_steps * report.control_dt) + " s):\n";
  for (const CandidateStatistics& a : report.agents) {
    out += "Agent " + std::to_string(a.agent - 1 + report.first_agent_number) + ":";
    if (a.failed) {
      out += " FAILED (" + flatten_lines(a.failure) + "). Do not choose this agent.\n";
      continue;
    }
    out += "\n  episode length: " + mean_std(a.episode_length) + " steps\n";
    if (!a.terminations.empty()) {
      std::vector<std::string> parts;
      for (const auto& [cause, fraction] : a.terminations)
        parts.push_back(cause + " " + percent(fraction));
      out += "  termination: " + join(parts, ", ") + "\n";
    }
    if (a.has_success) out += "  success rate: " + percent(a.success_rate) + "\n";
    for (const auto& [name, m] : a.metrics) out += "  metric " + name + ": " + mean_std(m) + "\n";
    for (const VariableStatistics& v : a.variables) {
      out += "  " + v.name + ": ";
      if (v.components.size() == 1) {
        out += mean_std(v.components[0]) + "\n";
        continue;
      }
      std::vector<std::string> parts;
      for (const MeanStd& c : v.components) parts.push_back(mean_std(c));
      out += "[" + join(parts, ", ") + "]\n";
    }
  }
  return out;
}

namespace {

bool parse_mean_std(const std::string& text, MeanStd& out) {
  size_t pm = text.find(trim(kPlusMinus));
  if (pm == std::string::npos) return false;
  std::string a = trim(text.substr(0, pm)), b = trim(text.substr(pm + 2));
  char* end = nullptr;
  out.mean = std::strtod(a.c_str(), &end);
  if (a.empty() || *end) return false;
  out.std = std::strtod(b.c_str(), &end);
  return !b.empty() && !*end;
}

bool parse_percent(const std::string& text, double& out) {
  std::string t = trim(text);
  if (t.empty() || t.back() != '%') return false;
  char* end = nullptr;
  std::string n = t.substr(0, t.size() - 1);
  out = std::strtod(n.c_str(), &end) / 100.0;
  return !n.empty() && !*end;
}

}  // namespace

ParseResult<StatisticsReport> parse_statistics(const std::string& text) {
  using Result = ParseResult<StatisticsReport>;
  static const std::regex header_re(
      R"(^Rollout statistics \((\d+) episodes per agent; max episode length (\d+) steps = ([^ ]+) s\):$)");
  static const std::regex paper_header_re(
      R"(^Rollout statistics \(one rollout of (\d+) steps per agent\):$)");
  static const std::regex agent_re(R"(^Agent (\d+):(.*)$)");
  std::vector<std::string> lines = split_lines(text);
  size_t i = 0;
  StatisticsReport report;
  std::smatch m;
  bool paper = false;
  for (; i < lines.size(); ++i) {
    if (std::regex_match(lines[i], m, header_re)) break;
    if (std::regex_match(lines[i], m, paper_header_re)) {
      paper = true;
      break;
    }
  }
  if (i == lines.size()) return Result::failure("no 'Rollout statistics' section found");
  if (paper) {
    report.paper_rollout_steps = std::atoi(m[1].str().c_str());
  } else {
    report.episodes_per_agent = std::atoi(m[1].str().c_str());
    report.max_episode_steps = std::atoi(m[2].str().c_str());
    double seconds = std::strtod(m[3].str().c_str(), nullptr);
    report.control_dt = report.max_episode_steps > 0 ? seconds / report.max_episode_steps : 0;
  }
  // The paper format may print a plain mean where the full one prints "mean ± std".
  auto read_value = [&](const std::string& text, MeanStd& out) {
    if (parse_mean_std(text, out)) return true;
    if (!paper) return false;
    char* end = nullptr;
    out = MeanStd{std::strtod(text.c_str(), &end), 0};
    return !text.empty() && !*end;
  };
  auto bad = [](const std::string& line) {
    return Result::failure("statistics line '" + line + "' is not understood");
  };
  for (++i; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (std::regex_match(line, m, agent_re)) {
      CandidateStatistics a;
      a.agent = std::atoi(m[1].str().c_str());
      std::string rest = trim(m[2].str());
      if (rest.rfind("FAILED (", 0) == 0) {
        a.failed = true;
        size_t close = rest.rfind("). Do not choose");
        a.failure = rest.substr(8, close == std::string::npos ? std::string::npos : close - 8);
      } else if (!rest.empty()) {
        return bad(line);
      }
      report.agents.push_back(std::move(a));
      continue;
    }
    if (line.rfind("  ", 0) != 0 || report.agents.empty() || report.agents.back().failed) break;
    CandidateStatistics& a = report.agents.back();
    std::string body = trim(line);
    size_t colon = body.find(": ");
    if (colon == std::string::npos) return bad(line);
    std::string key = body.substr(0, colon), value = trim(body.substr(colon + 2));
    if (key == "episode length") {
      if (value.size() < 6 || value.substr(value.size() - 6) != " steps" ||
          !read_value(value.substr(0, value.size() - 6), a.episode_length))
        return bad(line);
      if (paper) report.paper_episode_length = true;
    } else if (key == "termination") {
      for (const std::string& part : split(value, ", ")) {
        size_t sp = part.rfind(' ');
        double f = 0;
        if (sp == std::string::npos || !parse_percent(part.substr(sp + 1), f)) return bad(line);
        a.terminations.emplace_back(part.substr(0, sp), f);
      }
    } else if (key == "success rate") {
      if (!parse_percent(value, a.success_rate)) return bad(line);
      a.has_success = true;
    } else if (key.rfind("metric ", 0) == 0) {
      MeanStd ms;
      if (!parse_mean_std(value, ms)) return bad(line);
      a.metrics.emplace_back(key.substr(7), ms);
    } else {
      VariableStatistics v;
      v.name = key;
      std::string inner = value;
      if (!inner.empty() && inner.front() == '[') {
        if (inner.back() != ']') return bad(line);
        inner = inner.substr(1, inner.size() - 2);
      }
      for (const std::string& part : split(inner, ", ")) {
        MeanStd ms;
        if (!read_value(part, ms)) return bad(line);
        if (paper && part.find(trim(kPlusMinus)) == std::string::npos) report.paper_std = false;
        v.components.push_back(ms);
      }
      a.variables.push_back(std::move(v));
    }
  }
  if (report.agents.empty()) return Result::failure("the statistics list no agents");
  return Result::success(std::move(report));
}

StatisticsReport make_report(const EnvSpec& spec, int episodes,
                             std::vector<CandidateStatistics> agents) {
  StatisticsReport r;
  r.episodes_per_agent = episodes;
  r.max_episode_steps = spec.max_episode_steps;
  r.control_dt = spec.control_dt;
  r.agents = std::move(agents);
  return r;
}

CandidateStatistics failed_candidate(int agent, const std::string& failure) {
  CandidateStatistics c;
  c.agent = agent;
  c.failed = true;
  c.failure = flatten_lines(failure);
  return c;
}

void StatisticsAccumulator::Welford::add(double x) {
  n += 1;
  double d = x - mean;
  mean += d / n;
  m2 += d * (x - mean);
}

MeanStd StatisticsAccumulator::Welford::get() const {
  return {mean, n > 0 ? std::sqrt(m2 / n) : 0.0};  // population std over the rollout
}

StatisticsAccumulator::StatisticsAccumulator(const EnvSpec& spec, bool has_success)
    : spec_(spec),
      has_success_(has_success),
      columns_(spec.schema.num_columns()),
      metrics_(spec.metric_names.size()),
      cause_counts_(kFirstEnvCause + spec.termination_causes.size(), 0) {}

void StatisticsAccumulator::add_state(const float* columns) {
  for (size_t c = 0; c < columns_.size(); ++c) columns_[c].add(columns[c]);
}

void StatisticsAccumulator::add_episode(int length, int cause, bool success, const float* metrics) {
  ++episodes_;
  length_.add(length);
  if (cause >= 0 && cause < static_cast<int>(cause_counts_.size())) ++cause_counts_[cause];
  if (success) ++successes_;
  for (size_t k = 0; k < metrics_.size(); ++k) metrics_[k].add(metrics[k]);
}

CandidateStatistics StatisticsAccumulator::finish(int agent) const {
  CandidateStatistics c;
  c.agent = agent;
  c.episodes = episodes_;
  c.episode_length = length_.get();
  double n = episodes_ > 0 ? episodes_ : 1;
  for (int cause = kCauseTimeout; cause < static_cast<int>(cause_counts_.size()); ++cause)
    c.terminations.emplace_back(spec_.cause_name(cause), cause_counts_[cause] / n);
  c.has_success = has_success_;
  c.success_rate = successes_ / n;
  for (size_t k = 0; k < metrics_.size(); ++k)
    c.metrics.emplace_back(spec_.metric_names[k], metrics_[k].get());
  const Schema& schema = spec_.schema;
  for (int v = 0; v < schema.num_variables(); ++v) {
    VariableStatistics vs;
    vs.name = schema.variables()[v].name;
    for (int k = 0; k < schema.variables()[v].width; ++k)
      vs.components.push_back(columns_[schema.first_column(v) + k].get());
    c.variables.push_back(std::move(vs));
  }
  return c;
}

}  // namespace curricullm
