#include "evaluate_server.h"

#include <algorithm>
#include <limits>
#include <map>
#include <ostream>
#include <thread>

#include "command_util.h"
#include "connection.h"
#include "retrieval/dataset.h"
#include "train_commands.h"
#include "util/timer.h"

namespace shape {

int runEvaluateServer(Connection& server, const EvaluateArgs& a, std::ostream& out,
                      std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    const Dataset ds = readDataset(a.dataset, a.labels);
    const int N = static_cast<int>(ds.items.size());
    Connection::Stub& stub = server.stub();
    std::map<std::string, double> seconds;
    Stopwatch watch;
    auto lap = [&](const char* stage) { seconds[stage] = watch.lap(); };

    // 1. Ingest in data set order on one stream (so ids follow that order), reading the
    //    replies as they come.
    std::vector<int64_t> ids(N, 0);
    std::vector<std::string> errors;
    {
      // The server's features are fixed per database; only histogram options travel.
      v1::StatsReply before;
      auto sctx = server.context();
      if (grpc::Status s = stub.Stats(sctx.get(), v1::StatsRequest(), &before); !s.ok())
        return fail(err, s, "stats");
      if (before.features() != describeFeatureOptions(a.options)) {
        err << "error: the server computes features as '" << before.features()
            << "' but this evaluation asks for '" << describeFeatureOptions(a.options)
            << "'; with --server only --vocab, --coding, --levels, --combine, --distance and "
               "--seed can change\n";
        return 2;
      }
    }
    {
      auto ctx = server.context(std::max(10.0, N / 10.0));
      auto stream = stub.IngestBatch(ctx.get());
      ProgressBar bar(a.progress && !a.json, "ingest", N);
      std::thread reader([&] {
        v1::IngestReply r;
        for (int i = 0; i < N && stream->Read(&r); ++i) {
          if (r.code() != 0)
            errors.push_back(ds.items[i].name + ": " + r.error());
          else
            ids[i] = r.id();
          bar.step(i + 1);
        }
      });
      bool ok = true;
      for (int i = 0; i < N && ok; ++i)
        writeShape(stream.get(), ds.items[i].name, ds.classes[ds.items[i].label],
                   readFile(ds.items[i].path), &ok);
      stream->WritesDone();
      reader.join();
      const grpc::Status s = stream->Finish();
      if (!s.ok()) return fail(err, s, "ingest");
    }
    if (!errors.empty()) {
      for (const auto& e : errors) err << "error: " << e << "\n";
      return 1;
    }
    lap("ingest");

    // 2. A vocabulary with the requested options.
    TrainArgs t;
    t.vocabulary_size = a.options.vocabulary.size;
    t.coding = codingName(a.options.coding);
    t.levels = a.options.pyramid.levels;
    t.combine = combineName(a.options.pyramid.combine);
    t.distance = histogramDistanceName(a.options.pyramid.distance);
    t.seed = a.options.vocabulary.seed;
    v1::TrainReply trained;
    if (grpc::Status s = trainVocabulary(server, t, &trained); !s.ok())
      return fail(err, s, "train");
    lap("train");

    // 3. Every shape a query (by id) against the whole collection; distances to the data
    //    set's other shapes fill the matrix the measures need.
    v1::StatsReply stats;
    {
      auto ctx = server.context();
      if (grpc::Status s = stub.Stats(ctx.get(), v1::StatsRequest(), &stats); !s.ok())
        return fail(err, s, "stats");
    }
    std::map<int64_t, int> row_of;
    for (int i = 0; i < N; ++i) row_of[ids[i]] = i;
    Eigen::MatrixXd D = Eigen::MatrixXd::Constant(N, N, std::numeric_limits<double>::infinity());
    ProgressBar bar(a.progress && !a.json, "query", N);
    for (int i = 0; i < N; ++i) {
      D(i, i) = 0;
      v1::QueryRequest req;
      req.set_id(ids[i]);
      req.set_top_k(
          static_cast<int>(std::min<int64_t>(10000, std::max<int64_t>(1, stats.shapes() - 1))));
      req.set_exact(true);
      v1::QueryReply reply;
      auto ctx = server.context();
      if (grpc::Status s = stub.Query(ctx.get(), req, &reply); !s.ok())
        return fail(err, s, "query " + ds.items[i].name);
      for (const auto& m : reply.matches()) {
        auto it = row_of.find(m.id());
        if (it != row_of.end()) D(i, it->second) = m.distance();
      }
      bar.step(i + 1);
    }
    lap("queries");
    std::vector<int> labels(N);
    for (int i = 0; i < N; ++i) labels[i] = ds.items[i].label;
    EvaluationView view;
    view.report = evaluateRetrieval(D, labels, ds.classes);
    lap("measures");
    double total = 0;
    for (const auto& [k, v] : seconds) total += v;
    seconds["total"] = total;
    view.title = ds.root + ": " + std::to_string(N) + " shapes, " +
                 std::to_string(ds.classes.size()) + " classes (" + ds.label_source + ") through " +
                 server.args().server;
    view.options = trained.vocabulary().options();
    view.shapes = N;
    view.classes = static_cast<int>(ds.classes.size());
    view.seconds = seconds;
    view.numbers = {{"vocabulary_id", trained.vocabulary().id()},
                    {"vocabulary_size", trained.vocabulary().size()},
                    {"vocabulary_s", trained.vocabulary().s()},
                    {"collection_shapes", stats.shapes()}};
    view.footer = " (vocabulary " + std::to_string(trained.vocabulary().id()) + ")";
    printEvaluation(view, a.json, a.plot_svg, out);
    return 0;
  });
}

}  // namespace shape
