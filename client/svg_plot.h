// A small SVG line plot on [0, x_max] x [0, 1] with a grid, for the --plot options.
#pragma once

#include <string>
#include <vector>

namespace shape {

struct SvgPlot {
  std::string title, x_label, y_label;
  double x_max = 1;       // the x axis runs from 0 to x_max; y from 0 to 1
  int x_tick_digits = 2;  // decimals of the x tick labels
  bool dots = false;      // a dot at every point as well as the line
};

// The plot of the points (xs[i], ys[i]) joined in order.
std::string svgLinePlot(const SvgPlot& plot, const std::vector<double>& xs,
                        const std::vector<double>& ys);

}  // namespace shape
