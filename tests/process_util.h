// Helpers for tests that start other binaries: spawning one with its output in files, and
// reading a file whole. Needs nothing beyond POSIX (tests/server_util.h adds gRPC on top).
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/types.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern char** environ;

namespace shape::test {

inline std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Starts args[0] with the arguments `args`, its stderr appended to `log` and its stdout
// written to `out` (truncated first) when given, else appended to `log` too: the child never
// holds the test's own output, which ctest reads to its end (a child left running by a test
// that crashed would otherwise keep ctest waiting). The child's pid, or -1 when it cannot be
// started.
inline pid_t spawnLogged(std::vector<std::string> args, const std::string& log,
                         const std::string& out = "") {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 2, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (!out.empty())
    posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  else
    posix_spawn_file_actions_adddup2(&actions, 2, 1);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0].c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

}  // namespace shape::test
