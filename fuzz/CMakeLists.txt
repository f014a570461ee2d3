# libFuzzer targets for every parser of untrusted input (scripts/fuzz builds and runs them).
# A project of its own, built with clang-16 and -fsanitize=fuzzer,address,undefined, from the
# few sources each parser needs: the main build (g++, LLVM JIT, Bullet worlds) is not involved.
cmake_minimum_required(VERSION 3.25)
project(curricullm_fuzz C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(repo ${CMAKE_CURRENT_SOURCE_DIR}/..)

find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
find_package(tinyxml2 REQUIRED)

# UBSan reports stay recoverable so that fuzz/ubsan.supp can silence known reports in
# system header; scripts/fuzz runs with halt_on_error=1, so every other report is a crash.
# curriculum/json_util.cpp converts JSON numbers itself (RapidJSON 1.1.0's strtod has undefined
# behaviour on long significands and huge exponents), so no report of that kind is silenced.
set(sanitize -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -g -O1)

function(fuzz_target name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_include_directories(${name} PRIVATE ${repo})
  target_compile_options(${name} PRIVATE ${sanitize})
  target_link_options(${name} PRIVATE ${sanitize})
endfunction()

set(core ${repo}/core/io.cpp ${repo}/core/schema.cpp ${repo}/core/env.cpp
    ${repo}/core/goal_ranges.cpp ${repo}/core/obs_layout.cpp)
set(text ${repo}/curriculum/text_util.cpp)
set(json ${repo}/curriculum/json_util.cpp)

fuzz_target(fuzz_curriculum ${repo}/curriculum/parsers.cpp ${text} ${core})
fuzz_target(fuzz_task_code ${repo}/curriculum/parsers.cpp ${text} ${core})
fuzz_target(fuzz_decision ${repo}/curriculum/parsers.cpp ${text} ${core})
fuzz_target(fuzz_goal_ranges ${repo}/curriculum/parsers.cpp ${text} ${core})
fuzz_target(fuzz_transcript ${repo}/curriculum/transcript.cpp ${repo}/curriculum/llm_client.cpp
            ${json} ${text} ${core})
fuzz_target(fuzz_run_json ${repo}/curriculum/run_dir.cpp ${repo}/curriculum/parsers.cpp
            ${repo}/curriculum/run_choices.cpp ${repo}/learners/algo.cpp ${json} ${text} ${core})
fuzz_target(fuzz_checkpoint ${repo}/learners/checkpoint.cpp ${core})
fuzz_target(fuzz_urdf ${repo}/robots/urdf.cpp ${repo}/robots/robot_model.cpp
            ${repo}/robots/bullet_world.cpp ${core})
target_link_libraries(fuzz_urdf PRIVATE tinyxml2::tinyxml2 curricullm_bullet)
fuzz_target(fuzz_tfevents ${repo}/curriculum/tfevents.cpp ${core})
