#include "tests/support/reward_check.h"

#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <regex>
#include <set>

#include "curriculum/prompts.h"
#include "kernels/codegen.h"

namespace curricullm::testing {

namespace {

std::string strip_comments(const std::string& src) {
  std::string out;
  for (size_t i = 0; i < src.size(); ++i) {
    if (src.compare(i, 2, "//") == 0) {
      while (i < src.size() && src[i] != '\n') ++i;
      out += '\n';
    } else if (src.compare(i, 2, "/*") == 0) {
      size_t e = src.find("*/", i + 2);
      i = e == std::string::npos ? src.size() : e + 1;
      out += ' ';
    } else {
      out += src[i];
    }
  }
  return out;
}

}  // namespace

std::string sandbox_violations(const std::string& source) {
  std::string code = strip_comments(source);
  std::vector<std::string> problems;
  static const std::regex banned(
      R"(\b(while|do|goto|asm|__asm__|static|extern|new|delete|std|template|typedef|using|union|class|auto|double|long|char|unsigned|volatile|register|thread_local)\b)");
  for (std::sregex_iterator it(code.begin(), code.end(), banned), end; it != end; ++it)
    problems.push_back("banned keyword '" + (*it)[1].str() + "'");
  if (code.find('#') != std::string::npos) problems.push_back("preprocessor directive");
  if (code.find("->") != std::string::npos) problems.push_back("pointer access '->'");
  // '&' only in "const State&" and "&&"; '*' never directly after a type name.
  std::string no_state_ref =
      std::regex_replace(code, std::regex(R"(const\s+State\s*&)"), "STATE_REF");
  std::string no_and = std::regex_replace(no_state_ref, std::regex("&&"), " ");
  if (no_and.find('&') != std::string::npos) problems.push_back("reference or address-of '&'");
  static const std::regex pointer_decl(R"(\b(float|int|bool|State)\s*\*)");
  if (std::regex_search(code, pointer_decl)) problems.push_back("pointer declaration");
  // Loops.
  static const std::regex any_for(R"(\bfor\s*\()");
  static const std::regex good_for(
      R"(\bfor\s*\(\s*int\s+([A-Za-z_]\w*)\s*=\s*(\d+)\s*;\s*([A-Za-z_]\w*)\s*<\s*(\d+)\s*;\s*\+\+\s*([A-Za-z_]\w*)\s*\))");
  size_t fors = 0, good = 0;
  for (std::sregex_iterator it(code.begin(), code.end(), any_for), end; it != end; ++it) ++fors;
  for (std::sregex_iterator it(code.begin(), code.end(), good_for), end; it != end; ++it) {
    const std::smatch& m = *it;
    if (m[1] == m[3] && m[1] == m[5] && std::stoi(m[4].str()) <= 64) ++good;
  }
  if (fors != good)
    problems.push_back("a for loop is not 'for (int i = <lit>; i < <lit <= 64>; ++i)'");
  // Top level: only function definitions (depth 0 text must end in a ')' before each '{').
  std::set<std::string> defined;
  static const std::regex fn_def(R"(^\s*float\s+([A-Za-z_]\w*)\s*\()");
  int depth = 0;
  std::string top;
  for (char c : code) {
    if (c == '{') {
      if (depth == 0) {
        std::smatch m;
        std::string head = top;
        if (std::regex_search(head, m, fn_def))
          defined.insert(m[1].str());
        else
          problems.push_back("top-level code that is not a float function: '" + head + "'");
        top.clear();
      }
      ++depth;
    } else if (c == '}') {
      --depth;
    } else if (depth == 0) {
      if (c == ';') {
        if (top.find_first_not_of(" \t\n") != std::string::npos)
          problems.push_back("global declaration: '" + top + "'");
        top.clear();
      } else {
        top += c;
      }
    }
  }
  if (!defined.count("reward_curriculum")) problems.push_back("no reward_curriculum definition");
  // Calls.
  std::set<std::string> allowed(defined.begin(), defined.end());
  for (const std::string& f : reward_api_functions()) allowed.insert(f);
  for (const char* k : {"for", "if", "return", "float", "int", "bool", "sizeof"}) allowed.insert(k);
  static const std::regex call(R"(\b([A-Za-z_]\w*)\s*\()");
  for (std::sregex_iterator it(code.begin(), code.end(), call), end; it != end; ++it)
    if (!allowed.count((*it)[1].str()))
      problems.push_back("call of a function outside the API: '" + (*it)[1].str() + "'");
  std::string out;
  for (const std::string& p : problems) out += p + "\n";
  return out;
}

std::string compile_snippets(const Schema& schema, const std::vector<std::string>& sources) {
  char dir_template[] = "/tmp/curricullm_reward_check_XXXXXX";
  std::string dir = ::mkdtemp(dir_template);
  {
    std::ofstream(dir + "/reward_api.h") << reward_api_header_text();
    std::ofstream tu(dir + "/snippets.cpp");
    tu << "#include \"reward_api.h\"\n" << state_struct_source(schema);
    for (size_t i = 0; i < sources.size(); ++i)
      tu << "namespace snippet_" << i << " {\n#line 1 \"snippet_" << i << "\"\n"
         << sources[i] << "\n}\n";
  }
  std::string cmd = std::string(CURRICULLM_CXX_COMPILER) +
                    " -std=c++20 -fsyntax-only -Wall -Werror=return-type -Werror=uninitialized "
                    "-Werror=unused-variable -x c++ " +
                    dir + "/snippets.cpp 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (size_t n = std::fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  int status = ::pclose(p);
  std::remove((dir + "/reward_api.h").c_str());
  std::remove((dir + "/snippets.cpp").c_str());
  ::rmdir(dir.c_str());
  if (status != 0 && out.empty()) out = "compiler exited with status " + std::to_string(status);
  return status == 0 ? std::string() : out;
}

}  // namespace curricullm::testing
