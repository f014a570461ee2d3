add_executable(curricullm main.cpp cmd_envs.cpp cmd_bench.cpp cmd_prompt.cpp cmd_train.cpp cmd_kernel.cpp
  reward_file.cpp input_files.cpp flags.cpp cmd_run.cpp cmd_eval.cpp cmd_report.cpp
  cmd_experiment.cpp)
target_link_libraries(curricullm PRIVATE curricullm_curriculum curricullm_bench CLI11::CLI11)
