// `curricullm report DIR`: writes (refreshes) DIR/report.html, a self-contained static page of
// the run (curriculum/report.h), or an experiment's results.*; `report A B --out C` combines
// experiments A and B (methods run as separate experiments) into C/results.*. Safe on runs in
// progress: it only reads their files.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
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

// results.* of one experiment (into itself by default) or of several combined (into --out).
void report_experiments(const std::vector<std::string>& dirs, const std::string& out) {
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
  const std::string target = out.empty() ? first : out;
  usage_checked([&] { write_experiment_results(dirs, target); });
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
  cmd->add_option("dir", *dirs, "Run or experiment directory (several: experiments to combine)")
      ->required();
  cmd->add_option("--out", *out,
                  "Experiments: write results.json, results.csv and results.html here (needed "
                  "with several; default: the experiment's own directory)");
  cmd->callback([dirs, out] {
    if (dirs->size() == 1 && !file_exists(dirs->front() + "/experiment.json"))
      report_run(dirs->front(), *out);
    else
      report_experiments(*dirs, *out);
  });
}

}  // namespace curricullm
