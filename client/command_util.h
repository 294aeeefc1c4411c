// What every client command shares: its registration on the command line, the error line
// and exit code of a failed command, and the progress bar of a long one.
#pragma once

#include <functional>
#include <ostream>
#include <string>

#include "util/error.h"

namespace CLI {
class App;
}

namespace shape {

class Connection;

// A subcommand with its flags, added to the command line by its add*Command function; once
// the flags are parsed, `run` executes it with the connection to the server (commands that
// compute locally never touch it) and returns the exit code.
struct ClientCommand {
  CLI::App* app = nullptr;
  std::function<int(Connection& server)> run;
};

// Runs a command body returning its exit code; a shape::Error becomes
// "error (<code>): <message>" on err and exit code 1.
template <class Body>
int guardCommand(std::ostream& err, Body&& body) {
  try {
    return body();
  } catch (const Error& e) {
    err << "error (" << errorCodeName(e.code()) << "): " << e.what() << "\n";
    return 1;
  }
}

// "\r<stage> [#####     ] done/total" on stderr, a newline once done == total. Drawn only
// when `wanted` and stderr is a terminal.
class ProgressBar {
 public:
  ProgressBar(bool wanted, std::string stage = "", int total = 0);
  void step(int done) { show(stage_, done, total_); }
  void show(const std::string& stage, int done, int total) const;
  bool enabled() const { return enabled_; }

 private:
  bool enabled_;
  std::string stage_;
  int total_;
};

}  // namespace shape
