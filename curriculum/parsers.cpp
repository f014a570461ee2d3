#include "curriculum/parsers.h"

#include "core/goal_ranges.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <regex>
#include <set>
#include <sstream>

#include "curriculum/text_util.h"

namespace curricullm {

// ---------------------------------------------------------------------------------------------
// Curriculum
// ---------------------------------------------------------------------------------------------

namespace {

enum class Field { kNone, kName, kDescription, kReason };

struct TaskDraft {
  std::string name, description, reason;
  bool any() const { return !name.empty() || !description.empty() || !reason.empty(); }
};

std::string* field_of(TaskDraft& t, Field f) {
  switch (f) {
    case Field::kName:
      return &t.name;
    case Field::kDescription:
      return &t.description;
    case Field::kReason:
      return &t.reason;
    case Field::kNone:
      break;
  }
  return nullptr;
}

void append_text(std::string& to, const std::string& text) {
  if (text.empty()) return;
  if (!to.empty()) to += ' ';
  to += text;
}

// "Name: x" / "Task Description - x" -> (field, value).
bool match_field(const std::string& line, Field& field, std::string& value) {
  static const std::regex re(R"(^(?:task\s+)?(name|description|reason)\s*(?::|-|–|—)\s*(.*)$)",
                             std::regex::icase);
  std::smatch m;
  if (!std::regex_match(line, m, re)) return false;
  std::string label = to_lower(m[1].str());
  field = label == "name" ? Field::kName
                          : (label == "description" ? Field::kDescription : Field::kReason);
  value = trim(m[2].str());
  return true;
}

// "Task 3", "Task #3:", "Subtask 3 - Walk", "Task 3: Walk" -> (true, rest after the separator).
bool match_task_header(const std::string& line, std::string& rest) {
  static const std::regex re(R"(^(?:sub)?task\s*#?\s*\d+\s*(?:$|(?::|\.|\)|-|–|—)\s*(.*)$))",
                             std::regex::icase);
  std::smatch m;
  if (!std::regex_match(line, m, re)) return false;
  rest = trim(m[1].str());
  return true;
}

}  // namespace

ParseResult<std::vector<Subtask>> parse_curriculum(const std::string& reply,
                                                   const CurriculumLimits& limits) {
  using Result = ParseResult<std::vector<Subtask>>;
  std::vector<TaskDraft> tasks;
  Field current = Field::kNone;
  bool in_task = false;
  for (const std::string& raw : split_lines(reply)) {
    std::string line = strip_markdown(raw);
    if (line.empty()) {
      current = Field::kNone;  // a blank line ends a field's continuation
      continue;
    }
    std::string rest, value;
    Field field;
    if (match_task_header(line, rest)) {
      tasks.emplace_back();
      in_task = true;
      current = Field::kNone;
      if (rest.empty()) continue;
      if (match_field(rest, field, value)) {
        *field_of(tasks.back(), field) = value;
        current = field;
      } else {
        tasks.back().name = rest;  // "Task 1: Stand up"
        current = Field::kName;
      }
      continue;
    }
    if (match_field(line, field, value)) {
      // Without "Task n" headers, a second Name: starts the next task.
      if (!in_task || (field == Field::kName && !tasks.back().name.empty())) {
        tasks.emplace_back();
        in_task = true;
      }
      std::string* slot = field_of(tasks.back(), field);
      append_text(*slot, value);
      current = field;
      continue;
    }
    if (in_task && current != Field::kNone) append_text(*field_of(tasks.back(), current), line);
  }
  // Drop empty drafts (e.g. a stray "Task 4" header with nothing after it at the very end).
  std::vector<TaskDraft> filled;
  for (TaskDraft& t : tasks)
    if (t.any()) filled.push_back(std::move(t));
  if (filled.empty())
    return Result::failure(
        "no tasks found: expected blocks of 'Task n' / 'Name:' / 'Description:' / 'Reason:'");
  if (static_cast<int>(filled.size()) > limits.max_tasks)
    return Result::failure("the curriculum has " + std::to_string(filled.size()) +
                           " tasks; at most " + std::to_string(limits.max_tasks) +
                           " are allowed (the last one is the original task)");
  std::vector<std::string> problems;
  for (size_t i = 0; i < filled.size(); ++i) {
    const TaskDraft& t = filled[i];
    std::string who = "Task " + std::to_string(i + 1);
    if (!t.name.empty()) who += " (" + t.name + ")";
    if (t.name.empty()) problems.push_back(who + " has no Name:");
    if (t.description.empty()) problems.push_back(who + " has no Description:");
    if (t.reason.empty()) problems.push_back(who + " has no Reason:");
  }
  if (!problems.empty()) return Result::failure(join(problems, "; "));
  std::vector<Subtask> out;
  for (const TaskDraft& t : filled) out.push_back({t.name, t.description, t.reason, false});
  out.back().is_target = true;
  return Result::success(std::move(out));
}

// ---------------------------------------------------------------------------------------------
// Task code
// ---------------------------------------------------------------------------------------------

namespace {

struct FencedBlock {
  std::string info;  // lower-case first word of the info string
  std::string body;
  bool closed = false;
};

std::vector<FencedBlock> fenced_blocks(const std::string& text) {
  std::vector<FencedBlock> blocks;
  std::vector<std::string> lines = split_lines(text);
  for (size_t i = 0; i < lines.size(); ++i) {
    std::string t = trim(lines[i]);
    if (t.rfind("```", 0) != 0 && t.rfind("~~~", 0) != 0) continue;
    char fence_char = t[0];
    size_t fence_len = t.find_first_not_of(fence_char);
    if (fence_len == std::string::npos) fence_len = t.size();
    FencedBlock b;
    std::string info = trim(t.substr(fence_len));
    b.info = to_lower(info.substr(0, info.find_first_of(" \t{")));
    size_t j = i + 1;
    for (; j < lines.size(); ++j) {
      std::string u = trim(lines[j]);
      if (u.size() >= fence_len && u.find_first_not_of(fence_char) == std::string::npos) {
        b.closed = true;
        break;
      }
      b.body += lines[j];
      b.body += '\n';
    }
    blocks.push_back(std::move(b));
    i = j;
  }
  return blocks;
}

bool is_code_info(const std::string& info) {
  static const std::set<std::string> langs = {"",  "cpp", "c++",   "cc",   "cxx",
                                              "c", "hpp", "c++20", "cpp20"};
  return langs.count(info) > 0;
}

bool is_goal_info(const std::string& info) {
  return info == "goal" || info == "goals";
}

// Number with optional pi: "0.5", "-1e-1", "pi", "-pi/2", "0.5*pi", "2pi/3", "π/4".
std::optional<double> parse_goal_number(std::string s) {
  std::string clean;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == ' ' || s[i] == '\t') continue;
    if (static_cast<unsigned char>(s[i]) == 0xCF && i + 1 < s.size() &&
        static_cast<unsigned char>(s[i + 1]) == 0x80) {  // UTF-8 'π'
      clean += "pi";
      ++i;
      continue;
    }
    clean += static_cast<char>(std::tolower(static_cast<unsigned char>(s[i])));
  }
  if (clean.empty()) return std::nullopt;
  auto full_number = [](const std::string& t) -> std::optional<double> {
    if (t.empty()) return std::nullopt;
    char* end = nullptr;
    double v = std::strtod(t.c_str(), &end);
    if (end != t.c_str() + t.size() || !std::isfinite(v)) return std::nullopt;
    return v;
  };
  size_t pi = clean.find("pi");
  if (pi == std::string::npos) return full_number(clean);
  double sign = 1;
  std::string before = clean.substr(0, pi), after = clean.substr(pi + 2);
  if (!before.empty() && (before[0] == '-' || before[0] == '+')) {
    sign = before[0] == '-' ? -1 : 1;
    before.erase(0, 1);
  }
  if (!before.empty() && before.back() == '*') before.pop_back();
  double factor = 1;
  if (!before.empty()) {
    auto f = full_number(before);
    if (!f) return std::nullopt;
    factor = *f;
  }
  double divisor = 1;
  if (!after.empty()) {
    if (after[0] != '/') return std::nullopt;
    auto d = full_number(after.substr(1));
    if (!d || *d == 0) return std::nullopt;
    divisor = *d;
  }
  return sign * factor * M_PI / divisor;
}

}  // namespace

