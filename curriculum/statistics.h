// Trajectory statistics of K candidate policies, and the ONE text format in which the evaluator
// (the LLM, or the builtin designer) reads them.
//
// The loop's evaluation step fills CandidateStatistics from evaluation rollouts
// (StatisticsAccumulator does the arithmetic: Welford mean/std in double, in the order values are
// added, so the text is deterministic); format_statistics renders them for the evaluation prompt;
// parse_statistics reads that text back (the builtin evaluator scores from exactly what an LLM
// would see).
//
// Text format (numbers are printed with %.4g; "±" is U+00B1):
//   Rollout statistics (N episodes per agent; max episode length L steps = S s):
//   Agent 1:
//     episode length: 812.5 ± 210.3 steps
//     termination: timeout 62.5%, unhealthy 37.5%
//     success rate: 12.5%                    (only when the env has a success test)
//     tracking_error: 0.4123 ± 0.101         (one line per env metric)
//     command: [0.01 ± 0.577, -0.003 ± 0.58, 0.021 ± 0.573]
//     is_alive: 0.998 ± 0.04                 (one line per schema variable; [..] when width > 1)
//   Agent 2: FAILED (did not compile: reward.cpp:3:5: error: ...). Do not choose this agent.
// --protocol paper (agents from 0; Gym family with std and no episode length, locomotion family
// with the means only and the episode length):
//   Rollout statistics (one rollout of 7000 steps per agent):
//   Agent 0:
//     episode length: 312.4 steps
//     command: [0.01 ± 0.577, -0.003 ± 0.58, 0.021 ± 0.573]   (or [0.01, -0.003, 0.021])
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/env.h"
#include "curriculum/parsers.h"

namespace curricullm {

struct MeanStd {
  double mean = 0;
  double std = 0;
};
// Mean and population std (Welford, in double, in the order the values come); {0, 0} for none.
MeanStd mean_and_std(const std::vector<double>& values);

struct VariableStatistics {
  std::string name;                 // schema variable name
  std::vector<MeanStd> components;  // one per column of the variable (its width)
};

struct CandidateStatistics {
  int agent = 0;           // 1-based candidate number
  bool failed = false;     // never compiled or never trained: never selectable
  std::string failure;     // why (one line), when failed
  int episodes = 0;        // completed evaluation episodes
  MeanStd episode_length;  // steps
  std::vector<std::pair<std::string, double>> terminations;  // cause -> fraction of episodes
  bool has_success = false;
  double success_rate = 0;                               // fraction of episodes, when has_success
  std::vector<std::pair<std::string, MeanStd>> metrics;  // EnvSpec::metric_names order
  std::vector<VariableStatistics> variables;             // schema order
};

struct StatisticsReport {
  int episodes_per_agent = 0;
  int max_episode_steps = 0;
  double control_dt = 0;
  std::vector<CandidateStatistics> agents;  // agent numbers 1-based
  int first_agent_number = 1;               // how the text numbers them: 1, or 0 (--protocol paper)
  // --protocol paper (the official code's Step 3): > 0 = one rollout of this many steps of one
  // env per agent, and the text holds only the schema variables (mean ± std when paper_std,
  // else the mean) and, when paper_episode_length, the mean episode length; no termination
  // causes, success rate or metrics.
  int paper_rollout_steps = 0;
  bool paper_std = true;
  bool paper_episode_length = false;
};

std::string format_statistics(const StatisticsReport& report);
// Reads the text written by format_statistics from anywhere inside `text` (it starts at the
// "Rollout statistics" line). Values are the printed (rounded) ones.
ParseResult<StatisticsReport> parse_statistics(const std::string& text);

// A report header for `spec` with `episodes` per agent and the given agents.
StatisticsReport make_report(const EnvSpec& spec, int episodes,
                             std::vector<CandidateStatistics> agents);
// A failed candidate's entry.
CandidateStatistics failed_candidate(int agent, const std::string& failure);

// Accumulates one candidate's evaluation rollouts.
class StatisticsAccumulator {
 public:
  // `has_success`: whether the env defines a success test (success rate is reported).
  StatisticsAccumulator(const EnvSpec& spec, bool has_success);
  // One env-step's schema values: spec.schema.num_columns() floats (the normalised columns, the
  // values reward code sees), in column order.
  void add_state(const float* columns);
  // One finished episode: its length, its EnvSpec cause code (kCauseTimeout, kFirstEnvCause+k),
  // its success flag and spec.metric_names.size() metric values.
  void add_episode(int length, int cause, bool success, const float* metrics);
  CandidateStatistics finish(int agent) const;

 private:
  struct Welford {
    double n = 0, mean = 0, m2 = 0;
    void add(double x);
    MeanStd get() const;
  };
  const EnvSpec& spec_;
  bool has_success_;
  std::vector<Welford> columns_;
  Welford length_;
  std::vector<Welford> metrics_;
  std::vector<int> cause_counts_;  // by cause code
  int episodes_ = 0;
  int successes_ = 0;
};

}  // namespace curricullm
