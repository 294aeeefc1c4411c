#include "evaluate_command.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "command_util.h"
#include "evaluate_server.h"
#include "retrieval/features.h"
#include "svg_plot.h"
#include "util/error.h"

namespace shape {
namespace {

nlohmann::json scoresJson(const Scores& s) {
  return {{"NN", s.nn}, {"FT", s.ft}, {"ST", s.st}, {"E", s.e}, {"DCG", s.dcg}};
}

void printRow(std::ostream& out, const std::string& name, const Scores& s) {
  out << std::left << std::setw(16) << name << std::right << std::fixed << std::setprecision(4)
      << std::setw(8) << s.nn << std::setw(8) << s.ft << std::setw(8) << s.st << std::setw(8) << s.e
      << std::setw(8) << s.dcg << "\n";
}

// The N×N dissimilarity matrix that was scored, one row per line in the data set's order
// (SHREC's submission format), and the file names in that order in FILE.names.
void writeMatrix(const std::string& path, const Dataset& ds, const Eigen::MatrixXd& D) {
  std::ofstream m(path);
  m << std::setprecision(17);
  for (int i = 0; i < D.rows(); ++i) {
    for (int j = 0; j < D.cols(); ++j) m << (j ? " " : "") << D(i, j);
    m << "\n";
  }
  std::ofstream names(path + ".names");
  for (const auto& item : ds.items) names << item.name << "\n";
  if (!m || !names) throw Error(ErrorCode::kIo, "cannot write '" + path + "' and its .names");
}

}  // namespace

std::string precisionRecallSvg(const RetrievalReport& report, const std::string& title) {
  SvgPlot plot;
  plot.title = title;
  plot.x_label = "recall";
  plot.y_label = "precision";
  plot.dots = true;
  return svgLinePlot(plot, report.recall, report.precision);
}

void printEvaluation(const EvaluationView& v, bool json, const std::string& plot_svg,
                     std::ostream& out) {
  if (!plot_svg.empty()) {
    std::ofstream svg(plot_svg);
    svg << precisionRecallSvg(v.report, "Precision-recall, " + std::to_string(v.shapes) +
                                            " shapes, DCG " + std::to_string(v.report.overall.dcg));
    if (!svg) throw Error(ErrorCode::kIo, "cannot write '" + plot_svg + "'");
  }
  if (json) {
    nlohmann::json j = scoresJson(v.report.overall);
    j["shapes"] = v.shapes;
    j["classes"] = v.classes;
    j["options"] = v.options;
    for (const auto& [k, x] : v.numbers) j[k] = x;
    for (const auto& [cls, s] : v.report.per_class) j["per_class"][cls] = scoresJson(s);
    j["precision_recall"] = {{"recall", v.report.recall}, {"precision", v.report.precision}};
    j["seconds"] = v.seconds;
    out << j.dump(2) << "\n";
    return;
  }
  out << v.title << "\n" << v.options << "\n\n";
  out << std::left << std::setw(16) << "class" << std::right << std::setw(8) << "NN" << std::setw(8)
      << "FT" << std::setw(8) << "ST" << std::setw(8) << "E" << std::setw(8) << "DCG"
      << "\n";
  for (const auto& [cls, s] : v.report.per_class) printRow(out, cls, s);
  out << std::string(56, '-') << "\n";
  printRow(out, "overall", v.report.overall);
  out << "\nseconds:";
  for (const auto& [stage, s] : v.seconds) out << " " << stage << " " << std::setprecision(3) << s;
  out << v.footer << "\n";
}

int runEvaluate(const EvaluateArgs& args, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    const Dataset ds = readDataset(args.dataset, args.labels);
    const SpectrumCache cache(args.no_cache            ? ""
                              : args.cache_dir.empty() ? SpectrumCache::defaultDir()
                                                       : args.cache_dir);
    const ProgressBar bar(args.progress);
    ProgressFn progress;
    if (bar.enabled())
      progress = [&](const std::string& stage, int done, int total) {
        bar.show(stage, done, total);
      };
    const EvaluationResult r = evaluateDataset(ds, args.options, cache, progress);
    EvaluationView view;
    view.title = ds.root + ": " + std::to_string(r.shapes) + " shapes, " +
                 std::to_string(ds.classes.size()) + " classes (" + ds.label_source + ")";
    view.options = describeAllOptions(args.options);
    view.shapes = r.shapes;
    view.classes = static_cast<int>(ds.classes.size());
    view.report = r.report;
    view.seconds = r.seconds;
    view.numbers = {{"cache_hits", r.cache_hits},
                    {"vocabulary_size", r.vocabulary.options.size},
                    {"vocabulary_s", r.vocabulary.s},
                    {"vocabulary_samples", r.vocabulary.samples}};
    for (size_t c = 0; c < r.vocabulary.channels.size(); ++c)  // fused: each channel's weight
      view.numbers.emplace_back("channel_weight_" + std::to_string(c),
                                r.vocabulary.channels[c].weight);
    if (args.options.pyramid.spectrum > 0)
      view.numbers.emplace_back("spectrum_weight", r.vocabulary.spectrum_weight);
    if (args.options.pyramid.geodesic > 0)
      view.numbers.emplace_back("geodesic_weight", r.vocabulary.geodesic_weight);
    view.footer =
        " (cache hits " + std::to_string(r.cache_hits) + "/" + std::to_string(r.shapes) + ")";
    if (!args.matrix.empty()) writeMatrix(args.matrix, ds, r.distances);
    printEvaluation(view, args.json, args.plot_svg, out);
    return 0;
  });
}

