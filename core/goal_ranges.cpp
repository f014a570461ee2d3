#include "core/goal_ranges.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "core/text.h"

namespace curricullm {

GoalRanges parse_goal_ranges(const std::string& text, const EnvSpec& spec,
                             const std::string& source) {
  GoalRanges r = spec.target_ranges();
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
    int dim = -1;
    std::string known;
    for (size_t d = 0; d < spec.goal_space.size(); ++d) {
      if (spec.goal_space[d].name == name) dim = static_cast<int>(d);
      known += (d ? ", " : "") + spec.goal_space[d].name;
    }
    if (dim < 0)
      fail("unknown goal dimension '" + name + "' (known: " + (known.empty() ? "none" : known) +
           ")");
    float lo = 0, hi = 0;
    char tail = 0;
    if (std::sscanf(range.c_str(), "[ %f , %f ] %c", &lo, &hi, &tail) != 2 || !std::isfinite(lo) ||
        !std::isfinite(hi))
      fail("expected '[lo, hi]' for " + name + ", got '" + range + "'");
    if (lo > hi) fail(name + " range [" + format_g6(lo) + ", " + format_g6(hi) + "] has lo > hi");
    const GoalDimension& g = spec.goal_space[dim];
    if (lo < g.outer_lo || hi > g.outer_hi)
      fail(name + " range [" + format_g6(lo) + ", " + format_g6(hi) + "] leaves the allowed [" +
           format_g6(g.outer_lo) + ", " + format_g6(g.outer_hi) + "]");
    r.lo[dim] = lo, r.hi[dim] = hi;
  }
  return r;
}

}  // namespace curricullm
