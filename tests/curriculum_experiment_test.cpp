// Experiments: the aggregation maths on hand-made curves, the budgets, a whole 2 methods x 2
// seeds experiment through the CLI that is killed, re-run and ends with the same results as an
// uninterrupted one (with another --jobs), a SIGTERM to the experiment alone stopping its runs,
// and results.html rendered by headless Chromium without console errors.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/io.h"
#include "curriculum/budgets.h"
#include "curriculum/experiment.h"
#include "curriculum/json_util.h"
#include "curriculum/loop.h"
#include "tests/support/cli_runner.h"

extern char** environ;

namespace curricullm {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;

std::string temp_dir(const std::string& name) {
  std::string d = fs::temp_directory_path().string() + "/curricullm_experiment_" + name;
  fs::remove_all(d);
  return d;
}

TEST(ExperimentAggregation, MeanAndStdOverSeedsOnTheUnionGrid) {
  // Run a: points at 0, 10, 20; run b: at 0, 15, 20, 30 (longer); run c: at 0, 10 (shorter).
  RunCurve a{{0, 10, 20}, {0.0, 0.5, 1.0}}, b{{0, 15, 20, 30}, {0.2, 0.4, 0.6, 0.8}},
      c{{0, 10}, {0.1, 0.3}};
  std::vector<BandPoint> band = aggregate_curves({a, b, c});
  ASSERT_EQ(band.size(), 5u);  // x = 0, 10, 15, 20, 30
  auto expect = [&](size_t i, double x, int runs, double mean, double std) {
    SCOPED_TRACE("x = " + std::to_string(x));
    EXPECT_EQ(band[i].x, x);
    EXPECT_EQ(band[i].runs, runs);
    EXPECT_NEAR(band[i].mean, mean, 1e-12);
    EXPECT_NEAR(band[i].std, std, 1e-12);
  };
  expect(0, 0, 3, 0.1, std::sqrt(2.0 / 300));  // 0, 0.2, 0.1
  // x = 10: a 0.5, b holds 0.2 (its point at 0), c 0.3; mean 1/3
  expect(1, 10, 3, 1.0 / 3,
         std::sqrt((std::pow(0.5 - 1.0 / 3, 2) + std::pow(0.2 - 1.0 / 3, 2) +
                    std::pow(0.3 - 1.0 / 3, 2)) /
                   3));
  expect(2, 15, 2, (0.5 + 0.4) / 2, 0.05);  // c ended at 10; a holds 0.5, b has 0.4
  expect(3, 20, 2, (1.0 + 0.6) / 2, 0.2);
  expect(4, 30, 1, 0.8, 0.0);
  MeanStdN m = mean_std_over_runs({1, 2, 3, 4});
  EXPECT_EQ(m.runs, 4);
  EXPECT_DOUBLE_EQ(m.mean, 2.5);
  EXPECT_DOUBLE_EQ(m.std, std::sqrt(1.25));
  EXPECT_EQ(mean_std_over_runs({}).runs, 0);
}

TEST(ExperimentBudget, SmallBudgetsGiveBaselinesTheCurriculumsLineage) {
  RunConfig none = no_overrides();
  RunConfig cur = budget_config("fetch-push", *parse_method("curricullm"), "small", none);
  EXPECT_EQ(cur.num_envs, 16);
  EXPECT_EQ(cur.steps_per_subtask, 30000);
  EXPECT_EQ(cur.final_steps, 120000);
  EXPECT_EQ(cur.samples, 3);
  const int64_t lineage = 2 * 30000 + 120000;  // the builtin designer's 3 Fetch subtasks
  for (const char* m : {"sac", "her", "zeroshot"})
    EXPECT_EQ(budget_config("fetch-push", *parse_method(m), "small", none).final_steps, lineage)
        << m;
  RunConfig over = no_overrides();
  over.final_steps = 5000;
  over.num_envs = 4;
  EXPECT_EQ(budget_config("fetch-push", *parse_method("her"), "small", over).final_steps, 5000);
  EXPECT_EQ(budget_config("fetch-push", *parse_method("her"), "small", over).num_envs, 4);
  RunConfig paper = budget_config("fetch-slide", *parse_method("curricullm"), "paper", none);
  EXPECT_EQ(paper.steps_per_subtask, 500000);
  EXPECT_EQ(paper.final_steps, 5000000);
  EXPECT_EQ(budget_config("fetch-slide", *parse_method("sac"), "paper", none).final_steps,
            13000000);
  EXPECT_EQ(budget_config("humanoid-velocity", *parse_method("curricullm"), "paper", none).samples,
            4);
  try {
    budget_config("ant", *parse_method("human"), "paper", none);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "--budget paper: the paper has no budget for env 'ant' (it has for fetch-push, "
                 "fetch-slide, antmaze-umaze, humanoid-velocity)");
  }
  // --ppo reaches an experiment's PPO runs only (its SAC baselines would refuse it).
  RunConfig ppo = no_overrides();
  ppo.ppo_options = {"epochs=3"};
  EXPECT_EQ(budget_config("ant", *parse_method("human"), "small", ppo).ppo_options,
            ppo.ppo_options);
  EXPECT_TRUE(budget_config("fetch-push", *parse_method("her"), "small", ppo).ppo_options.empty());
  // --sac likewise reaches its SAC runs only.
  RunConfig sac = no_overrides();
  sac.sac_options = {"bf16=1"};
  EXPECT_EQ(budget_config("fetch-push", *parse_method("her"), "small", sac).sac_options,
            sac.sac_options);
  EXPECT_TRUE(budget_config("ant", *parse_method("human"), "small", sac).sac_options.empty());
  ExperimentPlan plan;
  plan.env = "fetch-push";
  plan.methods = {Method::kSac, Method::kSac};
  plan.seeds = {1};
  EXPECT_THROW(plan_runs(plan), std::invalid_argument);
  plan.methods = {Method::kSac, Method::kHer};
  plan.seeds = {1, 2};
  std::vector<PlannedRun> runs = plan_runs(plan);
  ASSERT_EQ(runs.size(), 4u);
  EXPECT_EQ(runs[0].name, "sac__seed1");
  EXPECT_EQ(runs[3].name, "her__seed2");
  EXPECT_EQ(runs[3].config.seed, 2u);
  EXPECT_EQ(runs[3].config.algo, Algo::kSac);
  EXPECT_EQ(runs[3].lineage_steps, lineage);
}

