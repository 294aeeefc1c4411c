#include "correspondence_commands.h"

#include <CLI/CLI.hpp>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

namespace shape {
namespace {

nlohmann::json scoreJson(const MapScore& s) {
  return {{"within_0.05", s.within_005},
          {"within_0.1", s.within_010},
          {"within_0.25", s.within_025},
          {"mean_error", s.mean}};
}

}  // namespace

void addDenseMapFlags(CLI::App* c, DenseMapOptions& o) {
  c->add_option("--k", o.fmap.k, "Eigenfunctions of the initial functional map")
      ->default_val(o.fmap.k)
      ->check(CLI::Range(2, 300));
  c->add_option("--k-end", o.zoomout.k_end, "Eigenfunctions ZoomOut refines up to")
      ->default_val(o.zoomout.k_end)
      ->check(CLI::Range(2, 300));
  c->add_option("--zoomout-step", o.zoomout.step, "Eigenfunctions added per ZoomOut step")
      ->default_val(o.zoomout.step)
      ->check(CLI::Range(1, 100));
  c->add_option("--zoomout-samples", o.samples, "Farthest-point samples ZoomOut runs on")
      ->default_val(o.samples)
      ->check(CLI::Range(10, 1000000));
  c->add_flag("!--no-zoomout", o.zoomout.enabled, "The initial map's point map, unrefined");
  c->add_option("--orientation-weight", o.fmap.orientation_weight,
                "Weight of the orientation-preserving term (0 = off)")
      ->default_val(o.fmap.orientation_weight)
      ->check(CLI::Range(0.0, 1e6));
  c->add_option("--laplacian-weight", o.fmap.laplacian_weight, "Laplacian commutativity weight")
      ->default_val(o.fmap.laplacian_weight)
      ->check(CLI::Range(0.0, 1e6));
  c->add_option("--commutativity-weight", o.fmap.commutativity_weight,
                "Descriptor commutativity weight")
      ->default_val(o.fmap.commutativity_weight)
      ->check(CLI::Range(0.0, 1e6));
}

std::string errorCurveSvg(const std::vector<double>& curve, const std::string& title) {
  const int W = 480, H = 400, L = 60, T = 40, S = 300;  // plot square S x S at (L, T)
  const std::vector<double> t = errorCurveThresholds();
  const double x_max = 0.25;
  std::ostringstream s;
  s << std::fixed << std::setprecision(2);
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << W / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">" << title
    << "</text>\n";
  for (int i = 0; i <= 10; ++i) {
    const double x = L + S * i / 10.0, y = T + S - S * i / 10.0;
    s << "<line x1=\"" << x << "\" y1=\"" << T << "\" x2=\"" << x << "\" y2=\"" << T + S
      << "\" stroke=\"#ddd\"/>\n<line x1=\"" << L << "\" y1=\"" << y << "\" x2=\"" << L + S
      << "\" y2=\"" << y << "\" stroke=\"#ddd\"/>\n";
    if (i % 2 == 0)
      s << "<text x=\"" << x << "\" y=\"" << T + S + 16 << "\" text-anchor=\"middle\">"
        << std::setprecision(3) << x_max * i / 10.0 << std::setprecision(2) << "</text>\n<text x=\""
        << L - 8 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">" << i / 10.0 << "</text>\n";
  }
  s << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << S << "\" height=\"" << S
    << "\" fill=\"none\" stroke=\"black\"/>\n"
    << "<text x=\"" << L + S / 2 << "\" y=\"" << T + S + 36
    << "\" text-anchor=\"middle\">geodesic error / sqrt(area)</text>\n"
    << "<text x=\"18\" y=\"" << T + S / 2 << "\" text-anchor=\"middle\" transform=\"rotate(-90 18 "
    << T + S / 2 << ")\">share of vertices</text>\n<polyline fill=\"none\" stroke=\"#c0392b\" "
    << "stroke-width=\"2\" points=\"";
  for (size_t i = 0; i < curve.size() && i < t.size(); ++i)
    s << L + S * t[i] / x_max << "," << T + S - S * curve[i] << " ";
  s << "\"/>\n</svg>\n";
  return s.str();
}

int runCorrespondEval(const CorrespondEvalArgs& a, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    std::vector<CorrespondencePair> pairs;
    if (!a.pairs.empty()) pairs = readPairs(a.pairs);
    auto row = [&](const PairResult& r) {
      out << std::left << std::setw(26) << (r.source + ":" + r.target) << std::right << std::fixed
          << std::setprecision(3) << std::setw(7) << r.score.within_005 << std::setw(7)
          << r.score.within_010 << std::setw(7) << r.score.within_025 << std::setw(8)
          << std::setprecision(4) << r.score.mean << std::setw(6) << (r.flipped ? "flip" : "-")
          << std::setw(7) << std::setprecision(2) << r.orientation_agreement;
      if (r.segment_agreement >= 0)
        out << std::setw(7) << std::setprecision(3) << r.segment_agreement;
      out << std::setw(7) << std::setprecision(2) << r.seconds << " s\n";
      out.flush();
    };
    if (!a.json)
      out << std::left << std::setw(26) << "pair" << std::right << std::setw(7) << "0.05"
          << std::setw(7) << "0.1" << std::setw(7) << "0.25" << std::setw(8) << "mean"
          << std::setw(6) << "flip" << std::setw(7) << "orient"
          << (a.options.segments ? "   segs" : "") << std::setw(9) << "time\n";
    const CorrespondenceEvaluation ev =
        evaluateCorrespondence(a.dataset, pairs, a.options, [&](const PairResult& r) {
          if (!a.json) row(r);
        });
    double map_seconds = 0;
    for (const PairResult& r : ev.pairs) map_seconds += r.seconds;
    const double per_pair = ev.pairs.empty() ? 0 : map_seconds / ev.pairs.size();
    if (!a.plot_svg.empty()) {
      std::ofstream svg(a.plot_svg);
      svg << errorCurveSvg(ev.overall.curve,
                           "Correspondence error, " + std::to_string(ev.pairs.size()) + " pairs");
      if (!svg) throw Error(ErrorCode::kIo, "cannot write '" + a.plot_svg + "'");
    }
    if (a.json) {
      nlohmann::json j = {{"dataset", a.dataset},
                          {"pairs", nlohmann::json::array()},
                          {"overall", scoreJson(ev.overall)},
                          {"flip_share", ev.flip_share},
                          {"curve_thresholds", errorCurveThresholds()},
                          {"curve", ev.overall.curve},
                          {"shapes", ev.shapes},
                          {"spectrum_seconds", ev.spectrum_seconds},
                          {"map_seconds_per_pair", per_pair},
                          {"seconds", ev.seconds}};
      if (ev.mean_segment_agreement >= 0) j["segment_agreement"] = ev.mean_segment_agreement;
      for (const PairResult& r : ev.pairs) {
        nlohmann::json p = scoreJson(r.score);
        p["source"] = r.source;
        p["target"] = r.target;
        p["class"] = r.cls;
        p["flipped"] = r.flipped;
        p["flipped_landmark_share"] = r.flipped_share;
        p["orientation_agreement"] = r.orientation_agreement;
        p["seconds"] = r.seconds;
        p["stages"] = r.stages;
        if (r.segment_agreement >= 0) p["segment_agreement"] = r.segment_agreement;
        j["pairs"].push_back(p);
      }
      out << j.dump(2) << "\n";
      return 0;
    }
    out << std::left << std::setw(26) << "overall" << std::right << std::fixed
        << std::setprecision(3) << std::setw(7) << ev.overall.within_005 << std::setw(7)
        << ev.overall.within_010 << std::setw(7) << ev.overall.within_025 << std::setw(8)
        << std::setprecision(4) << ev.overall.mean << "\n";
    out << ev.pairs.size() << " pairs, symmetric flips " << std::setprecision(3) << ev.flip_share
        << " of pairs";
    if (ev.mean_segment_agreement >= 0) out << ", segment agreement " << ev.mean_segment_agreement;
    out << "; " << ev.shapes << " eigen-solves " << std::setprecision(1) << ev.spectrum_seconds
        << " s, dense map " << std::setprecision(2) << per_pair << " s per pair, total "
        << std::setprecision(1) << ev.seconds << " s\n";
    if (!a.plot_svg.empty()) out << "wrote " << a.plot_svg << "\n";
    return 0;
  });
}

