#include "curriculum/prompts.h"

#include <cstdio>
#include <map>
#include <stdexcept>

#include "curriculum/builtin_designer.h"
#include "curriculum/text_util.h"
#include "kernels/codegen.h"

namespace curricullm {

namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// One function of reward_api.h: its signature text and whether it is an array template.
struct ApiFunction {
  std::string name;
  std::string signature;  // "float clampf(float x, float lo, float hi)"
  bool array_template = false;
};

// Parses reward_api.h's text: every `float NAME(...)` declaration or definition outside the
// implementation namespace `curricullm_api`, in order.
std::vector<ApiFunction> parse_api_functions() {
  std::vector<ApiFunction> out;
  bool in_impl = false, after_template = false;
  for (const std::string& raw : split_lines(reward_api_header_text())) {
    std::string line = trim(raw);
    if (line.rfind("namespace curricullm_api", 0) == 0) in_impl = true;
    if (in_impl) {
      if (line.rfind("}  // namespace", 0) == 0) in_impl = false;
      continue;
    }
    if (line.rfind("template", 0) == 0) {
      after_template = true;
      continue;
    }
    std::string rest = line;
    if (rest.rfind("inline ", 0) == 0) rest = rest.substr(7);
    if (rest.rfind("float ", 0) != 0) {
      after_template = false;
      continue;
    }
    size_t open = rest.find('(');
    if (open == std::string::npos) continue;
    std::string name = trim(rest.substr(6, open - 6));
    int depth = 0;
    size_t close = open;
    for (; close < rest.size(); ++close) {
      if (rest[close] == '(') ++depth;
      if (rest[close] == ')' && --depth == 0) break;
    }
    if (close >= rest.size()) continue;
    out.push_back({name, "float " + name + rest.substr(open, close - open + 1), after_template});
    after_template = false;
  }
  return out;
}

std::string current_index_text(int index) {
  return "task " + std::to_string(index);
}

// The list texts end with a newline; templates put their own line breaks around placeholders.
std::string chomp(std::string s) {
  while (!s.empty() && s.back() == '\n') s.pop_back();
  return s;
}

// The system prompt template of `name` for the protocol: the family's own under kPaper.
const std::string& system_template(const std::string& name, const EnvSpec& spec,
                                   Protocol protocol) {
  if (protocol == Protocol::kFull) return prompt_template(name);
  const std::string family = paper_family(spec);
  if (family.empty())
    throw std::invalid_argument("--protocol paper: env '" + spec.name +
                                "' belongs to none of the paper's env families");
  return prompt_template(family + "/" + name);
}

std::string system_template_name(const std::string& name, const EnvSpec& spec, Protocol protocol) {
  return protocol == Protocol::kFull ? name : paper_family(spec) + "/" + name;
}

}  // namespace

std::string paper_family(const EnvSpec& spec) {
  if (spec.goal.dim > 0) return "gym";
  if (design_family(spec) == DesignFamily::kLocomotion) return "locomotion";
  return "";
}

EnvSpec protocol_env_spec(const EnvSpec& spec, Protocol protocol) {
  EnvSpec out = spec;
  if (protocol == Protocol::kFull) return out;
  out.schema = rescaled_schema(spec.schema, spec.paper_scales);
  for (GoalDimension& g : out.goal_space) {
    const bool fixed = design_family(spec) == DesignFamily::kManipulation ||
                       (paper_family(spec) == "locomotion" && g.name == "ang_vel_z");
    if (fixed) {
      if (g.name == "ang_vel_z") g.target_lo = -1.0f, g.target_hi = 1.0f;
      g.fixed = true;
    }
    if (g.name == "goal_dist_threshold") {
      g.choices = {5.0f, 8.0f, g.target_hi};  // the target's value is the official "None"
      g.outer_lo = 5.0f;
    }
  }
  return out;
}

std::vector<std::string> reward_api_functions() {
  std::vector<std::string> names;
  for (const ApiFunction& f : parse_api_functions()) names.push_back(f.name);
  return names;
}