// --protocol paper names what a run lacks of the paper's budget; with no --budget an
// experiment under it plans the paper's.
TEST(ExperimentBudget, PaperProtocolNamesTheShortfallAndImpliesThePaperBudget) {
  RunConfig none = no_overrides();
  RunConfig small = budget_config("fetch-push", *parse_method("curricullm"), "small", none);
  EXPECT_EQ(paper_budget_shortfall(small),
            "steps per subtask 30000 < 500000, final steps 120000 < 3000000");
  EXPECT_EQ(
      paper_budget_shortfall(budget_config("fetch-push", *parse_method("sac"), "small", none)),
      "final steps 180000 < 10000000");
  EXPECT_EQ(
      paper_budget_shortfall(budget_config("antmaze-umaze", *parse_method("her"), "paper", none)),
      "");
  RunConfig humanoid =
      budget_config("humanoid-velocity", *parse_method("curricullm"), "paper", none);
  EXPECT_EQ(paper_budget_shortfall(humanoid), "");
  humanoid.samples = 3;
  humanoid.num_envs = 1024;
  EXPECT_EQ(paper_budget_shortfall(humanoid), "envs per candidate 1024 < 4096, samples 3 < 4");
  RunConfig ant = small;
  ant.env = "ant";
  EXPECT_EQ(paper_budget_shortfall(ant), "the paper has no budget for env 'ant'");
  testing::CommandResult r = testing::run_curricullm(
      "experiment --env fetch-push --methods curricullm,sac --protocol paper --seeds 1 --out " +
      std::filesystem::temp_directory_path().string() + "/curricullm_plan_paper --plan");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("curricullm__seed1            lineage 4000000 env steps"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("sac__seed1                   lineage 10000000 env steps"),
            std::string::npos)
      << r.out;
}

rapidjson::Document results_without_timing(const std::string& dir) {
  rapidjson::Document d;
  json_parse(d, read_file(dir + "/results.json"), dir);
  d.RemoveMember("timing");
  return d;
}

// The planned runs as the experiment in `dir` stored them (experiment.json).
std::vector<PlannedRun> stored_runs(const std::string& dir) {
  rapidjson::Document plan;
  json_parse(plan, read_file(dir + "/experiment.json"), dir + "/experiment.json");
  std::vector<PlannedRun> runs;
  for (const rapidjson::Value& r : plan["runs"].GetArray()) {
    PlannedRun run;
    run.name = r["name"].GetString();
    run.lineage_steps = r["lineage_steps"].GetInt64();
    run.all_steps = r["all_candidates_steps"].GetInt64();
    rapidjson::StringBuffer text;
    rapidjson::Writer<rapidjson::StringBuffer> writer(text);
    r["config"].Accept(writer);
    run.config = parse_run_config(text.GetString(), run.name);
    runs.push_back(run);
  }
  return runs;
}

