# Built-in rewards: NAME:ENV:SNIPPET (the snippet is written against reward_api.h).
set(CURRICULLM_BUILTIN_REWARDS
  ant_human:ant:${CMAKE_CURRENT_SOURCE_DIR}/builtin/ant_human.cpp
  fetch_push_dense:fetch-push:${CMAKE_CURRENT_SOURCE_DIR}/builtin/fetch_push_dense.cpp
  fetch_push_sparse:fetch-push:${CMAKE_CURRENT_SOURCE_DIR}/builtin/fetch_push_sparse.cpp
  fetch_slide_dense:fetch-slide:${CMAKE_CURRENT_SOURCE_DIR}/builtin/fetch_slide_dense.cpp
  fetch_slide_sparse:fetch-slide:${CMAKE_CURRENT_SOURCE_DIR}/builtin/fetch_slide_sparse.cpp
  antmaze_umaze_dense:antmaze-umaze:${CMAKE_CURRENT_SOURCE_DIR}/builtin/antmaze_umaze_dense.cpp
  antmaze_umaze_sparse:antmaze-umaze:${CMAKE_CURRENT_SOURCE_DIR}/builtin/antmaze_umaze_sparse.cpp
  humanoid_human:humanoid-velocity:${CMAKE_CURRENT_SOURCE_DIR}/builtin/humanoid_human.cpp
  humanoid_human_alive:humanoid-velocity:${CMAKE_CURRENT_SOURCE_DIR}/builtin/humanoid_human_alive.cpp
  pendulum_gym:pendulum:${CMAKE_CURRENT_SOURCE_DIR}/builtin/pendulum_gym.cpp
  point_reach_sparse:point-reach:${CMAKE_CURRENT_SOURCE_DIR}/builtin/point_reach_sparse.cpp
  point_reach_dense:point-reach:${CMAKE_CURRENT_SOURCE_DIR}/builtin/point_reach_dense.cpp
  humanoid_basic_locomotion:humanoid-velocity:${CMAKE_CURRENT_SOURCE_DIR}/builtin/humanoid_basic_locomotion.cpp
)

# Text generation from schemas (no robots dependency): used by the JIT and by the generator.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/reward_api.h CURRICULLM_REWARD_API_TEXT)
configure_file(reward_api_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/reward_api_text.cpp @ONLY)
add_library(curricullm_kernel_codegen STATIC codegen.cpp ${CMAKE_CURRENT_BINARY_DIR}/reward_api_text.cpp)
target_link_libraries(curricullm_kernel_codegen PUBLIC curricullm_core)

add_executable(curricullm_kernelgen kernelgen.cpp)
target_link_libraries(curricullm_kernelgen PRIVATE curricullm_kernel_codegen curricullm_robots)

set(builtin_sources "")
set(builtin_args "")
foreach(entry ${CURRICULLM_BUILTIN_REWARDS})
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 2 path)
  list(APPEND builtin_sources ${path})
  list(APPEND builtin_args ${entry})
endforeach()
set(generated ${CMAKE_CURRENT_BINARY_DIR}/builtin_kernels_code.cpp)
set(generated_table ${CMAKE_CURRENT_BINARY_DIR}/builtin_kernels_table.cpp)
add_custom_command(OUTPUT ${generated} ${generated_table}
  COMMAND curricullm_kernelgen ${generated} ${generated_table} ${builtin_args}
  DEPENDS curricullm_kernelgen ${builtin_sources} reward_api.h
  COMMENT "Generating built-in reward kernels")
# Same floating-point rules as the JIT (no FMA contraction, no errno) so twins match bitwise.
# -fno-semantic-interposition: under -fPIC, GCC would otherwise not inline the (interposable)
# reward_curriculum into the loop, and the kernel would be a scalar call per env.
set_source_files_properties(${generated} PROPERTIES COMPILE_OPTIONS
  "-O3;-ffp-contract=off;-fno-math-errno;-fno-semantic-interposition;-fwrapv")

add_library(curricullm_kernels STATIC builtin_kernels.cpp reward_kernel.cpp ${generated} ${generated_table})
target_link_libraries(curricullm_kernels PUBLIC curricullm_kernel_codegen curricullm_core)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS reward_api.h)