std::string reward_api_text(const Schema& schema) {
  std::string out =
      "Functions you may call (the whole reward API; nothing else exists in the sandbox):\n";
  for (const ApiFunction& f : parse_api_functions()) out += "  " + f.signature + "\n";
  // Example calls built from the schema's own array fields: the widest one and the next.
  const Variable* widest = nullptr;
  const Variable* other = nullptr;
  for (const Variable& v : schema.variables())
    if (v.width > 1 && (!widest || v.width > widest->width)) widest = &v;
  for (const Variable& v : schema.variables())
    if (v.width > 1 && &v != widest && !other) other = &v;
  std::string example;
  if (widest) example = "sum_sq(s." + widest->name + ")";
  if (other) example += " or norm(s." + other->name + ")";
  out += "The array helpers (those with N) take a whole array field of State";
  out += example.empty() ? "" : ", e.g. " + example;
  out += "; N is the field's width.\n";
  return out;
}

std::string variables_text(const Schema& schema) {
  std::string out;
  for (const Variable& v : schema.variables()) {
    out += "- " + v.name;
    out += v.width > 1 ? " (" + std::to_string(v.width) + " values)" : std::string(" (scalar)");
    if (!v.unit.empty()) out += " [" + v.unit + "]";
    out += ": " + v.description;
    bool unscaled = true;
    for (float s : v.scales) unscaled = unscaled && s == 1.0f;
    if (!unscaled) {
      std::vector<std::string> scales;
      for (float s : v.scales) scales.push_back(num(s));
      out += "; normalised: raw value x " + join(scales, ", ");
    }
    out += "\n";
  }
  return out;
}

std::string goal_space_text(const EnvSpec& spec) {
  if (spec.goal_space.empty()) return "(this environment has no command/goal space)\n";
  std::string out;
  for (const GoalDimension& g : spec.goal_space) {
    std::string unit = g.unit.empty() ? "" : " " + g.unit;
    out += "- " + g.name + ": " + g.description + "; target range [" + format_number(g.target_lo) +
           ", " + format_number(g.target_hi) + "]" + unit;
    if (!g.choices.empty()) {
      std::vector<std::string> values;
      for (float c : g.choices) values.push_back(format_number(c));
      out += "; allowed: one of " + join(values, ", ") + unit + " (as [v, v])\n";
    } else if (g.fixed) {
      out += "; fixed: it cannot be changed\n";
    } else {
      out += "; allowed bounds [" + format_number(g.outer_lo) + ", " + format_number(g.outer_hi) +
             "]" + unit + "\n";
    }
  }
  return out;
}

int min_healthy_episode_length(const EnvSpec& spec) {
  return spec.max_episode_steps / 10;
}

Prompt curriculum_prompt(const EnvSpec& spec, int max_tasks, Protocol protocol) {
  Prompt p;
  p.system = fill_template(system_template_name("curriculum_system", spec, protocol),
                           system_template("curriculum_system", spec, protocol),
                           {{"max_tasks", std::to_string(max_tasks)}});
  p.user = fill_template("curriculum_user", prompt_template("curriculum_user"),
                         {{"env_name", spec.name},
                          {"robot_description", spec.robot_description},
                          {"target_task", spec.target_task},
                          {"initial_state", spec.initial_state},
                          {"goal_space", chomp(goal_space_text(spec))},
                          {"variables", chomp(variables_text(spec.schema))},
                          {"max_tasks", std::to_string(max_tasks)}});
  return p;
}

