// shape-client: thin main. Parses flags and calls the command functions.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <fstream>
#include <iostream>

#include "describe_command.h"
#include "evaluate_command.h"
#include "fsg_commands.h"
#include "server_commands.h"
#include "util/error.h"

int main(int argc, char** argv) {
  CLI::App app{"shape-client: non-rigid 3D shape retrieval (spectral graph wavelet signatures)"};
  app.require_subcommand(1);
  app.fallthrough();

  // Connection to shape-server (every command but describe and evaluate --local).
  shape::ConnectionArgs conn;
  std::string token_file;
  if (const char* env = std::getenv("SHAPE_SERVER")) conn.server = env;
  if (const char* env = std::getenv("SHAPE_TOKEN")) conn.token = env;
  app.add_option("--server", conn.server, "shape-server address host:port (env SHAPE_SERVER)")
      ->default_val(conn.server);
  app.add_option("--token", conn.token,
                 "The server's token, sent with every call (env SHAPE_TOKEN)");
  app.add_option("--token-file", token_file, "File holding the token");
  app.add_option("--tls-ca", conn.tls_ca, "PEM root certificates: connect with TLS");
  app.add_option("--timeout", conn.timeout, "Deadline of each call in seconds (train: 20x)")
      ->default_val(conn.timeout)->check(CLI::Range(0.001, 86400.0));

  shape::DescribeArgs d;
  std::string descriptor = "sgws", mass = "barycentric", scales = "paper";
  auto* describe = app.add_subcommand(
      "describe", "Read a mesh and print its repairs, Laplace-Beltrami spectrum and timings");
  describe->add_option("MESH", d.mesh_path, "Mesh file (.off, .obj, .ply, .stl)")->required();
  describe->add_option("--k", d.eigen.k, "Number of eigenpairs (capped at #V - 1)")
      ->default_val(150)->check(CLI::Range(1, 100000));
  describe->add_option("--descriptor", descriptor, "Point signature: sgws, hks, wks, sihks")
      ->default_val("sgws")->check(CLI::IsMember({"sgws", "hks", "wks", "sihks"}));
  describe->add_option("--R", d.descriptor.sgws.resolution, "SGWS resolution R")
      ->default_val(2)->check(CLI::Range(1, 12));
  describe->add_option("--scales", scales, "SGWS scale variant: paper or authors")
      ->default_val("paper")->check(CLI::IsMember({"paper", "authors"}));
  describe->add_option("--mass", mass, "Lumped mass: barycentric or voronoi")
      ->default_val("barycentric")->check(CLI::IsMember({"barycentric", "voronoi"}));
  describe->add_option("--faces", d.prepare.target_faces,
                       "Decimate to at most this many faces first (0 = keep)")
      ->default_val(0)->check(CLI::NonNegativeNumber);
  describe->add_option("--out", d.out_csv, "Write the #V x d descriptor matrix as CSV");
  describe->add_flag("--json", d.json, "Print one JSON object instead of the report");

  shape::EvaluateArgs ev;
  std::string ev_descriptor = shape::descriptorChannelsName(shape::RetrievalOptions()), ev_coding, ev_combine, ev_distance, ev_scales = "paper";
  bool local = false;
  auto* evaluate = app.add_subcommand(
      "evaluate", "SHREC-style retrieval evaluation of a labelled data set (NN, FT, ST, E, DCG)");
  evaluate->add_option("DATASET", ev.dataset,
                       "Folder of meshes with labels.tsv or a .cla file (meshes/ subfolder ok)")
      ->required();
  evaluate->add_flag("--local", local, "Compute everything in this process (else use --server)");
  evaluate->add_option("--labels", ev.labels, "Label file (labels.tsv or .cla) to use");
  evaluate->add_option("--descriptor", ev_descriptor,
                       "Point signature: sgws, hks, wks, sihks or fsg, or several joined by + "
                       "(late fusion: one vocabulary each, histograms side by side)")
      ->default_val(ev_descriptor);
  evaluate->add_option("--expand", ev.options.query_expansion,
                       "Query expansion: also average the distances of each query's N nearest "
                       "(0 = plain distances; through --server the server's --expand applies)")
      ->default_val(ev.options.query_expansion)->check(CLI::Range(0, 20));
  evaluate->add_option("--R", ev.options.descriptor.sgws.resolution, "SGWS resolution R")
      ->default_val(ev.options.descriptor.sgws.resolution)->check(CLI::Range(1, 12));
  evaluate->add_option("--scales", ev_scales, "SGWS scale variant: paper or authors")
      ->default_val("paper")->check(CLI::IsMember({"paper", "authors"}));
  evaluate->add_flag("--dedup", ev.options.descriptor.sgws.drop_duplicates,
                     "Drop SGWS's duplicate columns");
  evaluate->add_option("--levels", ev.options.pyramid.levels, "ISPM levels 0..L (0 = no partitions)")
      ->default_val(ev.options.pyramid.levels)->check(CLI::Range(0, 7));
  evaluate->add_option("--combine", ev_combine, "Level combination: single, sum, spm")
      ->default_val(shape::combineName(ev.options.pyramid.combine))
      ->check(CLI::IsMember({"single", "sum", "spm"}));
  evaluate->add_option("--vocab", ev.options.vocabulary.size, "Vocabulary size")
      ->default_val(ev.options.vocabulary.size)->check(CLI::Range(2, 4096));
  evaluate->add_option("--coding", ev_coding, "Coding: hard, soft, uncertainty")
      ->default_val(shape::codingName(ev.options.coding))
      ->check(CLI::IsMember({"hard", "soft", "uncertainty"}));
  evaluate->add_option("--distance", ev_distance, "Histogram distance: l1, l2, chi2")
      ->default_val(shape::histogramDistanceName(ev.options.pyramid.distance))
      ->check(CLI::IsMember({"l1", "l2", "chi2"}));
  evaluate->add_option("--k", ev.options.eigen.k, "Eigenpairs per shape")
      ->default_val(ev.options.eigen.k)->check(CLI::Range(2, 100000));
  evaluate->add_option("--k-fraction", ev.options.k_fraction,
                       "Cap k at this fraction of each mesh's vertex count (0 = no cap)")
      ->default_val(ev.options.k_fraction)->check(CLI::Range(0.0, 1.0));
  evaluate->add_option("--faces", ev.options.prepare.target_faces,
                       "Simplify every mesh to at most N faces first (0 = keep)")
      ->default_val(0)->check(CLI::NonNegativeNumber);
  evaluate->add_option("--seed", ev.options.vocabulary.seed, "k-means seed")
      ->default_val(ev.options.vocabulary.seed);
  bool raw = false;
  evaluate->add_flag("--raw-descriptors", raw,
                     "Do not L2-normalize descriptors before coding (SPEC says normalize)");
  evaluate->add_flag("--area-weighted", ev.options.area_weighted,
                     "Weight each vertex's code by its area");
  evaluate->add_option("--cache", ev.cache_dir,
                       "Spectrum cache folder (default $XDG_CACHE_HOME/shape-retrieval)");
  evaluate->add_flag("--no-cache", ev.no_cache, "Neither read nor write the spectrum cache");
  evaluate->add_flag("--json", ev.json, "Print one JSON object instead of the table");
  evaluate->add_option("--plot", ev.plot_svg, "Write the precision-recall curve as SVG");

  shape::IngestArgs ing;
  auto* ingest = app.add_subcommand("ingest", "Store meshes (files or folders) in the server");
  ingest->add_option("PATH", ing.paths, "Mesh files or folders (searched recursively)")->required();
  ingest->add_option("--labels", ing.labels,
                     "labels.tsv or .cla giving class labels (default: a folder's own)");
  ingest->add_option("--jobs", ing.jobs, "Parallel uploads")->default_val(ing.jobs)
      ->check(CLI::Range(1, 64));
  ingest->add_flag("--json", ing.json, "Print one JSON object");

  shape::QueryArgs q;
  auto* query = app.add_subcommand("query", "Rank stored shapes against a mesh or a stored id");
  query->add_option("MESH", q.mesh, "Mesh file to query with (not stored)");
  query->add_option("--id", q.id, "Query with a stored shape instead");
  query->add_option("-k,--top", q.top_k, "Number of matches")->default_val(q.top_k)
      ->check(CLI::Range(1, 10000));
  query->add_flag("--exact", q.exact, "Rank every stored shape (skip the index)");
  query->add_flag("--json", q.json, "Print one JSON object");

  int64_t get_id = 0;
  std::string get_mesh;
  bool get_json = false;
  auto* get = app.add_subcommand("get", "Show one stored shape");
  get->add_option("ID", get_id, "Shape id")->required();
  get->add_option("--mesh-out", get_mesh, "Write the stored mesh file here");
  get->add_flag("--json", get_json, "Print one JSON object");

  int64_t list_after = 0;
  int list_limit = 100;
  std::string list_label;
  bool list_json = false;
  auto* list = app.add_subcommand("list", "List stored shapes by id");
  list->add_option("--after", list_after, "Start after this id")->default_val(0);
  list->add_option("--limit", list_limit, "Most shapes to show")->default_val(list_limit)
      ->check(CLI::Range(1, 100000000));
  list->add_option("--label", list_label, "Only shapes with this label");
  list->add_flag("--json", list_json, "Print one JSON object");

  std::vector<int64_t> delete_ids;
  auto* del = app.add_subcommand("delete", "Remove stored shapes");
  del->add_option("ID", delete_ids, "Shape ids")->required();

  shape::TrainArgs tr;
  auto* train = app.add_subcommand(
      "train", "Train a new vocabulary on the stored shapes and make it active");
  train->add_option("--vocab", tr.vocabulary_size, "Vocabulary size (default: server's)");
  train->add_option("--coding", tr.coding, "hard, soft, uncertainty")
      ->check(CLI::IsMember({"hard", "soft", "uncertainty"}));
  int train_levels = 0;
  auto* train_levels_flag =
      train->add_option("--levels", train_levels, "ISPM levels 0..7 (0 = no partitions; default: server's)")
          ->check(CLI::Range(0, 7));
  train->add_option("--combine", tr.combine, "single, sum, spm")
      ->check(CLI::IsMember({"single", "sum", "spm"}));
  train->add_option("--distance", tr.distance, "l1, l2, chi2")
      ->check(CLI::IsMember({"l1", "l2", "chi2"}));
  train->add_option("--seed", tr.seed, "k-means seed");
  train->add_option("--restarts", tr.restarts, "k-means restarts")->check(CLI::Range(1, 100));
  train->add_option("--activate", tr.activate_id, "Make this stored vocabulary active instead");
  train->add_flag("--json", tr.json, "Print one JSON object");

  bool stats_json = false;
  auto* stats = app.add_subcommand("stats", "What the server stores");
  stats->add_flag("--json", stats_json, "Print one JSON object");

  // The feature structural graph descriptor's uses (in-process).
  shape::FsgArgs fsg;
  auto add_fsg = [&](CLI::App* c) {
    c->add_option("--scales", fsg.fsg.scales,
                  "Neighbourhood radii as fractions of the largest biharmonic distance")
        ->delimiter(',')->default_str("0.05,0.25")->check(CLI::Range(1e-6, 1.0));
    c->add_option("--samples", fsg.fsg.samples, "Poisson-disk samples per neighbourhood")
        ->default_val(fsg.fsg.samples)->check(CLI::Range(1, 1000));
    c->add_option("--eigenpairs", fsg.eigenpairs, "Eigenpairs of the basis")
        ->default_val(fsg.eigenpairs)->check(CLI::Range(3, 100000));
    c->add_flag("--json", fsg.json, "Print one JSON object");
  };
  std::string reg_mesh;
  int reg_vertex = 0, reg_top = 10;
  auto* reg = app.add_subcommand(
      "register", "Descriptor distance of every vertex to one vertex, per scale (FSG)");
  int64_t reg_id = 0, seg_id = 0;
  std::vector<int64_t> cor_ids;
  reg->add_option("MESH", reg_mesh, "Mesh file (or --id for a stored shape)");
  reg->add_option("--id", reg_id, "A shape stored in the server (--server) instead of a file");
  reg->add_option("--vertex", reg_vertex, "The chosen vertex (index in the file)")->required();
  reg->add_option("--top", reg_top, "Most similar vertices listed per scale")->default_val(reg_top);
  reg->add_option("--out", fsg.out, "Write FILE.ply coloured blue (near) to red (far); "
                                    "FILE.<scale>.ply with several scales");
  add_fsg(reg);
  std::string cor_a, cor_b;
  int cor_points = 50;
  auto* cor = app.add_subcommand("correspond", "Sparse correspondence from A to B (FSG)");
  cor->add_option("A", cor_a, "First mesh");
  cor->add_option("B", cor_b, "Second mesh");
  cor->add_option("--ids", cor_ids, "Two shapes stored in the server instead of files")
      ->expected(2);
  cor->add_option("--points", cor_points, "Farthest-point samples of A to match")
      ->default_val(cor_points)->check(CLI::Range(1, 100000));
  cor->add_option("--out", fsg.out, "Write PREFIX.a.ply and PREFIX.b.ply with matching colours");
  add_fsg(cor);
  std::string seg_mesh;
  shape::SegmentOptions seg_opts;
  auto* seg = app.add_subcommand("segment", "k-means segmentation on FSG + coordinates");
  seg->add_option("MESH", seg_mesh, "Mesh file (or --id for a stored shape)");
  seg->add_option("--id", seg_id, "A shape stored in the server (--server) instead of a file");
  seg->add_option("--k", seg_opts.k, "Segments")->default_val(seg_opts.k)->check(CLI::Range(1, 1000));
  seg->add_option("--coordinate-weight", seg_opts.coordinate_weight,
                  "Weight of the (unit-area) coordinates")->default_val(seg_opts.coordinate_weight);
  seg->add_option("--seed", seg_opts.seed, "k-means seed")->default_val(seg_opts.seed);
  seg->add_option("--out", fsg.out, "Write a PLY coloured by segment");
  add_fsg(seg);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (!token_file.empty()) {
    std::ifstream f(token_file);
    if (!f) {
      std::cerr << "error: cannot read the token file '" << token_file << "'\n";
      return 2;
    }
    std::getline(f, conn.token);
    while (!conn.token.empty() && (conn.token.back() == '\r' || conn.token.back() == ' '))
      conn.token.pop_back();
  }
  try {
    if (describe->parsed()) {
      d.descriptor.type = shape::parseDescriptorType(descriptor);
      d.eigen.mass = mass == "voronoi" ? shape::MassType::kMixedVoronoi
                                       : shape::MassType::kBarycentric;
      d.descriptor.sgws.scales =
          scales == "authors" ? shape::SgwsScales::kAuthors : shape::SgwsScales::kPaper;
      return shape::runDescribe(d, std::cout, std::cerr);
    }
    if (evaluate->parsed()) {
      shape::setDescriptorChannels(ev.options, ev_descriptor);
      ev.options.descriptor.sgws.scales =
          ev_scales == "authors" ? shape::SgwsScales::kAuthors : shape::SgwsScales::kPaper;
      ev.options.coding = shape::parseCoding(ev_coding);
      ev.options.vocabulary.normalize_rows = !raw;
      ev.options.pyramid.combine = shape::parseCombine(ev_combine);
      ev.options.pyramid.distance = shape::parseHistogramDistance(ev_distance);
      if (!local) return shape::runEvaluateServer(conn, ev, std::cout, std::cerr);
      return shape::runEvaluate(ev, std::cout, std::cerr);
    }
    if (ingest->parsed()) return shape::runIngest(conn, ing, std::cout, std::cerr);
    auto one_of = [](bool file, bool id, const char* what) {
      if (file == id) std::cerr << "error: " << what << " takes a mesh file or a stored id (one)\n";
      return file != id;
    };
    if (reg->parsed()) {
      if (!one_of(!reg_mesh.empty(), reg_id != 0, "register")) return 2;
      if (reg_id)
        return shape::runRegisterRemote(conn, reg_id, reg_vertex, reg_top, fsg.fsg.scales,
                                        fsg.fsg.samples, fsg.eigenpairs, fsg.json, std::cout, std::cerr);
      return shape::runRegister(reg_mesh, reg_vertex, reg_top, fsg, std::cout, std::cerr);
    }
    if (cor->parsed()) {
      if (!one_of(!cor_a.empty() && !cor_b.empty(), !cor_ids.empty(), "correspond (A B or --ids)"))
        return 2;
      if (!cor_ids.empty())
        return shape::runCorrespondRemote(conn, cor_ids[0], cor_ids[1], cor_points, fsg.fsg.scales,
                                          fsg.fsg.samples, fsg.eigenpairs, fsg.json, std::cout, std::cerr);
      return shape::runCorrespond(cor_a, cor_b, cor_points, fsg, std::cout, std::cerr);
    }
    if (seg->parsed()) {
      if (!one_of(!seg_mesh.empty(), seg_id != 0, "segment")) return 2;
      if (seg_id)
        return shape::runSegmentRemote(conn, seg_id, seg_opts.k, seg_opts.seed,
                                       seg_opts.coordinate_weight, fsg.fsg.scales, fsg.fsg.samples,
                                       fsg.eigenpairs, fsg.json, std::cout, std::cerr);
      return shape::runSegment(seg_mesh, seg_opts, fsg, std::cout, std::cerr);
    }
    if (query->parsed()) {
      if (q.mesh.empty() == (q.id == 0)) {
        std::cerr << "error: query takes a MESH file or --id ID (one of them)\n";
        return 2;
      }
      return shape::runQuery(conn, q, std::cout, std::cerr);
    }
    if (get->parsed()) return shape::runGet(conn, get_id, get_mesh, get_json, std::cout, std::cerr);
    if (list->parsed())
      return shape::runList(conn, list_after, list_limit, list_label, list_json, std::cout, std::cerr);
    if (del->parsed()) return shape::runDelete(conn, delete_ids, std::cout, std::cerr);
    if (train->parsed()) {
      if (train_levels_flag->count()) tr.levels = train_levels;
      return shape::runTrain(conn, tr, std::cout, std::cerr);
    }
    if (stats->parsed()) return shape::runStats(conn, stats_json, std::cout, std::cerr);
  } catch (const shape::Error& e) {
    std::cerr << "error (" << shape::errorCodeName(e.code()) << "): " << e.what() << "\n";
    return 1;
  }
  return 0;
}
