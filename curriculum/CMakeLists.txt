# curriculum: the CurricuLLM method's pieces: prompts (templates in prompts/*.txt, embedded at
# build time), LLM clients (builtin designer, OpenAI-compatible over libcurl, replay), parsers
# with repair, statistics text, run directory; the Algorithm-1 loop (loop.h) with its training
# (loop_train.h), evaluation (run_eval.h), TensorBoard file (tfevents.h, run_events.h) and
# report.html (report.h).
include(prompt_templates.cmake)
add_library(curricullm_curriculum STATIC
  builtin_designer.cpp
  budgets.cpp
  experiment.cpp
  json_util.cpp
  llm_backends.cpp
  llm_client.cpp
  loop.cpp
  loop_train.cpp
  openai_client.cpp
  parsers.cpp
  prompts.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/prompt_templates.cpp
  repair.cpp
  replay_client.cpp
  report.cpp
  run_choices.cpp
  run_config.cpp
  scale_out.cpp
  run_dir.cpp
  run_eval.cpp
  run_events.cpp
  statistics.cpp
  text_util.cpp
  tfevents.cpp
  transcript.cpp
)
target_include_directories(curricullm_curriculum PRIVATE ${RAPIDJSON_INCLUDE_DIRS})
# The loop (loop*.cpp, run_*.cpp) trains with the learners and compiles rewards with the JIT.
target_link_libraries(curricullm_curriculum PUBLIC curricullm_learners curricullm_jit
  curricullm_robots curricullm_kernel_codegen curricullm_core PRIVATE CURL::libcurl)
