// curricullm: the command-line driver. Thin by design: flags in, library calls, output out.
// Under `mpirun -np R` (core/cluster.h) every rank runs this; verbs that do not scale out
// refuse to run on more than one rank, and an error on any rank ends the whole job.
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "core/cluster.h"

namespace {

// Verbs that run on R > 1 ranks: run, train, experiment and bench scale.
bool scales_out(int argc, char** argv) {
  std::vector<const char*> words;  // the verb and its sub-verb
  for (int i = 1; i < argc && words.size() < 2; ++i)
    if (argv[i][0] != '-') words.push_back(argv[i]);
  if (words.empty()) return true;  // no verb: CLI11 reports it
  if (std::strcmp(words[0], "bench") == 0)
    return words.size() == 2 && std::strcmp(words[1], "scale") == 0;
  return std::strcmp(words[0], "train") == 0 || std::strcmp(words[0], "run") == 0 ||
         std::strcmp(words[0], "experiment") == 0;
}

int run(int argc, char** argv) {
  using namespace curricullm;
  CLI::App app{"CurricuLLM-C++: LLM-designed task curricula for robot RL, on a throughput engine",
               "curricullm"};
  app.footer(
      cluster_compiled()
          ? "MPI scale-out: on (mpirun -np R curricullm run ...: candidates across ranks, or "
            "data-parallel candidates with --ranks-per-candidate; "
            "mpirun -np R curricullm train ...: data-parallel PPO and SAC; "
            "mpirun -np R curricullm experiment ...: each run across the ranks)"
          : "MPI scale-out: off (this build has no MPI; install libopenmpi-dev and "
            "rebuild)");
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
    if (cluster_size() > 1 && !scales_out(argc, argv))
      throw UsageError("this verb runs on one rank; under mpirun with " +
                       std::to_string(cluster_size()) +
                       " ranks only run, train, experiment and bench scale run");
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

}  // namespace

int main(int argc, char** argv) {
  using namespace curricullm;
  try {
    cluster_init(&argc, &argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "curricullm: error: %s\n", e.what());
    return 1;
  }
  const int code = run(argc, argv);
  if (code != 0 && cluster_world_size() > 1) {
    // The other ranks may wait in a collective for this one: end them all, naming this rank.
    std::fprintf(stderr, "curricullm: rank %d of %d failed (exit %d); ending the job\n",
                 cluster_world_rank(), cluster_world_size(), code);
    std::fflush(stderr);
    cluster_abort(code);
  }
  cluster_finalize();
  return code;
}
