// Helpers for tests that start other binaries: spawning one with its output in files, and
// reading a file whole. Needs POSIX and Linux's prctl only (tests/server_util.h adds gRPC on top).
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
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
// holds the test's own output, which ctest reads to its end. The child gets SIGKILL when the
// thread that started it ends (PR_SET_PDEATHSIG), so a test that crashes or is killed leaves
// no server running behind it; start children from the test's own thread, or from one that
// outlives them. The child's pid, or -1 when it cannot be started (the error is in errno).
inline pid_t spawnLogged(std::vector<std::string> args, const std::string& log,
                         const std::string& out = "") {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // A close-on-exec pipe tells the parent whether the exec happened: it reads EOF when it
  // did, and the child's errno when it did not.
  int report[2];
  if (pipe2(report, O_CLOEXEC) != 0) return -1;
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    close(report[0]);
    close(report[1]);
    return -1;
  }
  if (pid == 0) {
    // Async-signal-safe calls only until execve: the test process has other threads.
    auto fail = [&] {
      const int e = errno;
      (void)!write(report[1], &e, sizeof e);
      _exit(127);
    };
    const int err = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (err < 0 || dup2(err, 2) < 0) fail();
    const int o =
        out.empty() ? err : open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (o < 0 || dup2(o, 1) < 0) fail();
    if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) fail();
    if (getppid() != parent) _exit(127);  // the parent was gone before the line above
    execve(argv[0], argv.data(), environ);
    fail();
  }
  close(report[1]);
  int child_errno = 0;
  ssize_t n;
  do n = read(report[0], &child_errno, sizeof child_errno);
  while (n < 0 && errno == EINTR);
  close(report[0]);
  if (n > 0) {
    waitpid(pid, nullptr, 0);
    errno = child_errno;
    return -1;
  }
  return pid;
}

}  // namespace shape::test
