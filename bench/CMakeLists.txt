# Measurement routines behind `curricullm bench ...` (and the Google Benchmark suites below).
# bench/torch_reward.py is embedded so `curricullm bench kernel` runs from any directory.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/torch_reward.py CURRICULLM_TORCH_SCRIPT)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/torch_reward_text.cpp CONTENT
  "// Generated from bench/torch_reward.py by CMake; do not edit.\n#include <string>\nnamespace curricullm {\nconst std::string& torch_reward_script() {\n  static const std::string text = R\"CURRICULLM_RAW(@CURRICULLM_TORCH_SCRIPT@)CURRICULLM_RAW\";\n  return text;\n}\n}  // namespace curricullm\n" @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS torch_reward.py)
add_library(curricullm_bench STATIC env_bench.cpp mujoco_ant.cpp mujoco_fetch.cpp learner_bench.cpp kernel_bench.cpp loop_bench.cpp scale_bench.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/torch_reward_text.cpp)
target_link_libraries(curricullm_bench PUBLIC curricullm_curriculum curricullm_jit curricullm_learners curricullm_kernels curricullm_robots curricullm_core
  PRIVATE ${CMAKE_DL_LIBS})
if(MUJOCO_LIBRARY AND MUJOCO_INCLUDE_DIR)
  target_link_libraries(curricullm_bench PRIVATE ${MUJOCO_LIBRARY})
  target_include_directories(curricullm_bench PRIVATE ${MUJOCO_INCLUDE_DIR})
  target_compile_definitions(curricullm_bench PRIVATE CURRICULLM_HAVE_MUJOCO)
  target_sources(curricullm_bench PRIVATE mujoco_runner.cpp)
endif()

add_executable(bench_env bench_env.cpp)
target_link_libraries(bench_env PRIVATE curricullm_bench benchmark::benchmark)

add_executable(bench_learners bench_learners.cpp)
target_link_libraries(bench_learners PRIVATE curricullm_bench benchmark::benchmark)
add_executable(bench_kernels bench_kernels.cpp)
target_link_libraries(bench_kernels PRIVATE curricullm_bench benchmark::benchmark)
