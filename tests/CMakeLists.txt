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
curricullm_test(apps_cli_test curricullm_core)
add_dependencies(apps_cli_test curricullm)
curricullm_test(jit_compile_test curricullm_jit curricullm_robots)
curricullm_test(jit_sandbox_test curricullm_jit curricullm_robots)
curricullm_test(jit_probe_test curricullm_jit curricullm_robots)
