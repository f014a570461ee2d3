// `curricullm prompt --env E --step curriculum|taskcode|evaluation`: prints a prompt (dry run).
//
// The task-code and evaluation prompts need a current task, a history and (evaluation) rollout
// statistics. A dry run takes them from the builtin designer: the current task is the builtin
// curriculum's task --subtask N (default 1, so the history is empty); the history holds the
// builtin tasks 1..N-1 with their sample-1 task codes; the evaluation prompt lists --samples K
// agents with example statistics (every mean and std 0, full-length episodes). A note on stderr
// says so; stdout holds exactly the system and user messages.
#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "apps/flags.h"
#include "core/json_line.h"
#include "curriculum/builtin_designer.h"
#include "curriculum/prompts.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

struct PromptOptions {
  std::string env;
  std::string step;
  int subtask = 1;
  int samples = 3;
  int max_tasks = 5;
  uint64_t seed = 0;
  std::string protocol = "full";
  bool json = false;
};

StatisticsReport example_statistics(const EnvSpec& spec, int agents) {
  std::vector<CandidateStatistics> list;
  for (int k = 1; k <= agents; ++k) {
    CandidateStatistics c;
    c.agent = k;
    c.episodes = 0;
    c.episode_length = {static_cast<double>(spec.max_episode_steps), 0};
    for (int cause = kCauseTimeout;
         cause < kFirstEnvCause + static_cast<int>(spec.termination_causes.size()); ++cause)
      c.terminations.emplace_back(spec.cause_name(cause), cause == kCauseTimeout ? 1.0 : 0.0);
    for (const std::string& m : spec.metric_names) c.metrics.emplace_back(m, MeanStd{});
    for (const Variable& v : spec.schema.variables())
      c.variables.push_back({v.name, std::vector<MeanStd>(v.width)});
    list.push_back(std::move(c));
  }
  return make_report(spec, 0, std::move(list));
}

void print_prompt(const PromptOptions& o) {
  const Protocol protocol = parse_protocol(o.protocol);
  // An env outside the paper's families: the prompt builders' invalid_argument (exit 2).
  const EnvSpec spec = protocol_env_spec(find_env_spec(o.env), protocol);
  Prompt prompt;
  if (o.step == "curriculum") {
    prompt = curriculum_prompt(spec, o.max_tasks, protocol);
  } else {
    BuiltinOptions bo{o.seed, o.max_tasks};
    std::vector<BuiltinStage> plan = builtin_curriculum_plan(spec, o.max_tasks);
    if (o.subtask < 1 || o.subtask > static_cast<int>(plan.size()))
      throw UsageError("--subtask " + std::to_string(o.subtask) +
                       " is out of range: the example "
                       "curriculum of " +
                       spec.name + " has " + std::to_string(plan.size()) + " tasks");
    std::vector<ChosenTask> history;
    for (int n = 1; n < o.subtask; ++n) {
      ParseResult<TaskCode> code =
          parse_task_code(builtin_task_code_reply(spec, bo, n, 1, false), spec);
      if (!code.ok()) throw std::runtime_error("builtin task code does not parse: " + code.error);
      history.push_back({plan[n - 1].task, code.value->reward_source,
                         format_goal_block(spec, code.value->goals)});
    }
    const Subtask& current = plan[o.subtask - 1].task;
    StatisticsReport stats = example_statistics(spec, o.samples);
    stats.first_agent_number = protocol == Protocol::kPaper ? 0 : 1;
    if (o.step == "taskcode")
      prompt = taskcode_prompt(spec, current, o.subtask, history, protocol);
    else
      prompt = evaluation_prompt(spec, current, o.subtask, history, stats, protocol);
    std::fprintf(stderr,
                 "note: example current task = the builtin designer's task %d of %zu%s; a run "
                 "fills these from its curriculum%s\n",
                 o.subtask, plan.size(),
                 o.step == "evaluation" ? ", example statistics (zeros)" : "",
                 o.step == "evaluation" ? " and rollouts" : "");
  }
  std::printf("### system\n%s\n### user\n%s", prompt.system.c_str(), prompt.user.c_str());
  if (o.json) {
    JsonLine j;
    j.add("env", spec.name).add("step", o.step).add("subtask", o.subtask);
    j.add("system", prompt.system).add("user", prompt.user);
    std::printf("\n%s\n", j.str().c_str());
  }
}

}  // namespace

void add_prompt_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("prompt", "Print a CurricuLLM prompt (dry run)");
  auto o = std::make_shared<PromptOptions>();
  cmd->add_option("--env", o->env, "Env name")->required();
  cmd->add_option("--step", o->step, "Which prompt")
      ->required()
      ->check(CLI::IsMember({"curriculum", "taskcode", "evaluation"}));
  cmd->add_option("--subtask", o->subtask,
                  "Current task = the builtin curriculum's task N; tasks 1..N-1 form the history")
      ->check(count_range(o->subtask, 1));
  cmd->add_option("--samples", o->samples, "Agents in the evaluation prompt")
      ->check(whole_number(1, 16));
  cmd->add_option("--max-tasks", o->max_tasks, "At most this many curriculum tasks")
      ->check(whole_number(1, 5));
  cmd->add_option("--seed", o->seed, "Seed of the builtin designer (example history)")
      ->check(seed_number());
  cmd->add_option("--protocol", o->protocol, "full (default) or paper")
      ->check(CLI::IsMember(protocol_names()));
  cmd->add_flag("--json", o->json, "One JSON object (with the messages) on the last line");
  // Everything here is flags and the prompt builders' checks of them: no work that could fail.
  cmd->callback([o] { usage_checked([&] { print_prompt(*o); }); });
}

}  // namespace curricullm
