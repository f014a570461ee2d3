# curriculum: the CurricuLLM method's pieces: prompts (templates in prompts/*.txt, embedded at
# build time), LLM clients (builtin designer, OpenAI-compatible over libcurl, replay), parsers
# with repair, statistics text, run directory.
include(prompt_templates.cmake)
add_library(curricullm_curriculum STATIC
  builtin_designer.cpp
  json_util.cpp
  llm_backends.cpp
  llm_client.cpp
  openai_client.cpp
  parsers.cpp
  prompts.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/prompt_templates.cpp
  repair.cpp
  replay_client.cpp
  run_dir.cpp
  statistics.cpp
  text_util.cpp
  transcript.cpp
)
target_include_directories(curricullm_curriculum PRIVATE ${RAPIDJSON_INCLUDE_DIRS})
target_link_libraries(curricullm_curriculum PUBLIC curricullm_kernel_codegen curricullm_core
  PRIVATE CURL::libcurl)