ClientCommand addEvaluateCommand(CLI::App& app) {
  struct Args {
    EvaluateArgs evaluate;
    std::string descriptor = descriptorChannelsName(RetrievalOptions()), coding, combine, distance,
                scales = "paper";
    bool local = false, raw = false;
    int geodesic_faces = 1000;
  };
  auto a = std::make_shared<Args>();
  EvaluateArgs& ev = a->evaluate;
  RetrievalOptions& o = ev.options;
  CLI::App* c = app.add_subcommand(
      "evaluate", "SHREC-style retrieval evaluation of a labelled data set (NN, FT, ST, E, DCG)");
  c->add_option("DATASET", ev.dataset,
                "Folder of meshes with labels.tsv or a .cla file (meshes/ subfolder ok)")
      ->required();
  CLI::Option* local =
      c->add_flag("--local", a->local, "Compute everything in this process (else use --server)");
  c->add_option("--labels", ev.labels, "Label file (labels.tsv or .cla) to use");
  c->add_option("--descriptor", a->descriptor,
                "Point signature: sgws, hks, wks, sihks or fsg, or several joined by + "
                "(late fusion: one vocabulary each, histograms side by side)")
      ->default_val(a->descriptor);
  c->add_option("--local-scale", o.local_scale,
                "Local scaling: read each histogram distance in units of the two shapes' "
                "distances to their N-th nearest (0 = off; through --server the server's "
                "--local-scale applies)")
      ->default_val(o.local_scale)
      ->check(CLI::Range(0, 1000));
  c->add_option("--expand", o.query_expansion,
                "Query expansion: also average the distances of each query's N nearest "
                "(0 = plain distances; through --server the server's --expand applies)")
      ->default_val(o.query_expansion)
      ->check(CLI::Range(0, 20));
  c->add_option("--diffuse", o.diffusion.neighbours,
                "Diffusion re-ranking over each query's nearest shapes, N neighbours per node "
                "(0 = off; through --server the server's --diffuse applies)")
      ->default_val(o.diffusion.neighbours)
      ->check(CLI::Range(0, 100));
  c->add_option("--diffuse-alpha", o.diffusion.alpha,
                "Diffusion's alpha (0.01 to 0.99): how far the ranking spreads along the graph "
                "(through --server the server's --diffuse-alpha applies)")
      ->default_val(o.diffusion.alpha)
      ->check(CLI::Range(0.01, 0.99));
  c->add_option("--diffuse-pool", o.diffusion.pool, "Nearest shapes that form each query's graph")
      ->default_val(o.diffusion.pool)
      ->check(CLI::Range(2, 5000));
  c->add_option("--R", o.descriptor.sgws.resolution, "SGWS resolution R")
      ->default_val(o.descriptor.sgws.resolution)
      ->check(CLI::Range(1, 12));
  c->add_option("--scales", a->scales, "SGWS scale variant: paper or authors")
      ->default_val("paper")
      ->check(CLI::IsMember({"paper", "authors"}));
  c->add_flag("--dedup", o.descriptor.sgws.drop_duplicates, "Drop SGWS's duplicate columns");
  c->add_option("--levels", o.pyramid.levels, "ISPM levels 0..L (0 = no partitions)")
      ->default_val(o.pyramid.levels)
      ->check(CLI::Range(0, 7));
  c->add_option("--spectrum", o.pyramid.spectrum,
                "Spectrum channel: up to N Laplace-Beltrami eigenvalues compared beside the "
                "histograms (shape-DNA; 0 = none, SPEC's method)")
      ->default_val(o.pyramid.spectrum)
      ->check(CLI::Range(0, 1000));
  c->add_option("--geodesic", o.pyramid.geodesic,
                "Geodesic channel: the N largest eigenvalues of the geodesic distance kernel "
                "compared beside the histograms (0 = none; at most 100)")
      ->default_val(o.pyramid.geodesic)
      ->check(CLI::Range(0, kGeodesicTerms));
  c->add_option("--geodesic-faces", a->geodesic_faces,
                "Geodesic channel's mesh: a copy of each mesh simplified to at most F faces")
      ->default_val(a->geodesic_faces)
      ->check(CLI::Range(4, 100000));
  c->add_option("--global-weight", o.pyramid.global_weight,
                "Weight of each global channel (spectrum, geodesic) as a fraction of one "
                "descriptor channel's mean distance")
      ->default_val(o.pyramid.global_weight)
      ->check(CLI::Range(0.0, 100.0));
  c->add_option("--combine", a->combine, "Level combination: single, sum, spm")
      ->default_val(combineName(o.pyramid.combine))
      ->check(CLI::IsMember({"single", "sum", "spm"}));
  c->add_option("--vocab", o.vocabulary.size, "Vocabulary size")
      ->default_val(o.vocabulary.size)
      ->check(CLI::Range(2, 4096));
  c->add_option("--coding", a->coding, "Coding: hard, soft, uncertainty")
      ->default_val(codingName(o.coding))
      ->check(CLI::IsMember({"hard", "soft", "uncertainty"}));
  c->add_option("--distance", a->distance, "Histogram distance: l1, l2, chi2")
      ->default_val(histogramDistanceName(o.pyramid.distance))
      ->check(CLI::IsMember({"l1", "l2", "chi2"}));
  c->add_option("--k", o.eigen.k, "Eigenpairs per shape")
      ->default_val(o.eigen.k)
      ->check(CLI::Range(2, 100000));
  c->add_option("--k-fraction", o.k_fraction,
                "Cap k at this fraction of each mesh's vertex count (0 = no cap)")
      ->default_val(o.k_fraction)
      ->check(CLI::Range(0.0, 1.0));
  c->add_option("--edges-per-wavelength", o.edges_per_wavelength,
                "Also keep only the eigenpairs each mesh resolves: wavelength 2pi/sqrt(lambda) "
                "of at least S mean edge lengths (0 = off)")
      ->default_val(o.edges_per_wavelength)
      ->check(CLI::Range(0.0, 100.0));
  c->add_option("--faces", o.prepare.target_faces,
                "Simplify every mesh to at most N faces first (0 = keep)")
      ->default_val(0)
      ->check(CLI::NonNegativeNumber);
  c->add_option("--seed", o.vocabulary.seed, "k-means seed")->default_val(o.vocabulary.seed);
  c->add_flag("--raw-descriptors", a->raw,
              "Do not L2-normalize descriptors before coding (SPEC says normalize)");
  c->add_flag("--area-weighted", o.area_weighted, "Weight each vertex's code by its area");
  c->add_option("--cache", ev.cache_dir,
                "Spectrum cache folder (default $XDG_CACHE_HOME/shape-retrieval)");
  c->add_flag("--no-cache", ev.no_cache, "Neither read nor write the spectrum cache");
  c->add_flag("--json", ev.json, "Print one JSON object instead of the table");
  c->add_option("--plot", ev.plot_svg, "Write the precision-recall curve as SVG");
  c->add_option("--matrix", ev.matrix,
                "With --local: write the N x N dissimilarity matrix that was scored (one row "
                "per line, SHREC's format) and the shape names in its order to FILE.names")
      ->needs(local);
  return {c, [a](Connection& server) {
            EvaluateArgs& ev = a->evaluate;
            setDescriptorChannels(ev.options, a->descriptor);
            ev.options.descriptor.sgws.scales =
                a->scales == "authors" ? SgwsScales::kAuthors : SgwsScales::kPaper;
            ev.options.coding = parseCoding(a->coding);
            ev.options.vocabulary.normalize_rows = !a->raw;
            ev.options.pyramid.combine = parseCombine(a->combine);
            ev.options.pyramid.distance = parseHistogramDistance(a->distance);
            ev.options.geodesic_faces = ev.options.pyramid.geodesic > 0 ? a->geodesic_faces : 0;
            if (!a->local) return runEvaluateServer(server, ev, std::cout, std::cerr);
            return runEvaluate(ev, std::cout, std::cerr);
          }};
}

}  // namespace shape
