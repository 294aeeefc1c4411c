#include "train_commands.h"

#include <CLI/CLI.hpp>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "connection.h"
#include "retrieval/features.h"
#include "retrieval/options.h"

namespace shape {

grpc::Status trainVocabulary(Connection& server, const TrainArgs& a, v1::TrainReply* reply) {
  v1::TrainRequest req;
  req.set_vocabulary_size(a.vocabulary_size);
  req.set_coding(a.coding);
  if (a.levels) req.set_levels(*a.levels);
  if (a.spectrum) req.set_spectrum(*a.spectrum);
  if (a.geodesic) req.set_geodesic(*a.geodesic);
  req.set_combine(a.combine);
  req.set_distance(a.distance);
  req.set_seed(a.seed);
  req.set_restarts(a.restarts);
  req.set_activate_id(a.activate_id);
  auto ctx = server.context(20);  // training takes longer than other calls
  return server.stub().TrainVocabulary(ctx.get(), req, reply);
}

int runTrain(Connection& server, const TrainArgs& a, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    v1::TrainReply reply;
    const grpc::Status s = trainVocabulary(server, a, &reply);
    if (!s.ok()) return fail(err, s, "train");
    if (a.json) {
      nlohmann::json j = vocabularyJson(reply.vocabulary());
      for (const auto& [k, v] : reply.seconds()) j["seconds"][k] = v;
      out << j.dump(2) << "\n";
    } else {
      const auto& v = reply.vocabulary();
      out << "vocabulary " << v.id() << " active: " << v.size() << " words of dimension "
          << v.dimension() << ", s = " << v.s() << ", " << v.samples() << " samples, "
          << v.histograms() << " histograms\n"
          << v.options() << "\nseconds:";
      for (const auto& [k, sec] : reply.seconds())
        out << " " << k << " " << std::setprecision(3) << sec;
      out << "\n";
    }
    return 0;
  });
}

int runStats(Connection& server, bool json, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Connection::Stub& stub = server.stub();
    v1::StatsReply r;
    auto ctx = server.context();
    const grpc::Status s = stub.Stats(ctx.get(), v1::StatsRequest(), &r);
    if (!s.ok()) return fail(err, s, "stats");
    if (json) {
      nlohmann::json j = {{"shapes", r.shapes()},
                          {"labelled", r.labelled()},
                          {"vocabularies", r.vocabularies()},
                          {"index", r.index()},
                          {"indexed", r.indexed()},
                          {"database_bytes", r.database_bytes()},
                          {"defaults", r.defaults()},
                          {"version", r.version()},
                          {"schema_version", r.schema_version()},
                          {"heavy_running", r.heavy_running()},
                          {"heavy_waiting", r.heavy_waiting()},
                          {"heavy_refused", r.heavy_refused()},
                          {"heap_releases", r.heap_releases()},
                          {"median_vertices", r.median_vertices()},
                          {"median_faces", r.median_faces()},
                          {"faces_90th", r.faces_90th()}};
      j["active"] = r.has_active() ? vocabularyJson(r.active()) : nlohmann::json();
      out << j.dump(2) << "\n";
    } else {
      out << r.shapes() << " shapes (" << r.labelled() << " labelled), " << r.vocabularies()
          << " vocabularies, " << r.database_bytes() << " bytes on disk\n"
          << "active vocabulary: "
          << (r.has_active() ? std::to_string(r.active().id()) + " (" + r.active().options() + ")"
                             : "none (run train)")
          << "\nindex: " << r.index() << " over " << r.indexed() << " shapes\n";
      if (r.median_faces() > 0)  // what a much finer query by mesh is compared against
        out << "indexed shapes: median " << r.median_vertices() << " vertices and "
            << r.median_faces() << " faces, 90 % at most " << r.faces_90th() << " faces\n";
      out << "defaults: " << r.defaults() << "\nserver " << r.version() << ", schema "
          << r.schema_version() << "\nheavy calls: " << r.heavy_running() << " running, "
          << r.heavy_waiting() << " waiting, " << r.heavy_refused()
          << " refused as busy; freed memory given back " << r.heap_releases() << " times\n";
    }
    return 0;
  });
}

ClientCommand addTrainCommand(CLI::App& app) {
  struct Args {
    TrainArgs train;
    int levels = 0, spectrum = 0, geodesic = 0;
  };
  auto a = std::make_shared<Args>();
  TrainArgs& t = a->train;
  CLI::App* c =
      app.add_subcommand("train", "Train a new vocabulary on the stored shapes and make it active");
  c->add_option("--vocab", t.vocabulary_size,
                "Words per descriptor channel (default: the active vocabulary's, else " +
                    std::to_string(RetrievalOptions().vocabulary.size) + ")");
  c->add_option("--coding", t.coding, "hard, soft, uncertainty")
      ->check(CLI::IsMember({"hard", "soft", "uncertainty"}));
  CLI::Option* levels = c->add_option("--levels", a->levels,
                                      "ISPM levels 0..7 (0 = no partitions; default: server's)")
                            ->check(CLI::Range(0, 7));
  CLI::Option* spectrum =
      c->add_option("--spectrum", a->spectrum,
                    "Spectrum channel: up to N eigenvalues compared beside the histograms "
                    "(0 = none; default: server's)")
          ->check(CLI::Range(0, 1000));
  CLI::Option* geodesic =
      c->add_option("--geodesic", a->geodesic,
                    "Geodesic channel: the N largest eigenvalues of the geodesic distance kernel "
                    "(0 = none; at most 100; default: server's)")
          ->check(CLI::Range(0, kGeodesicTerms));
  c->add_option("--combine", t.combine, "single, sum, spm")
      ->check(CLI::IsMember({"single", "sum", "spm"}));
  c->add_option("--distance", t.distance, "l1, l2, chi2")
      ->check(CLI::IsMember({"l1", "l2", "chi2"}));
  c->add_option("--seed", t.seed, "k-means seed");
  c->add_option("--restarts", t.restarts, "k-means restarts")->check(CLI::Range(1, 100));
  c->add_option("--activate", t.activate_id, "Make this stored vocabulary active instead");
  c->add_flag("--json", t.json, "Print one JSON object");
  return {c, [a, levels, spectrum, geodesic](Connection& server) {
            if (levels->count()) a->train.levels = a->levels;
            if (spectrum->count()) a->train.spectrum = a->spectrum;
            if (geodesic->count()) a->train.geodesic = a->geodesic;
            return runTrain(server, a->train, std::cout, std::cerr);
          }};
}

ClientCommand addStatsCommand(CLI::App& app) {
  auto json = std::make_shared<bool>(false);
  CLI::App* c = app.add_subcommand("stats", "What the server stores");
  c->add_flag("--json", *json, "Print one JSON object");
  return {c, [json](Connection& server) { return runStats(server, *json, std::cout, std::cerr); }};
}

}  // namespace shape