std::string format_goal_block(const EnvSpec& spec, const GoalRanges& goals) {
  std::string out;
  for (size_t g = 0; g < spec.goal_space.size(); ++g)
    out += spec.goal_space[g].name + ": [" + format_number(goals.lo[g]) + ", " +
           format_number(goals.hi[g]) + "]\n";
  return out;
}

ParseResult<TaskCode> parse_goal_lines(const std::string& body, const EnvSpec& spec) {
  using Result = ParseResult<TaskCode>;
  static const std::regex line_re(
      R"(^["'`]?([A-Za-z_][A-Za-z0-9_]*)["'`]?\s*(?::|=)\s*[\[(]\s*([^,\])]+?)\s*,\s*([^,\])]+?)\s*[\])]\s*,?$)");
  TaskCode code;
  code.goals = spec.target_ranges();
  code.goal_given.assign(spec.goal_space.size(), false);
  std::vector<std::string> errors;
  for (const std::string& raw : split_lines(body)) {
    std::string line = raw;
    size_t comment = std::min(line.find('#'), line.find("//"));
    if (comment != std::string::npos) line = line.substr(0, comment);
    line = trim(line);
    while (!line.empty() && (line[0] == '-' || line[0] == '*' || line[0] == '+') &&
           (line.size() == 1 || line[1] == ' '))
      line = trim(line.substr(1));
    if (line.empty()) continue;
    std::smatch m;
    if (!std::regex_match(line, m, line_re)) {
      errors.push_back("goal line '" + trim(raw) + "' is not 'name: [lo, hi]'");
      continue;
    }
    std::string name = m[1].str();
    const int index = goal_dimension_index(spec, name);
    if (index < 0) {
      errors.push_back(unknown_goal_name_message(spec, name));
      continue;
    }
    if (code.goal_given[index]) {
      errors.push_back("goal '" + name + "' is given twice");
      continue;
    }
    std::optional<double> lo = parse_goal_number(m[2].str()), hi = parse_goal_number(m[3].str());
    if (!lo || !hi) {
      errors.push_back("goal '" + name + "': '" + (lo ? m[3].str() : m[2].str()) +
                       "' is not a number");
      continue;
    }
    const GoalDimension& dim = spec.goal_space[index];
    // Rounded bounds (3.1416 for pi) pass; the value is then clamped to the bound.
    if (std::string problem = goal_range_problem(dim, *lo, *hi, kGoalBoundSlack);
        !problem.empty()) {
      errors.push_back("goal '" + name + "': " + problem);
      continue;
    }
    code.goals.lo[index] = std::max(static_cast<float>(*lo), dim.outer_lo);
    code.goals.hi[index] = std::min(static_cast<float>(*hi), dim.outer_hi);
    code.goal_given[index] = true;
  }
  if (!errors.empty()) return Result::failure(join(errors, "; "));
  return Result::success(std::move(code));
}

ParseResult<TaskCode> parse_task_code(const std::string& reply, const EnvSpec& spec) {
  using Result = ParseResult<TaskCode>;
  std::vector<FencedBlock> blocks = fenced_blocks(reply);
  const FencedBlock* code = nullptr;
  const FencedBlock* goal = nullptr;
  bool other_code = false;
  for (const FencedBlock& b : blocks) {
    if (is_goal_info(b.info)) {
      goal = &b;
    } else if (is_code_info(b.info)) {
      if (b.body.find("reward_curriculum") != std::string::npos)
        code = &b;
      else
        other_code = true;
    }
  }
  std::vector<std::string> errors;
  if (!code) {
    errors.push_back(other_code ? "the code block does not define reward_curriculum (expected "
                                  "`float reward_curriculum(const State& s)` in a ```cpp block)"
                                : "no ```cpp code block containing reward_curriculum found");
  } else if (!code->closed) {
    errors.push_back(
        "the ```cpp code block is not closed with ``` (the reply may have been cut "
        "off)");
  }
  ParseResult<TaskCode> goals = ParseResult<TaskCode>::success({});
  if (!goal) {
    if (!spec.goal_space.empty())
      errors.push_back("no ```goal block found (expected one line 'name: [lo, hi]' per goal: " +
                       goal_dimension_names(spec) + ")");
    else
      goals = parse_goal_lines("", spec);
  } else if (!goal->closed) {
    errors.push_back("the ```goal block is not closed with ```");
  } else {
    goals = parse_goal_lines(goal->body, spec);
    if (!goals.ok()) errors.push_back(goals.error);
  }
  if (!errors.empty()) return Result::failure(join(errors, "; "));
  TaskCode out = std::move(*goals.value);
  out.reward_source = code->body;
  return Result::success(std::move(out));
}

