// The `curricullm` CLI's subcommands. Each add_* registers one verb on the app; the handlers only
// parse flags, call library functions and print. Exit codes: 0 ok, 1 failure of the work itself
// (e.g. a reward that does not compile), 2 usage errors (bad flag, unknown env, unreadable file).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <stdexcept>
#include <string>

namespace curricullm {

// Thrown by handlers for usage errors (exit 2); other exceptions exit 1.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Runs a handler's checks of its flags and inputs: what they throw is a usage error (exit 2),
// std::invalid_argument from the library's validators included. Everything a handler does
// outside usage_checked is the work, whose failures exit 1 whatever their exception type (an
// invalid_argument deep inside the batch is not a bad flag).
template <class Check>
auto usage_checked(Check&& check) -> decltype(check()) {
  try {
    return check();
  } catch (const UsageError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

// The exit code a handler asks for; set by the callback, read by main().
int& command_exit_code();

void add_envs_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_prompt_command(CLI::App& app);
void add_train_command(CLI::App& app);
void add_kernel_command(CLI::App& app);
void add_run_command(CLI::App& app);
void add_eval_command(CLI::App& app);
void add_report_command(CLI::App& app);
void add_experiment_command(CLI::App& app);
// `bench kernel`, registered on the `bench` subcommand (apps/cmd_bench.cpp).
void add_bench_kernel_command(CLI::App& bench);

}  // namespace curricullm
