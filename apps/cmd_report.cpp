// `curricullm report DIR`: writes (refreshes) DIR/report.html, a self-contained static page of
// the run (curriculum/report.h), or an experiment's results.*; `report A B --out C` combines
// experiments A and B (methods run as separate experiments) into C/results.*, and
// `--label B=NAME` shows B's methods as "<method> [NAME]" (two experiments of one method, e.g.
// curricullm with other options, side by side). Safe on runs in progress: it only reads their
// files.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "core/io.h"
#include "curriculum/experiment.h"
#include "curriculum/report.h"

namespace curricullm {

namespace {

// DIR/report.html of one run directory.
void report_run(const std::string& dir, const std::string& out) {
  if (!file_exists(dir + "/config.json"))
    throw UsageError(dir +
                     " is neither a run directory (no config.json) nor an experiment "
                     "(no experiment.json)");
  if (!out.empty())
    throw UsageError("report: --out applies to experiments (" + dir +
                     " is a run directory; its report.html goes into it)");
  std::vector<std::string> damaged;
  const std::string page = write_report(dir, &damaged);
  for (const std::string& d : damaged)
    std::fprintf(stderr, "curricullm: report: could not read %s (shown as missing)\n", d.c_str());
  std::printf("wrote %s\n", page.c_str());
}

// --label DIR=NAME values, matched to the experiments given (the last '=' splits: names hold none).
std::vector<std::string> experiment_labels(const std::vector<std::string>& dirs,
                                           const std::vector<std::string>& labels) {
  namespace fs = std::filesystem;
  std::vector<std::string> by_dir(dirs.size());
  for (const std::string& l : labels) {
    const size_t eq = l.rfind('=');
    if (eq == std::string::npos)
      throw UsageError("report: --label '" + l + "': give DIR=NAME (DIR one of the experiments)");
    const std::string dir = l.substr(0, eq), name = l.substr(eq + 1);
    size_t i = 0;
    while (i < dirs.size() && fs::weakly_canonical(dirs[i]) != fs::weakly_canonical(dir)) ++i;
    if (i == dirs.size())
      throw UsageError("report: --label '" + l + "': " + dir +
                       " is not one of the experiments given");
    if (!by_dir[i].empty()) throw UsageError("report: --label: " + dir + " is labelled twice");
    try {
      check_experiment_label(name);
    } catch (const std::invalid_argument& e) {
      throw UsageError("report: --label '" + l + "': " + e.what());
    }
    by_dir[i] = name;
  }
  return by_dir;
}

// results.* of one experiment (into itself by default) or of several combined (into --out).
void report_experiments(const std::vector<std::string>& dirs, const std::string& out,
                        const std::vector<std::string>& labels) {
  const bool one = dirs.size() == 1;
  const std::string& first = dirs.front();
  for (const std::string& d : dirs)
    if (!file_exists(d + "/experiment.json"))
      throw UsageError("report: " + d +
                       " is not an experiment (no experiment.json): only experiments combine");
  if (!one && out.empty())
    throw UsageError("report: " + std::to_string(dirs.size()) +
                     " experiments need --out DIR (where their combined results go)");
  namespace fs = std::filesystem;
  std::set<fs::path> seen;
  for (const std::string& d : dirs)
    if (!seen.insert(fs::weakly_canonical(d)).second)
      throw UsageError("report: " + d + " is given twice");
  // Results written elsewhere never overwrite an experiment's or a run's own files.
  if (!out.empty() && (seen.count(fs::weakly_canonical(out)) ||
                       file_exists(out + "/experiment.json") || file_exists(out + "/config.json")))
    throw UsageError("report: --out " + out +
                     " is an experiment or run directory; results written with --out go into "
                     "another directory");
  const std::vector<std::string> by_dir = experiment_labels(dirs, labels);
  std::vector<ExperimentInput> inputs;
  for (size_t i = 0; i < dirs.size(); ++i) inputs.push_back({dirs[i], by_dir[i]});
  const std::string target = out.empty() ? first : out;
  usage_checked([&] { write_experiment_results(inputs, target); });
  std::printf("wrote %s/results.json, results.csv and results.html\n", target.c_str());
}

}  // namespace

void add_report_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Write DIR/report.html for a run directory, results.* for an experiment, or one combined "
      "results.* of several experiments (--out)");
  auto dirs = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  auto labels = std::make_shared<std::vector<std::string>>();
  cmd->add_option("dir", *dirs, "Run or experiment directory (several: experiments to combine)")
      ->required();
  cmd->add_option("--out", *out,
                  "Experiments: write results.json, results.csv and results.html here (needed "
                  "with several; default: the experiment's own directory)");
  cmd->add_option("--label", *labels,
                  "Experiments: DIR=NAME shows DIR's methods and runs as \"<method> [NAME]\", so "
                  "that two experiments of one method combine (repeatable)")
      ->allow_extra_args(false);
  cmd->callback([dirs, out, labels] {
    if (dirs->size() == 1 && !file_exists(dirs->front() + "/experiment.json")) {
      if (!labels->empty())
        throw UsageError("report: --label applies to experiments (" + dirs->front() +
                         " is a run directory)");
      report_run(dirs->front(), *out);
    } else {
      report_experiments(*dirs, *out, *labels);
    }
  });
}

}  // namespace curricullm
