// curricullm: the command-line driver. Thin by design: flags in, library calls, output out.
#include <cstdio>
#include <exception>
#include <new>

#include "apps/commands.h"

int main(int argc, char** argv) {
  using namespace curricullm;
  CLI::App app{"CurricuLLM-C++: LLM-designed task curricula for robot RL, on a throughput engine",
               "curricullm"};
  app.require_subcommand(1);
  add_envs_command(app);
  add_bench_command(app);
  add_prompt_command(app);
  add_train_command(app);
  add_kernel_command(app);
  add_run_command(app);
  add_eval_command(app);
  add_report_command(app);
  add_experiment_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "curricullm: %s\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "curricullm: error: not enough memory for what the flags ask: fewer envs "
                 "(--num-envs) or candidates (--samples), or a smaller SAC replay\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "curricullm: error: %s\n", e.what());
    return 1;
  }
  return command_exit_code();
}
