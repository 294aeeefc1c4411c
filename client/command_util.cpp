#include "command_util.h"

#include <unistd.h>

#include <cstdio>

namespace shape {

ProgressBar::ProgressBar(bool wanted, std::string stage, int total)
    : enabled_(wanted && isatty(STDERR_FILENO)), stage_(std::move(stage)), total_(total) {}

void ProgressBar::show(const std::string& stage, int done, int total) const {
  if (!enabled_) return;
  const int width = 30, filled = total ? width * done / total : width;
  std::fprintf(stderr, "\r%-12s [%s%s] %d/%d", stage.c_str(), std::string(filled, '#').c_str(),
               std::string(width - filled, ' ').c_str(), done, total);
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace shape
