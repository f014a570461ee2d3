# One test executable per component; each is registered with ctest via gtest_discover_tests.
include(GoogleTest)
function(curricullm_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CURRICULLM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" CURRICULLM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

curricullm_test(core_schema_test curricullm_core)
curricullm_test(core_rng_test curricullm_core)
curricullm_test(core_batch_env_test curricullm_core)
curricullm_test(robots_ant_test curricullm_kernels curricullm_robots)
curricullm_test(robots_fetch_test curricullm_kernels curricullm_robots)
curricullm_test(robots_antmaze_test curricullm_kernels curricullm_robots)
curricullm_test(robots_urdf_test curricullm_robots)
curricullm_test(robots_humanoid_test curricullm_kernels curricullm_robots)
curricullm_test(apps_cli_test curricullm_core)
add_dependencies(apps_cli_test curricullm)

# curriculum/: prompts, parsers, LLM clients (against a loopback HTTP server), run directory.
add_library(curricullm_test_support STATIC support/test_http_server.cpp support/reward_check.cpp)
target_include_directories(curricullm_test_support PUBLIC ${RAPIDJSON_INCLUDE_DIRS})
target_link_libraries(curricullm_test_support PUBLIC curricullm_curriculum Threads::Threads)
target_compile_definitions(curricullm_test_support PRIVATE
  CURRICULLM_CXX_COMPILER="${CMAKE_CXX_COMPILER}")
foreach(t parsers prompts statistics builtin openai replay repair run_dir)
  curricullm_test(curriculum_${t}_test curricullm_test_support curricullm_curriculum
    curricullm_robots)
endforeach()
curricullm_test(curriculum_prompt_cli_test curricullm_core)
add_dependencies(curriculum_prompt_cli_test curricullm)
