# The reward JIT (Clang/LLVM 16): sandboxed front end, optimiser, ORC linker, probe, cache.
# The heavy Clang/LLVM translation units are frontend.cpp, sandbox_ast.cpp, backend.cpp and
# orc_host.cpp; the rest include no LLVM header (worker.cpp only ErrorHandling.h).
add_library(curricullm_jit STATIC
  compile.cpp cache.cpp probe.cpp subprocess.cpp worker.cpp allowlist.cpp
  frontend.cpp sandbox_ast.cpp backend.cpp orc_host.cpp)
separate_arguments(CURRICULLM_LLVM_DEFINITIONS NATIVE_COMMAND "${LLVM_DEFINITIONS}")
target_compile_definitions(curricullm_jit PRIVATE ${CURRICULLM_LLVM_DEFINITIONS})
target_include_directories(curricullm_jit SYSTEM PRIVATE ${LLVM_INCLUDE_DIRS} ${CLANG_INCLUDE_DIRS})
target_link_libraries(curricullm_jit
  PUBLIC curricullm_kernels curricullm_core
  PRIVATE clang-cpp LLVM ${CMAKE_DL_LIBS})
# GCC sees a null `this` in inlined clang AST header code that never runs with one.
set_source_files_properties(sandbox_ast.cpp PROPERTIES COMPILE_OPTIONS "-Wno-nonnull")
