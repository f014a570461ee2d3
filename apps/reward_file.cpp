#include "apps/reward_file.h"

#include "apps/input_files.h"

namespace curricullm {

std::string read_reward_file(const std::string& flag, const std::string& path) {
  return read_input_file(flag, path, kMaxRewardSourceBytes);
}

std::string with_file_name(const std::string& diagnostics, const std::string& path) {
  const std::string name = "reward.cpp:";
  std::string out;
  size_t start = 0;
  while (start < diagnostics.size()) {
    size_t end = diagnostics.find('\n', start);
    if (end == std::string::npos) end = diagnostics.size();
    std::string line = diagnostics.substr(start, end - start);
    if (line.rfind(name, 0) == 0) line = path + ":" + line.substr(name.size());
    out += line + "\n";
    start = end + 1;
  }
  return out;
}

}  // namespace curricullm
