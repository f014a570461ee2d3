#include "core/goal_ranges.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "core/text.h"

namespace curricullm {

std::string goal_range_problem(const GoalDimension& g, double lo, double hi, double slack) {
  auto text = [](double v) { return format_number(static_cast<float>(v)); };
  auto range = [&] { return "range [" + text(lo) + ", " + text(hi) + "]"; };
  auto near = [slack](double a, double b) {
    return std::fabs(a - b) <= slack * std::max(1.0, std::fabs(b));
  };
  auto tolerance = [slack](double bound) { return slack * std::max(1.0, std::fabs(bound)); };
  if (lo > hi) return "lo " + text(lo) + " is greater than hi " + text(hi);
  if (lo < g.outer_lo - tolerance(g.outer_lo) || hi > g.outer_hi + tolerance(g.outer_hi))
    return range() + " exceeds the outer bounds [" + text(g.outer_lo) + ", " + text(g.outer_hi) +
           "]";
  if (g.fixed && !(near(lo, g.target_lo) && near(hi, g.target_hi)))
    return range() + " differs from its fixed range [" + text(g.target_lo) + ", " +
           text(g.target_hi) + "] (it cannot be changed)";
  if (!g.choices.empty()) {
    bool chosen = false;
    std::string offered;
    for (float c : g.choices) {
      chosen = chosen || (near(lo, c) && near(hi, c));
      offered += (offered.empty() ? "" : ", ") + ("[" + text(c) + ", " + text(c) + "]");
    }
    if (!chosen) return range() + " is not one of " + offered;
  }
  return "";
}

int goal_dimension_index(const EnvSpec& spec, const std::string& name) {
  for (size_t d = 0; d < spec.goal_space.size(); ++d)
    if (spec.goal_space[d].name == name) return static_cast<int>(d);
  return -1;
}

std::string goal_dimension_names(const EnvSpec& spec) {
  std::string out;
  for (const GoalDimension& g : spec.goal_space) out += (out.empty() ? "" : ", ") + g.name;
  return out;
}

std::string unknown_goal_name_message(const EnvSpec& spec, const std::string& name) {
  return "unknown goal name '" + name + "' (allowed: " +
         (spec.goal_space.empty() ? std::string("none: this env has no goal space")
                                  : goal_dimension_names(spec)) +
         ")";
}

GoalRanges parse_goal_ranges(const std::string& text, const EnvSpec& spec,
                             const std::string& source) {
  GoalRanges r = spec.target_ranges();
  std::vector<bool> given(spec.goal_space.size(), false);
  std::istringstream in(text);
  std::string line;
  int number = 0;
  auto fail = [&](const std::string& what) {
    throw std::invalid_argument(source + ":" + std::to_string(number) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++number;
    std::string s = trim(line.substr(0, line.find('#')));
    if (s.empty() || s.rfind("```", 0) == 0) continue;
    size_t colon = s.find(':');
    if (colon == std::string::npos) fail("expected 'name: [lo, hi]', got '" + s + "'");
    std::string name = trim(s.substr(0, colon)), range = trim(s.substr(colon + 1));
    const int dim = goal_dimension_index(spec, name);
    if (dim < 0) fail(unknown_goal_name_message(spec, name));
    if (given[dim]) fail("goal '" + name + "' is given twice");
    given[dim] = true;
    float lo = 0, hi = 0;
    int end = -1;  // set only once the closing ']' has matched; nothing may follow it
    if (std::sscanf(range.c_str(), "[ %f , %f ]%n", &lo, &hi, &end) != 2 || end < 0 ||
        !trim(range.substr(end)).empty() || !std::isfinite(lo) || !std::isfinite(hi))
      fail("expected '[lo, hi]' for " + name + ", got '" + range + "'");
    if (std::string problem = goal_range_problem(spec.goal_space[dim], lo, hi); !problem.empty())
      fail("goal '" + name + "': " + problem);
    r.lo[dim] = lo, r.hi[dim] = hi;
  }
  // An empty file is a truncated write or the wrong path far more often than a wish for the
  // target ranges (which a file says by listing them).
  if (std::find(given.begin(), given.end(), true) == given.end())
    throw std::invalid_argument(
        source + ": no 'name: [lo, hi]' line (goal names: " +
        (spec.goal_space.empty() ? std::string("none") : goal_dimension_names(spec)) + ")");
  return r;
}

}  // namespace curricullm
