# Embeds curriculum/prompts/*.txt and prompts/<family>/*.txt into prompt_templates.cpp (one raw
# string literal per file).
# Run at configure time; the .txt files are configure dependencies, so editing one regenerates.
# A file in a family folder (prompts/gym/curriculum_system.txt) is named "gym/curriculum_system".
file(GLOB CLLM_PROMPT_FILES ${CMAKE_CURRENT_SOURCE_DIR}/prompts/*.txt
     ${CMAKE_CURRENT_SOURCE_DIR}/prompts/*/*.txt)
list(SORT CLLM_PROMPT_FILES)
set(entries "")
foreach(path ${CLLM_PROMPT_FILES})
  file(RELATIVE_PATH relative ${CMAKE_CURRENT_SOURCE_DIR}/prompts ${path})
  string(REGEX REPLACE "\\.txt$" "" stem ${relative})
  file(READ ${path} text)
  string(APPEND entries "      {\"${stem}\", R\"CLLM_PROMPT(${text})CLLM_PROMPT\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${path})
endforeach()
set(content "// Generated from curriculum/prompts/*.txt by CMake; do not edit.
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace curricullm {

namespace {
const std::map<std::string, std::string>& templates() {
  static const std::map<std::string, std::string> all = {
${entries}  };
  return all;
}
}  // namespace

const std::string& prompt_template(const std::string& name) {
  auto it = templates().find(name);
  if (it == templates().end()) throw std::out_of_range(\"no prompt template '\" + name + \"'\");
  return it->second;
}

std::vector<std::string> prompt_template_names() {
  std::vector<std::string> names;
  for (const auto& entry : templates()) names.push_back(entry.first);
  return names;
}

}  // namespace curricullm
")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/prompt_templates.cpp.new "${content}")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/prompt_templates.cpp.new
               ${CMAKE_CURRENT_BINARY_DIR}/prompt_templates.cpp COPYONLY)
