# Measurement routines behind `curricullm bench ...` (and the Google Benchmark suites below).
add_library(curricullm_bench STATIC env_bench.cpp mujoco_ant.cpp mujoco_fetch.cpp learner_bench.cpp)
target_link_libraries(curricullm_bench PUBLIC curricullm_learners curricullm_kernels curricullm_robots curricullm_core)
if(MUJOCO_LIBRARY AND MUJOCO_INCLUDE_DIR)
  target_link_libraries(curricullm_bench PRIVATE ${MUJOCO_LIBRARY})
  target_include_directories(curricullm_bench PRIVATE ${MUJOCO_INCLUDE_DIR})
  target_compile_definitions(curricullm_bench PRIVATE CURRICULLM_HAVE_MUJOCO)
endif()

add_executable(bench_env bench_env.cpp)
target_link_libraries(bench_env PRIVATE curricullm_bench benchmark::benchmark)

add_executable(bench_learners bench_learners.cpp)
target_link_libraries(bench_learners PRIVATE curricullm_bench benchmark::benchmark)
