#include "svg_plot.h"

#include <algorithm>
#include <iomanip>
#include <sstream>

namespace shape {

std::string svgLinePlot(const SvgPlot& p, const std::vector<double>& xs,
                        const std::vector<double>& ys) {
  const int W = 480, H = 400, L = 60, T = 40, S = 300;  // plot square S x S at (L, T)
  const size_t n = std::min(xs.size(), ys.size());
  std::ostringstream s;
  s << std::fixed << std::setprecision(2);
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << W / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">" << p.title
    << "</text>\n";
  for (int i = 0; i <= 10; ++i) {
    const double x = L + S * i / 10.0, y = T + S - S * i / 10.0;
    s << "<line x1=\"" << x << "\" y1=\"" << T << "\" x2=\"" << x << "\" y2=\"" << T + S
      << "\" stroke=\"#ddd\"/>\n<line x1=\"" << L << "\" y1=\"" << y << "\" x2=\"" << L + S
      << "\" y2=\"" << y << "\" stroke=\"#ddd\"/>\n";
    if (i % 2 == 0)
      s << "<text x=\"" << x << "\" y=\"" << T + S + 16 << "\" text-anchor=\"middle\">"
        << std::setprecision(p.x_tick_digits) << p.x_max * i / 10.0 << std::setprecision(2)
        << "</text>\n<text x=\"" << L - 8 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">"
        << i / 10.0 << "</text>\n";
  }
  s << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << S << "\" height=\"" << S
    << "\" fill=\"none\" stroke=\"black\"/>\n"
    << "<text x=\"" << L + S / 2 << "\" y=\"" << T + S + 36 << "\" text-anchor=\"middle\">"
    << p.x_label << "</text>\n"
    << "<text x=\"18\" y=\"" << T + S / 2 << "\" text-anchor=\"middle\" transform=\"rotate(-90 18 "
    << T + S / 2 << ")\">" << p.y_label << "</text>\n<polyline fill=\"none\" stroke=\"#c0392b\" "
    << "stroke-width=\"2\" points=\"";
  for (size_t i = 0; i < n; ++i) s << L + S * xs[i] / p.x_max << "," << T + S - S * ys[i] << " ";
  s << "\"/>\n";
  if (p.dots)
    for (size_t i = 0; i < n; ++i)
      s << "<circle cx=\"" << L + S * xs[i] / p.x_max << "\" cy=\"" << T + S - S * ys[i]
        << "\" r=\"2.5\" fill=\"#c0392b\"/>\n";
  s << "</svg>\n";
  return s.str();
}

}  // namespace shape
