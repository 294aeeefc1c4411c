// `shape-client correspond-eval`: dense maps scored against per-vertex ground truth over a
// data set, and the flags of the dense map that `correspond --dense` shares.
#pragma once

#include <iosfwd>
#include <string>

#include "command_util.h"
#include "correspondence/evaluate_correspondence.h"

namespace CLI {
class App;
}

namespace shape {

// --k, --k-end, --zoomout-samples, --no-zoomout, --no-orientation and the term weights.
void addDenseMapFlags(CLI::App* command, DenseMapOptions& options);

struct CorrespondEvalArgs {
  std::string dataset;
  std::string pairs;  // pairs file; "" = every same-class pair of one vertex count
  CorrespondenceEvalOptions options;
  bool json = false;
  std::string plot_svg;
};

// The per-pair and overall table (or one JSON object) on out, the error curve as SVG when
// plot_svg is given; exit 0, or 1 with the error on err.
int runCorrespondEval(const CorrespondEvalArgs& args, std::ostream& out, std::ostream& err);

// The error curve (share of vertices against error 0..0.25) as an SVG document.
std::string errorCurveSvg(const std::vector<double>& curve, const std::string& title);

ClientCommand addCorrespondEvalCommand(CLI::App& app);

}  // namespace shape
