// The `curricullm` binary: exit codes, messages and the --json contract of its verbs.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <string>

namespace {

struct CommandResult {
  int code;
  std::string out;
};

CommandResult run(const std::string& args) {
  std::string cmd = std::string(CURRICULLM_BINARY_DIR) + "/apps/curricullm " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  int status = pclose(p);
  return {WEXITSTATUS(status), out};
}

std::string last_line(const std::string& s) {
  size_t end = s.find_last_not_of('\n');
  size_t start = s.rfind('\n', end);
  return s.substr(start == std::string::npos ? 0 : start + 1,
                  end - (start == std::string::npos ? 0 : start + 1) + 1);
}

TEST(Cli, EnvsListsTheAntSchema) {
  CommandResult r = run("envs");
  EXPECT_EQ(r.code, 0);
  for (const char* v : {"command", "base_lin_vel", "base_ang_vel", "projected_gravity",
                        "base_height", "joint_pos", "joint_vel", "torques", "is_alive"})
    EXPECT_NE(r.out.find(v), std::string::npos) << v;
  CommandResult j = run("envs --json");
  EXPECT_EQ(j.code, 0);
  std::string line = last_line(j.out);
  EXPECT_EQ(line.rfind("{\"envs\": [{\"name\": \"ant\"", 0), 0u) << line;
  EXPECT_NE(line.find("{\"name\": \"torques\", \"width\": 8, \"unit\": \"N m\""),
            std::string::npos);
}

TEST(Cli, BenchEnvJsonHasEveryKey) {
  CommandResult r = run("bench env --env ant --num-envs 8 --steps 5 --threads 2 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  std::string line = last_line(r.out);
  for (const char* k :
       {"\"env\": \"ant\"", "\"num_envs\": 8", "\"threads\": 2", "\"env_steps_per_s\"",
        "\"physics_steps_per_s\"", "\"raw_physics_steps_per_s\"", "\"overhead\"", "\"scaling\"",
        "\"bytes_per_env\""})
    EXPECT_NE(line.find(k), std::string::npos) << k << " in " << line;
}

TEST(Cli, UsageErrorsExitTwoWithAMessage) {
  CommandResult unknown = run("bench env --env nope --num-envs 4 --steps 2");
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.out.find("unknown env 'nope' (known: ant"), std::string::npos) << unknown.out;
  CommandResult zero = run("bench env --env ant --num-envs 0 --steps 2");
  EXPECT_EQ(zero.code, 2);
  EXPECT_NE(zero.out.find("--num-envs"), std::string::npos) << zero.out;
  CommandResult bad_flag = run("envs --bogus");
  EXPECT_EQ(bad_flag.code, 2);
  EXPECT_NE(bad_flag.out.find("--bogus"), std::string::npos) << bad_flag.out;
}

}  // namespace