ClientCommand addCorrespondEvalCommand(CLI::App& app) {
  auto a = std::make_shared<CorrespondEvalArgs>();
  CLI::App* c = app.add_subcommand(
      "correspond-eval", "Score dense maps against per-vertex ground truth over a data set");
  c->add_option("DATASET", a->dataset, "Data set folder (meshes/, labels.tsv, landmarks/)")
      ->required();
  c->add_option("--pairs", a->pairs,
                "Pairs file (source TAB target); default: every same-class pair of one "
                "vertex count");
  c->add_option("--scored", a->options.scored_vertices,
                "Random source vertices scored per class (plus the landmarks)")
      ->default_val(a->options.scored_vertices)
      ->check(CLI::Range(1, 1000000));
  c->add_option("--eigenpairs", a->options.eigenpairs, "Eigenpairs of each shape's basis")
      ->default_val(a->options.eigenpairs)
      ->check(CLI::Range(3, 1000));
  c->add_option("--seed", a->options.seed, "Seed of the scored vertices")
      ->default_val(a->options.seed);
  c->add_flag("!--full-maps,--scored-only", a->options.full_maps,
              "Map only the scored vertices (the same scores, less time)");
  c->add_flag("--segments", a->options.segments,
              "Also score segment labels carried by the map against the target's own");
  c->add_flag("--json", a->json, "Print one JSON object");
  c->add_option("--plot", a->plot_svg, "Write the error curve (0 to 0.25) as SVG");
  addDenseMapFlags(c, a->options.map);
  return {c, [a](Connection&) { return runCorrespondEval(*a, std::cout, std::cerr); }};
}

}  // namespace shape