// ---------------------------------------------------------------------------------------------
// Decision
// ---------------------------------------------------------------------------------------------

ParseResult<Decision> parse_decision(const std::string& reply, const std::vector<bool>& selectable,
                                     int first_number) {
  using Result = ParseResult<Decision>;
  const int count = static_cast<int>(selectable.size());
  const int last_number = first_number + count - 1;
  std::vector<int> choosable;
  for (int k = first_number; k <= last_number; ++k)
    if (selectable[k - first_number]) choosable.push_back(k);
  if (choosable.empty()) return Result::failure("no agent can be chosen: every candidate failed");
  // "Decision: Agent 2" (also "Decision - agent #2", "Decision: 2"); failing that, a line that
  // starts with "Decision" and names an agent later ("Decision: I choose Agent 2").
  static const std::regex decision_re(R"(decision\s*(?::|-|=)?\s*(?:agent\s*#?\s*)?(\d+))",
                                      std::regex::icase);
  static const std::regex loose_decision_re(R"(^decision\b.*?\bagent\s*#?\s*(\d+))",
                                            std::regex::icase);
  static const std::regex reason_re(R"(^reason\s*(?::|-)\s*(.*)$)", std::regex::icase);
  static const std::regex inline_reason_re(R"(\breason\s*(?::|-)\s*(.*)$)", std::regex::icase);
  std::vector<int> named;
  std::string reason;
  bool in_reason = false;
  for (const std::string& raw : split_lines(reply)) {
    std::string line = strip_markdown(raw);
    std::smatch m;
    if (std::regex_search(line, m, decision_re) || std::regex_search(line, m, loose_decision_re)) {
      int k = std::atoi(m[1].str().c_str());
      if (std::find(named.begin(), named.end(), k) == named.end()) named.push_back(k);
      in_reason = false;
      std::string rest = m.suffix().str();
      std::smatch r;
      if (std::regex_search(rest, r, inline_reason_re)) {  // "Decision: Agent 2. Reason: ..."
        in_reason = true;
        append_text(reason, trim(r[1].str()));
      }
      continue;
    }
    if (std::regex_match(line, m, reason_re)) {
      in_reason = true;
      append_text(reason, trim(m[1].str()));
      continue;
    }
    if (in_reason && !line.empty()) append_text(reason, line);
  }
  const std::string numbers = std::to_string(first_number) + ".." + std::to_string(last_number);
  auto range = "(" + numbers + ")";
  if (named.empty())
    return Result::failure("no 'Decision: Agent k' line found (k in " + numbers + ")");
  if (named.size() > 1) {
    std::vector<std::string> names;
    for (int k : named) names.push_back("Agent " + std::to_string(k));
    return Result::failure("the reply names more than one decision (" + join(names, ", ") +
                           "); give exactly one 'Decision: Agent k'");
  }
  int k = named[0];
  if (k < first_number || k > last_number)
    return Result::failure("Decision: Agent " + std::to_string(k) + " is out of range " + range);
  if (!selectable[k - first_number]) {
    std::vector<std::string> ok;
    for (int c : choosable) ok.push_back(std::to_string(c));
    return Result::failure("Decision: Agent " + std::to_string(k) +
                           " is a failed candidate and cannot be chosen (choose one of " +
                           join(ok, ", ") + ")");
  }
  return Result::success(
      {k - first_number + 1, reason.empty() ? std::string("(no reason given)") : reason});
}

}  // namespace curricullm
