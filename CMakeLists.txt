# CurricuLLM-C++: one static library per top-level folder; includes only go downwards
# (core < robots < kernels < jit < learners < curriculum < apps). See ../shared/DESIGN.md.
cmake_minimum_required(VERSION 3.25)
project(curricullm VERSION 0.1 LANGUAGES C CXX)  # C is needed by LLVMConfig

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

option(CURRICULLM_NATIVE "Compile for the host CPU (-march=native)" ON)
if(CURRICULLM_NATIVE)
  add_compile_options(-march=native)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter -fno-math-errno)
# scripts/test --sanitize: the whole project and its tests under ASan + UBSan, every UBSan report
# fatal. System libraries (Bullet, TBB, LLVM) and JIT-compiled kernels are not instrumented.
option(CURRICULLM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(CURRICULLM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()
include(CheckLinkerFlag)
check_linker_flag(CXX "-fuse-ld=lld" CURRICULLM_HAS_LLD)
if(CURRICULLM_HAS_LLD)
  add_link_options(-fuse-ld=lld)
endif()

find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
# Optional: Bullet's static libraries built from Debian's own 3.24 source package with -O3
# -march=native and the project's armature patch (scripts/build-bullet-native prints the flag).
# The headers come with them (the patch adds a field to btMultibodyLink): <lib dir>/../include.
# The default is the packaged build (RelWithDebInfo, shared, Debian's hardening flags).
set(CURRICULLM_BULLET_LIB_DIR "" CACHE PATH
    "Directory with libBulletDynamics.a, libBulletCollision.a, libLinearMath.a to link instead of the system's Bullet")
if(CURRICULLM_BULLET_LIB_DIR)
  foreach(lib BulletDynamics BulletCollision LinearMath)
    if(NOT EXISTS "${CURRICULLM_BULLET_LIB_DIR}/lib${lib}.a")
      message(FATAL_ERROR "CURRICULLM_BULLET_LIB_DIR=${CURRICULLM_BULLET_LIB_DIR} has no lib${lib}.a")
    endif()
  endforeach()
  get_filename_component(bullet_headers "${CURRICULLM_BULLET_LIB_DIR}/../include" ABSOLUTE)
  if(NOT EXISTS "${bullet_headers}/BulletDynamics/Featherstone/btMultiBodyLink.h")
    message(FATAL_ERROR "CURRICULLM_BULLET_LIB_DIR=${CURRICULLM_BULLET_LIB_DIR}: no Bullet headers "
                        "in ${bullet_headers} (scripts/build-bullet-native installs them)")
  endif()
  add_library(curricullm_bullet INTERFACE)
  target_include_directories(curricullm_bullet SYSTEM INTERFACE "${bullet_headers}")
  target_link_libraries(curricullm_bullet INTERFACE
    "${CURRICULLM_BULLET_LIB_DIR}/libBulletDynamics.a"
    "${CURRICULLM_BULLET_LIB_DIR}/libBulletCollision.a"
    "${CURRICULLM_BULLET_LIB_DIR}/libLinearMath.a")
  message(STATUS "Bullet: static libraries from ${CURRICULLM_BULLET_LIB_DIR}")
else()
  add_library(curricullm_bullet INTERFACE)
  target_link_libraries(curricullm_bullet INTERFACE PkgConfig::BULLET)
endif()
find_package(LLVM 16 REQUIRED CONFIG PATHS /usr/lib/llvm-16/lib/cmake/llvm NO_DEFAULT_PATH)
find_package(Clang REQUIRED CONFIG PATHS /usr/lib/llvm-16/lib/cmake/clang NO_DEFAULT_PATH)
# OpenMPI (optional): `mpirun -np R curricullm ...` scale-out (core/cluster.h). Off when not
# installed or with -DCURRICULLM_MPI=OFF; the build and every single-process feature work
# without it.
option(CURRICULLM_MPI "Build with MPI when it is installed" ON)
set(CURRICULLM_HAS_MPI OFF)
if(CURRICULLM_MPI)
  find_package(MPI COMPONENTS C QUIET)
  if(MPI_C_FOUND)
    set(CURRICULLM_HAS_MPI ON)
  endif()
endif()
message(STATUS "MPI scale-out: ${CURRICULLM_HAS_MPI}")
find_package(CURL REQUIRED)
find_package(RapidJSON REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
# MuJoCo (peer benchmark only). Debian's mujocoConfig.cmake names a missing qhull include
# directory, so locate the library directly.
find_library(MUJOCO_LIBRARY NAMES mujoco libmujoco.so.2.2.2)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h)

enable_testing()
include_directories(${CMAKE_SOURCE_DIR})

add_subdirectory(core)
add_subdirectory(robots)
add_subdirectory(kernels)
add_subdirectory(jit)
add_subdirectory(learners)
add_subdirectory(curriculum)
add_subdirectory(apps)
add_subdirectory(bench)
add_subdirectory(tests)