const char* kTinyExperiment =
    "experiment --env point-reach --methods curricullm,her --seeds 2 --num-envs 4 "
    "--steps-per-subtask 400 --final-steps 400 --max-tasks 2 --eval-episodes 2 "
    "--final-episodes 4 --curve-episodes 2 --threads 1 ";

TEST(ExperimentCli, KilledAndRerunEndsWithTheSameResultsAsUninterrupted) {
  const std::string a = temp_dir("uninterrupted"), b = temp_dir("killed");
  CommandResult whole =
      testing::run_curricullm(std::string(kTinyExperiment) + "--jobs 2 --out " + a);
  ASSERT_EQ(whole.code, 0) << whole.out;
  EXPECT_NE(whole.out.find("experiment " + a +
                           ": 4 runs, 0 already finished, 4 completed now, 0 "
                           "failed"),
            std::string::npos)
      << whole.out;
  // Every run kills itself (kill -9) at its first training report; the experiment goes on,
  // reports them and fails; the same command again resumes all four.
  CommandResult killed = testing::run_curricullm(std::string(kTinyExperiment) + "--out " + b,
                                                 "CURRICULLM_TEST_KILL_AT=train:1:1");
  EXPECT_EQ(killed.code, 1) << killed.out;
  EXPECT_NE(killed.out.find("0 completed now, 4 failed"), std::string::npos) << killed.out;
  EXPECT_NE(killed.out.find("FAILED her__seed2: killed by signal 9"), std::string::npos)
      << killed.out;
  // --plan says where each run stands: all four stopped in their first subtask, before their
  // first resume point.
  CommandResult where = testing::run_curricullm(std::string(kTinyExperiment) + "--plan --out " + b);
  ASSERT_EQ(where.code, 0) << where.out;
  EXPECT_EQ(
      where.out,
      "curricullm__seed1            lineage 800 env steps, all candidates 2400: subtask 1 of "
      "2 (interrupted)\n"
      "her__seed1                   lineage 400 env steps, all candidates 400: subtask 1 of 1 "
      "(interrupted)\n"
      "curricullm__seed2            lineage 800 env steps, all candidates 2400: subtask 1 of "
      "2 (interrupted)\n"
      "her__seed2                   lineage 400 env steps, all candidates 400: subtask 1 of 1 "
      "(interrupted)\n");
  CommandResult again = testing::run_curricullm(std::string(kTinyExperiment) + "--out " + b);
  ASSERT_EQ(again.code, 0) << again.out;
  CommandResult finished =
      testing::run_curricullm(std::string(kTinyExperiment) + "--plan --out " + b);
  std::istringstream lines(finished.out);
  int finished_lines = 0;
  for (std::string line; std::getline(lines, line);)
    finished_lines += line.size() > 10 && line.substr(line.size() - 10) == ": finished";
  EXPECT_EQ(finished_lines, 4) << finished.out;
  EXPECT_NE(again.out.find("resuming curricullm__seed1"), std::string::npos) << again.out;
  EXPECT_TRUE(results_without_timing(a) == results_without_timing(b));
  // A third time: everything is finished, nothing runs, the results stay.
  CommandResult third = testing::run_curricullm(std::string(kTinyExperiment) + "--out " + b);
  EXPECT_NE(third.out.find("4 already finished, 0 completed now"), std::string::npos) << third.out;
  EXPECT_TRUE(results_without_timing(a) == results_without_timing(b));
  // A directory that holds something else, or a damaged plan, is refused before anything runs.
  const std::string other_files = temp_dir("other_files");
  fs::create_directories(other_files);
  write_file_atomic(other_files + "/notes.txt", "mine\n");
  CommandResult foreign =
      testing::run_curricullm(std::string(kTinyExperiment) + "--plan --out " + other_files);
  EXPECT_EQ(foreign.code, 2);
  EXPECT_EQ(foreign.out, "curricullm: --out " + other_files +
                             " is not empty and holds no experiment (no experiment.json); give a "
                             "new or empty directory\n");
  write_file_atomic(other_files + "/experiment.json", "{\"env\": ");
  CommandResult damaged =
      testing::run_curricullm(std::string(kTinyExperiment) + "--plan --out " + other_files);
  EXPECT_EQ(damaged.code, 2);
  EXPECT_EQ(
      damaged.out.rfind("curricullm: " + other_files + "/experiment.json: not valid JSON (", 0), 0u)
      << damaged.out;
  EXPECT_NE(damaged.out.find("): the experiment's plan is damaged\n"), std::string::npos)
      << damaged.out;
  // A launcher that cannot start is refused before any run (it failed the first run, exit 1).
  const std::string no_launcher = temp_dir("no_launcher");
  for (const std::string& launcher :
       {std::string("curricullm-no-such-launcher -np 2"), std::string("/nonexistent/mpirun")}) {
    CommandResult bad = testing::run_curricullm(std::string(kTinyExperiment) + "--launcher '" +
                                                launcher + "' --out " + no_launcher);
    EXPECT_EQ(bad.code, 2) << launcher;
    EXPECT_EQ(bad.out, "curricullm: --launcher: '" + launcher.substr(0, launcher.find(' ')) +
                           "' is not an executable file or a program in PATH\n");
    EXPECT_FALSE(fs::exists(no_launcher));
  }
  // The same directory with other flags is refused.
  CommandResult other =
      testing::run_curricullm(std::string(kTinyExperiment) + "--final-episodes 5 --out " + b);
  EXPECT_EQ(other.code, 2);
  EXPECT_NE(other.out.find("holds an experiment planned differently"), std::string::npos)
      << other.out;
  rapidjson::Document r = results_without_timing(a);
  ASSERT_EQ(r["methods"].Size(), 2u);
  const rapidjson::Value& her = r["methods"][1];
  EXPECT_STREQ(her["method"].GetString(), "her");
  EXPECT_EQ(her["runs"].GetInt(), 2);
  EXPECT_EQ(her["final"]["success_rate"]["runs"].GetInt(), 2);
  EXPECT_GE(her["curves"]["success_rate"].Size(), 2u);
  EXPECT_EQ(her["curves"]["success_rate"][0]["x"].GetDouble(), 0.0);
  const std::string csv = read_file(a + "/results.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "method,kind,quantity,x,runs,mean,std");
  EXPECT_NE(csv.find("\nher,final,success_rate,,2,"), std::string::npos);

  // results.html in headless Chromium: a screenshot and no console message; the same check
  // catches a page that logs an error.
  auto render = [](const std::string& page, const std::string& png) {
    fs::remove(png);
    return testing::run_command(
        "chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
        "--disable-background-networking --disable-component-update --disable-sync "
        "--user-data-dir=" +
        fs::temp_directory_path().string() +
        "/curricullm_chromium "
        "--enable-logging=stderr --v=0 --window-size=1200,1600 --screenshot=" +
        png + " file://" + page + " 2>&1");
  };
  const std::string png = a + "/results.png";
  CommandResult shot = render(a + "/results.html", png);
  ASSERT_TRUE(fs::exists(png)) << shot.out;
  EXPECT_GT(fs::file_size(png), 10000u);
  EXPECT_EQ(shot.out.find(":CONSOLE"), std::string::npos) << shot.out;
  const std::string bad = a + "/bad.html";
  write_file_atomic(bad, "<html><body><script>console.error('broken')</script></body></html>");
  EXPECT_NE(render(bad, a + "/bad.png").out.find(":CONSOLE"), std::string::npos);
  const std::string html = read_file(a + "/results.html");
  for (const char* s : {"<svg", "success_rate", "runs/her__seed2/report.html", "curricullm (2)"})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  EXPECT_EQ(html.find(" src="), std::string::npos);
}

// More seeds and another method extend an experiment: its finished run is kept, and the
// extended experiment ends with the results of one planned whole from the start. Fewer seeds, or
// a changed budget, are refused by name before anything runs.
TEST(ExperimentCli, MoreSeedsAndMethodsExtendAnExperiment) {
  const std::string whole = temp_dir("extend_whole"), grown = temp_dir("extended");
  CommandResult reference =
      testing::run_curricullm(std::string(kTinyExperiment) + "--out " + whole);
  ASSERT_EQ(reference.code, 0) << reference.out;
  std::string first = kTinyExperiment;
  first.replace(first.find("curricullm,her"), 14, "curricullm");
  first.replace(first.find("--seeds 2"), 9, "--seeds 1");
  CommandResult small = testing::run_curricullm(first + "--out " + grown);
  ASSERT_EQ(small.code, 0) << small.out;
  CommandResult extended = testing::run_curricullm(std::string(kTinyExperiment) + "--out " + grown);
  ASSERT_EQ(extended.code, 0) << extended.out;
  EXPECT_NE(extended.out.find("[experiment] extended the experiment's plan to 4 runs"),
            std::string::npos)
      << extended.out;
  EXPECT_NE(extended.out.find("experiment " + grown +
                              ": 4 runs, 1 already finished, 3 completed now, 0 failed"),
            std::string::npos)
      << extended.out;
  EXPECT_EQ(read_file(grown + "/experiment.json"), read_file(whole + "/experiment.json"));
  EXPECT_TRUE(results_without_timing(grown) == results_without_timing(whole));
  const std::string refused_text =
      "curricullm: " + grown + " holds an experiment planned differently (" + grown +
      "/experiment.json); give the same flags to continue it (more --seeds or --methods extend "
      "it), or another --out for a new one\n";
  CommandResult fewer = testing::run_curricullm(first + "--plan --out " + grown);
  EXPECT_EQ(fewer.code, 2);
  EXPECT_EQ(fewer.out, refused_text);
  std::string longer = kTinyExperiment;
  longer.replace(longer.find("--final-steps 400"), 17, "--final-steps 800");
  CommandResult changed = testing::run_curricullm(longer + "--seeds 3 --plan --out " + grown);
  EXPECT_EQ(changed.code, 2);
  EXPECT_EQ(changed.out, refused_text);
  EXPECT_EQ(read_file(grown + "/experiment.json"), read_file(whole + "/experiment.json"));
}

// --only runs the named runs now and leaves the others planned: seed 2's her first, then the
// rest, ends with the results of the experiment run in one go. Unknown or repeated names are
// refused before anything runs.
TEST(ExperimentCli, OnlyRunsTheNamedRunsAndLeavesTheOthersForALaterSitting) {
  const std::string whole = temp_dir("only_whole"), split = temp_dir("only_split");
  CommandResult reference =
      testing::run_curricullm(std::string(kTinyExperiment) + "--out " + whole);
  ASSERT_EQ(reference.code, 0) << reference.out;
  CommandResult one =
      testing::run_curricullm(std::string(kTinyExperiment) + "--only her__seed2 --out " + split);
  ASSERT_EQ(one.code, 0) << one.out;
  EXPECT_NE(one.out.find("[experiment] plan: 4 runs (1 to do), 0.0056M env steps over all "
                         "candidates (0.0024M on the chosen lineages), 0.0004M of them to train "
                         "now (what is left of the runs to do)\n"),
            std::string::npos)
      << one.out;
  EXPECT_NE(one.out.find("experiment " + split +
                         ": 4 runs, 0 already finished, 1 completed now, 0 failed, 3 left for a "
                         "later sitting (--only)\n"),
            std::string::npos)
      << one.out;
  EXPECT_TRUE(fs::exists(split + "/runs/her__seed2/progress.json"));
  EXPECT_FALSE(fs::exists(split + "/runs/curricullm__seed1"));
  rapidjson::Document partial = results_without_timing(split);
  ASSERT_EQ(partial["methods"].Size(), 2u);
  EXPECT_EQ(partial["methods"][1]["runs"].GetInt(), 1);
  CommandResult rest = testing::run_curricullm(std::string(kTinyExperiment) + "--out " + split);
  ASSERT_EQ(rest.code, 0) << rest.out;
  EXPECT_NE(rest.out.find("experiment " + split +
                          ": 4 runs, 1 already finished, 3 completed now, 0 failed\n"),
            std::string::npos)
      << rest.out;
  EXPECT_TRUE(results_without_timing(split) == results_without_timing(whole));
  CommandResult unknown = testing::run_curricullm(std::string(kTinyExperiment) +
                                                  "--only her__seed3 --plan --out " + split);
  EXPECT_EQ(unknown.code, 2);
  EXPECT_EQ(unknown.out,
            "curricullm: --only: 'her__seed3' is not a run of this experiment (its runs: "
            "curricullm__seed1, her__seed1, curricullm__seed2, her__seed2)\n");
  CommandResult twice = testing::run_curricullm(
      std::string(kTinyExperiment) + "--only her__seed1,her__seed1 --plan --out " + split);
  EXPECT_EQ(twice.code, 2);
  EXPECT_EQ(twice.out, "curricullm: --only: 'her__seed1' is listed twice\n");
  // --plan reads where a run stands: not started, or its newest resume point (the runs killed at
  // their third training report; her and curricullm report at their own spacing, so their newest
  // resume points are at 40 and 80 of 400 env steps).
  const std::string partial_dir = temp_dir("only_partial");
  CommandResult killed = testing::run_curricullm(
      std::string(kTinyExperiment) + "--only her__seed1,curricullm__seed2 --out " + partial_dir,
      "CURRICULLM_TEST_KILL_AT=train:1:3");
  EXPECT_EQ(killed.code, 1) << killed.out;
  CommandResult where =
      testing::run_curricullm(std::string(kTinyExperiment) + "--plan --out " + partial_dir);
  ASSERT_EQ(where.code, 0) << where.out;
  EXPECT_EQ(
      where.out,
      "curricullm__seed1            lineage 800 env steps, all candidates 2400: not started\n"
      "her__seed1                   lineage 400 env steps, all candidates 400: subtask 1 of 1, "
      "resume point at 40 of 400 env steps per candidate (interrupted)\n"
      "curricullm__seed2            lineage 800 env steps, all candidates 2400: subtask 1 of "
      "2, resume point at 80 of 400 env steps per candidate (interrupted)\n"
      "her__seed2                   lineage 400 env steps, all candidates 400: not started\n");
  // What the estimate counts as left: the whole plan of a run not started, the rest of its
  // subtask from the newest resume points (3 candidates at 80 of 400) and the subtasks after it.
  const std::vector<PlannedRun> runs = stored_runs(partial_dir);
  ASSERT_EQ(runs.size(), 4u);
  EXPECT_EQ(steps_left(partial_dir, runs[0]), 2400);
  EXPECT_EQ(steps_left(partial_dir, runs[1]), 400 - 40);
  EXPECT_EQ(steps_left(partial_dir, runs[2]), 3 * (400 - 80) + 3 * 400);
  EXPECT_EQ(steps_left(partial_dir, runs[3]), 400);
  EXPECT_EQ(steps_left(split, runs[3]), 0);  // finished
}

// `curricullm <args>` started in the background, stdout and stderr into `log`; its pid.
pid_t start_curricullm(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> words = {std::string(CURRICULLM_BINARY_DIR) + "/apps/curricullm"};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, words[0].c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

// Polls `ready` every 50 ms for at most a minute (a slow CI machine); whether it came true.
template <typename Ready>
bool eventually(Ready ready) {
  for (int i = 0; i < 1200; ++i) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// A SIGTERM to `experiment` alone (not its process group, as Ctrl-C would) reaches the run it
// is training, which would otherwise train on, an orphan holding its run.lock: the experiment
// starts nothing more, reports the run interrupted (not failed) and exits 128 + 15. A run that
// another process holds is then left to it, not failed.
TEST(ExperimentCli, AStopSignalReachesItsRunsAndARunHeldElsewhereIsLeftToIt) {
  const std::string dir = temp_dir("stopped"), log = dir + ".out";
  const std::vector<std::string> experiment = {
      "experiment", "--env",     "point-reach", "--methods", "her,zeroshot",
      "--seeds",    "1",         "--num-envs",  "4",         "--final-steps",
      "100000000",  "--threads", "1",           "--jobs",    "1",
      "--out",      dir};
  const std::string run_dir = dir + "/runs/her__seed1";
  const pid_t pid = start_curricullm(experiment, log);
  ASSERT_GT(pid, 0);
  // Its run has started and holds its lock: a live process to stop.
  ASSERT_TRUE(eventually([&] { return RunLock::held_by_another_process(run_dir); }))
      << testing::slurp(log);
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const std::string out = testing::slurp(log);
  ASSERT_TRUE(WIFEXITED(status)) << out;
  EXPECT_EQ(WEXITSTATUS(status), 128 + SIGTERM) << out;
  EXPECT_NE(out.find("[experiment] stopped her__seed1 (killed by signal 15) after "),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("experiment " + dir +
                     ": 2 runs, 0 already finished, 0 completed now, 0 failed\n"
                     "stopped by SIGTERM: 1 run(s) interrupted, 1 not started; the same command "
                     "resumes them\n"
                     "  interrupted her__seed1\n"),
            std::string::npos)
      << out;
  EXPECT_FALSE(RunLock::held_by_another_process(run_dir));  // no orphan trains on
  std::string plan_flags;
  for (const std::string& w : experiment) plan_flags += "'" + w + "' ";
  CommandResult where = testing::run_curricullm(plan_flags + "--plan");
  EXPECT_EQ(where.out,
            "her__seed1                   lineage 100000000 env steps, all candidates "
            "100000000: subtask 1 of 1 (interrupted)\n"
            "zeroshot__seed1              lineage 100000000 env steps, all candidates "
            "300000000: not started\n");

  // The run resumed by another process: the experiment leaves it to that process.
  const pid_t holder =
      start_curricullm({"run", "--resume", run_dir, "--threads", "1"}, dir + ".holder.out");
  ASSERT_GT(holder, 0);
  ASSERT_TRUE(eventually([&] { return RunLock::held_by_another_process(run_dir); }))
      << testing::slurp(dir + ".holder.out");
  CommandResult held = testing::run_curricullm(plan_flags + "--only her__seed1");
  ::kill(holder, SIGKILL);
  ::waitpid(holder, &status, 0);
  EXPECT_EQ(held.code, 0) << held.out;
  EXPECT_NE(held.out.find("[experiment] her__seed1 is running in another curricullm process "
                          "(its run.lock is held): left to it\n"),
            std::string::npos)
      << held.out;
  EXPECT_NE(held.out.find(": 2 runs, 0 already finished, 0 completed now, 0 failed, 1 left for "
                          "a later sitting (--only), 1 running elsewhere\n"),
            std::string::npos)
      << held.out;
}

TEST(ExperimentEstimate, RunsStartInOrderWhenASlotIsFree) {
  EXPECT_EQ(scheduled_wall_seconds({}, 2), 0.0);
  EXPECT_EQ(scheduled_wall_seconds({7177, 2408}, 2), 7177.0);  // the longest run bounds it
  EXPECT_EQ(scheduled_wall_seconds({7177, 2408}, 1), 9585.0);
  EXPECT_EQ(scheduled_wall_seconds({1, 1, 1, 1}, 2), 2.0);
  EXPECT_EQ(scheduled_wall_seconds({3, 3, 2, 2, 2}, 2), 7.0);  // 3+2+2 | 3+2
  EXPECT_EQ(scheduled_wall_seconds({5, 1, 1, 1}, 2), 5.0);     // 5 | 1+1+1
  EXPECT_EQ(scheduled_wall_seconds({4, 2}, 8), 4.0);
  EXPECT_EQ(scheduled_wall_seconds({4, 2}, 0), 6.0);  // fewer than 1 job: one at a time
}

// Methods run as separate experiments combine into the table one experiment of them all gives:
// `report A B --out C` equals the joint experiment's results.json (less wall times) exactly.
TEST(ExperimentCli, ReportCombinesExperimentsIntoTheJointResults) {
  const std::string joint = temp_dir("joint"), cl = temp_dir("only_cl"), her = temp_dir("only_her"),
                    out = temp_dir("combined");
  auto experiment = [](const std::string& methods, const std::string& dir) {
    std::string cmd = kTinyExperiment;
    cmd.replace(cmd.find("curricullm,her"), 14, methods);
    cmd.replace(cmd.find("--seeds 2"), 9, "--seeds 1");
    CommandResult r = testing::run_curricullm(cmd + "--out " + dir);
    ASSERT_EQ(r.code, 0) << r.out;
  };
  experiment("curricullm,her", joint);
  experiment("curricullm", cl);
  experiment("her", her);
  CommandResult r = testing::run_curricullm("report " + cl + " " + her + " --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out, "wrote " + out + "/results.json, results.csv and results.html\n");
  EXPECT_TRUE(results_without_timing(out) == results_without_timing(joint));
  const std::string html = read_file(out + "/results.html");
  EXPECT_NE(html.find("href=\"../curricullm_experiment_only_her/runs/her__seed1/report.html\""),
            std::string::npos);
  EXPECT_NE(html.find("curricullm (1)"), std::string::npos);

  CommandResult twice = testing::run_curricullm("report " + cl + " " + joint + " --out " + out);
  EXPECT_EQ(twice.code, 2);
  EXPECT_EQ(twice.out, "curricullm: method 'curricullm' is in both " + cl +
                           "/experiment.json and " + joint +
                           "/experiment.json: each method of the results comes from one "
                           "experiment (label one of them to show both: --label " +
                           joint + "=NAME)\n");
  // Labelled, one method from two experiments shows as two series; the same configuration and
  // seed give the same numbers under both names. --label takes one value (joint stays a DIR).
  const std::string both = temp_dir("labelled");
  CommandResult labelled = testing::run_curricullm("report " + cl + " --label " + joint +
                                                   "=again " + joint + " --out " + both);
  ASSERT_EQ(labelled.code, 0) << labelled.out;
  rapidjson::Document l = results_without_timing(both);
  ASSERT_EQ(l["methods"].Size(), 3u);
  const rapidjson::Value &plain = l["methods"][0], &relabelled = l["methods"][1];
  EXPECT_STREQ(plain["method"].GetString(), "curricullm");
  EXPECT_STREQ(relabelled["method"].GetString(), "curricullm [again]");
  EXPECT_STREQ(l["methods"][2]["method"].GetString(), "her [again]");
  EXPECT_STREQ(relabelled["per_run"][0]["name"].GetString(), "curricullm__seed1 [again]");
  EXPECT_EQ(relabelled["final"]["success_rate"]["mean"].GetDouble(),
            plain["final"]["success_rate"]["mean"].GetDouble());
  EXPECT_TRUE(relabelled["configuration"] == plain["configuration"]);
  EXPECT_STREQ(plain["configuration"]["method"].GetString(), "curricullm");
  EXPECT_EQ(plain["configuration"]["steps_per_subtask"].GetInt(), 400);
  EXPECT_FALSE(plain["configuration"].HasMember("seed"));
  EXPECT_NE(read_file(both + "/results.csv").find("\ncurricullm [again],final,success_rate,,1,"),
            std::string::npos);
  const std::string labelled_html = read_file(both + "/results.html");
  for (const std::string& s :
       {std::string("<p>Every method: <code>env &quot;point-reach&quot;, "),
        std::string("<tr><td>her [again]</td><td>../curricullm_experiment_joint</td><td><code>"
                    "method &quot;her&quot;, llm &quot;none&quot;, samples 1</code>"),
        std::string(">curricullm__seed1 [again]</a>")})
    EXPECT_NE(labelled_html.find(s), std::string::npos) << s;
  const std::pair<std::string, std::string> bad_labels[] = {
      {"--label " + joint,
       "report: --label '" + joint + "': give DIR=NAME (DIR one of the experiments)"},
      {"--label " + her + "=x",
       "report: --label '" + her + "=x': " + her + " is not one of the experiments given"},
      {"--label " + joint + "=a,b", "report: --label '" + joint +
                                        "=a,b': the label 'a,b' holds a comma, a quote, a "
                                        "bracket or a control character"},
      {"--label " + joint + "=", "report: --label '" + joint + "=': the label is empty"},
      {"--label " + joint + "=x --label " + joint + "/=y",
       "report: --label: " + joint + "/ is labelled twice"},
      {"--label " + cl + "=x --label " + joint + "=x",
       "method 'curricullm [x]' is in both " + cl + "/experiment.json and " + joint +
           "/experiment.json: each method of the results comes from one experiment (give " + joint +
           " another label)"},
  };
  for (const auto& [flags, error] : bad_labels) {
    CommandResult bad =
        testing::run_curricullm("report " + cl + " " + joint + " " + flags + " --out " + both);
    EXPECT_EQ(bad.code, 2) << flags;
    EXPECT_EQ(bad.out, "curricullm: " + error + "\n") << flags;
  }
  CommandResult run_label =
      testing::run_curricullm("report " + cl + "/runs/curricullm__seed1 --label " + cl + "=x");
  EXPECT_EQ(run_label.code, 2);
  EXPECT_EQ(run_label.out, "curricullm: report: --label applies to experiments (" + cl +
                               "/runs/curricullm__seed1 is a run directory)\n");
  CommandResult again = testing::run_curricullm("report " + cl + " " + cl + "/ --out " + out);
  EXPECT_EQ(again.code, 2);
  EXPECT_EQ(again.out, "curricullm: report: " + cl + "/ is given twice\n");
  // Into an input, or another experiment (also from one experiment): refused.
  for (const std::string& args : {cl + " " + her + " --out " + her,
                                  cl + " " + her + " --out " + joint, cl + " --out " + her}) {
    CommandResult over = testing::run_curricullm("report " + args);
    EXPECT_EQ(over.code, 2) << args;
    const std::string into = args.substr(args.rfind(' ') + 1);
    EXPECT_EQ(over.out, "curricullm: report: --out " + into +
                            " is an experiment or run directory; results written with --out go "
                            "into another directory\n");
  }
  CommandResult no_out = testing::run_curricullm("report " + cl + " " + her);
  EXPECT_EQ(no_out.code, 2);
  EXPECT_EQ(no_out.out,
            "curricullm: report: 2 experiments need --out DIR (where their combined results go)\n");
  const std::string ant = temp_dir("other_env");
  fs::create_directories(ant);
  std::string plan = read_file(her + "/experiment.json");
  plan.replace(plan.find("\"point-reach\""), 13, "\"ant\"");
  write_file_atomic(ant + "/experiment.json", plan);
  CommandResult env = testing::run_curricullm("report " + cl + " " + ant + " --out " + out);
  EXPECT_EQ(env.code, 2);
  EXPECT_EQ(env.out, "curricullm: " + ant + "/experiment.json: env 'ant' differs from " + cl +
                         "/experiment.json's 'point-reach': only experiments on one env combine\n");
  CommandResult run_dir =
      testing::run_curricullm("report " + cl + " " + cl + "/runs/her__seed1 --out " + out);
  EXPECT_EQ(run_dir.code, 2);
  EXPECT_EQ(run_dir.out, "curricullm: report: " + cl +
                             "/runs/her__seed1 is not an experiment (no experiment.json): only "
                             "experiments combine\n");
}

}  // namespace
}  // namespace curricullm