Prompt taskcode_prompt(const EnvSpec& spec, const Subtask& current, int current_index,
                       const std::vector<ChosenTask>& history, Protocol protocol) {
  std::string goal_example = format_goal_block(spec, spec.target_ranges());
  Prompt p;
  p.system = fill_template(system_template_name("taskcode_system", spec, protocol),
                           system_template("taskcode_system", spec, protocol),
                           {{"goal_example", goal_example}});
  std::string chain;
  for (size_t i = 0; i < history.size(); ++i) {
    const ChosenTask& h = history[i];
    std::string code = h.reward_source;
    if (!code.empty() && code.back() != '\n') code += '\n';
    std::string goal = h.goal_block;
    if (!goal.empty() && goal.back() != '\n') goal += '\n';
    chain += fill_template("taskcode_history", prompt_template("taskcode_history"),
                           {{"index", std::to_string(i + 1)},
                            {"name", h.task.name},
                            {"description", h.task.description},
                            {"reason", h.task.reason},
                            {"code", code},
                            {"goal", goal}});
  }
  p.user = fill_template("taskcode_user", prompt_template("taskcode_user"),
                         {{"env_name", spec.name},
                          {"robot_description", spec.robot_description},
                          {"target_task", spec.target_task},
                          {"goal_space", chomp(goal_space_text(spec))},
                          {"state_struct", state_struct_source(spec.schema)},
                          {"api", chomp(reward_api_text(spec.schema))},
                          {"history", chain},
                          {"current_index", current_index_text(current_index)},
                          {"current_name", current.name},
                          {"current_description", current.description},
                          {"current_reason", current.reason}});
  return p;
}

Prompt evaluation_prompt(const EnvSpec& spec, const Subtask& current, int current_index,
                         const std::vector<ChosenTask>& history, const StatisticsReport& stats,
                         Protocol protocol) {
  int min_len = min_healthy_episode_length(spec);
  int agents = static_cast<int>(stats.agents.size());
  std::map<std::string, std::string> rules = {{"num_agents", std::to_string(agents)}};
  if (protocol == Protocol::kFull) {
    rules["min_episode_length"] = std::to_string(min_len);
    rules["min_episode_seconds"] = num(min_len * spec.control_dt);
  } else if (paper_family(spec) == "locomotion") {
    rules["min_episode_length"] = "100";  // the official humanoid evaluation prompt's rule
  }
  Prompt p;
  p.system = fill_template(system_template_name("evaluation_system", spec, protocol),
                           system_template("evaluation_system", spec, protocol), rules);
  std::string previous;
  for (size_t i = 0; i < history.size(); ++i)
    previous += fill_template("evaluation_previous", prompt_template("evaluation_previous"),
                              {{"index", std::to_string(i + 1)},
                               {"name", history[i].task.name},
                               {"description", history[i].task.description},
                               {"reason", history[i].task.reason}});
  p.user = fill_template("evaluation_user", prompt_template("evaluation_user"),
                         {{"env_name", spec.name},
                          {"robot_description", spec.robot_description},
                          {"target_task", spec.target_task},
                          {"goal_space", chomp(goal_space_text(spec))},
                          {"variables", chomp(variables_text(spec.schema))},
                          {"previous_tasks", previous},
                          {"current_index", current_index_text(current_index)},
                          {"current_name", current.name},
                          {"current_description", current.description},
                          {"current_reason", current.reason},
                          {"statistics", format_statistics(stats)},
                          {"first_agent", std::to_string(stats.first_agent_number)},
                          {"last_agent", std::to_string(stats.first_agent_number + agents - 1)}});
  return p;
}

ChatRequest make_request(const Prompt& prompt, const std::string& model, double temperature, int n,
                         const RequestTag& tag) {
  ChatRequest r;
  r.model = model;
  r.messages = {{"system", prompt.system}, {"user", prompt.user}};
  r.temperature = temperature;
  r.n = n;
  r.tag = tag;
  return r;
}

std::string parse_repair_message(const std::string& parse_error) {
  return fill_template("parse_repair", prompt_template("parse_repair"), {{"error", parse_error}});
}

std::string code_repair_message(const std::string& diagnostics) {
  std::string d = diagnostics;
  while (!d.empty() && d.back() == '\n') d.pop_back();
  return fill_template("code_repair", prompt_template("code_repair"), {{"diagnostics", d}});
}

}  // namespace curricullm
