// `curricullm report DIR`: writes (refreshes) DIR/report.html, a self-contained static page of
// the run (curriculum/report.h). Safe on a run in progress: it only reads the run's files.
#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "core/io.h"
#include "curriculum/report.h"

namespace curricullm {

void add_report_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("report", "Write DIR/report.html for a run directory");
  auto dir = std::make_shared<std::string>();
  cmd->add_option("dir", *dir, "Run directory")->required();
  cmd->callback([dir] {
    if (!file_exists(*dir + "/config.json"))
      throw UsageError(*dir + " is not a run directory (no config.json)");
    std::printf("wrote %s\n", write_report(*dir).c_str());
  });
}

}  // namespace curricullm
