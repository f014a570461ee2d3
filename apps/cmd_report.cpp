// `curricullm report DIR`: writes (refreshes) DIR/report.html, a self-contained static page of
// the run (curriculum/report.h). Safe on a run in progress: it only reads the run's files.
#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "core/io.h"
#include "curriculum/experiment.h"
#include "curriculum/report.h"

namespace curricullm {

void add_report_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "report", "Write DIR/report.html for a run directory (results.* for an experiment)");
  auto dir = std::make_shared<std::string>();
  cmd->add_option("dir", *dir, "Run or experiment directory")->required();
  cmd->callback([dir] {
    if (file_exists(*dir + "/experiment.json")) {
      write_experiment_results(*dir);
      std::printf("wrote %s/results.json, results.csv and results.html\n", dir->c_str());
      return;
    }
    if (!file_exists(*dir + "/config.json"))
      throw UsageError(*dir +
                       " is neither a run directory (no config.json) nor an experiment "
                       "(no experiment.json)");
    std::printf("wrote %s\n", write_report(*dir).c_str());
  });
}

}  // namespace curricullm
