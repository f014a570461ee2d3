# learners: Eigen MLPs, PPO, SAC, HER, checkpoints, the group trainer and the `train` run.
# Eigen runs single-threaded inside TBB tasks (no OpenMP). GEMM blocking buffers stay on the
# stack up to 1 MiB (Eigen's default is 128 KiB, beyond which every product calls malloc):
# with chunks of <= 1024 samples no forward/backward allocates. Every translation unit that
# includes Eigen must see the same value, so it is PUBLIC.
add_library(curricullm_learners STATIC
  algo.cpp config_options.cpp mlp.cpp checkpoint.cpp learner.cpp ppo.cpp sac.cpp replay.cpp group_trainer.cpp train_run.cpp
  pendulum_solve.cpp matmul_bf16.cpp)
target_link_libraries(curricullm_learners PUBLIC curricullm_kernels curricullm_robots curricullm_core Eigen3::Eigen)
target_compile_definitions(curricullm_learners PUBLIC EIGEN_DONT_PARALLELIZE EIGEN_STACK_ALLOCATION_LIMIT=1048576)
target_compile_options(curricullm_learners PRIVATE -O3 -Wno-restrict)
# GCC 12 reports false positives inside its AVX-512 intrinsics headers when Eigen is inlined.
target_compile_options(curricullm_learners PUBLIC -Wno-maybe-uninitialized)
# The bf16 kernels alone are built for AMX and AVX512-BF16; each runs only where
# bf16_kernel_available() says so.
set_source_files_properties(matmul_bf16.cpp PROPERTIES COMPILE_OPTIONS "-mamx-tile;-mamx-bf16;-mavx512f;-mavx512bw;-mavx512bf16")
