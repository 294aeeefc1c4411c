#include "service.h"

#include <iostream>
#include <algorithm>
#include <limits>
#include <new>

#include "util/timer.h"

namespace shape {
namespace {

using grpc::Status;
using grpc::StatusCode;

// Runs a handler body; every exception becomes a Status (none crosses the boundary).
template <class F>
Status guarded(grpc::ServerContext* context, F&& body) {
  try {
    return body();
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kCancelled && context &&
        context->deadline() < std::chrono::system_clock::now())
      return Status(StatusCode::DEADLINE_EXCEEDED, e.what());
    return toStatus(e);
  } catch (const std::bad_alloc&) {
    return Status(StatusCode::RESOURCE_EXHAUSTED, "the server ran out of memory for this request");
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return Status(StatusCode::INTERNAL, std::string("internal error: ") + e.what());
  }
}

CancelFn cancelOf(grpc::ServerContext* context) {
  return [context] {
    return context->IsCancelled() || context->deadline() < std::chrono::system_clock::now();
  };
}

void fillRepairs(const StoredRepairs& r, v1::Repairs* out) {
  out->set_duplicate_vertices(r.duplicate_vertices);
  out->set_unreferenced_vertices(r.unreferenced_vertices);
  out->set_degenerate_faces(r.degenerate_faces);
  out->set_duplicate_faces(r.duplicate_faces);
  out->set_components(r.components);
  out->set_triangulated(r.triangulated);
}

void fillInfo(const ShapeRecord& r, bool has_histogram, v1::ShapeInfo* out) {
  out->set_id(r.id);
  out->set_name(r.name);
  out->set_label(r.label);
  for (const auto& [k, v] : r.metadata) (*out->mutable_metadata())[k] = v;
  out->set_format(r.format);
  out->set_content_hash(r.content_hash);
  out->set_vertices(r.vertices);
  out->set_faces(r.faces);
  fillRepairs(r.repairs, out->mutable_repairs());
  out->set_mesh_bytes(r.mesh_bytes);
  if (!r.mesh.empty()) out->set_mesh(r.mesh);
  out->set_created_at(r.created_at);
  out->set_eigenpairs(r.eigenpairs);
  out->set_max_residual(r.max_residual);
  out->set_has_histogram(has_histogram);
}

void fillVocabulary(const VocabularyRecord& v, v1::VocabularyInfo* out) {
  out->set_id(v.id);
  out->set_size(v.vocabulary.options.size);
  out->set_dimension(v.vocabulary.dimension());
  out->set_s(v.vocabulary.s);
  out->set_samples(v.vocabulary.samples);
  out->set_inertia(v.vocabulary.inertia);
  out->set_options(v.options);
  out->set_created_at(v.created_at);
  out->set_active(v.active);
  out->set_histograms(v.histograms);
  for (const VocabularyChannel& c : v.vocabulary.channels) {
    v1::VocabularyChannelInfo* ci = out->add_channels();
    ci->set_words(c.words);
    ci->set_dimension(c.dimension);
    ci->set_s(c.s);
    ci->set_weight(c.weight);
  }
}

void fillIngest(const IngestResult& r, const std::string& name, v1::IngestReply* out) {
  out->set_id(r.id);
  out->set_name(name);
  out->set_duplicate(r.duplicate);
  fillRepairs(r.repairs, out->mutable_repairs());
  out->set_vertices(r.vertices);
  out->set_faces(r.faces);
  for (const auto& [k, v] : r.seconds) (*out->mutable_seconds())[k] = v;
}

void fillScores(const std::string& name, const Scores& s, v1::ClassScores* out) {
  out->set_name(name);
  out->set_nn(s.nn);
  out->set_ft(s.ft);
  out->set_st(s.st);
  out->set_e(s.e);
  out->set_dcg(s.dcg);
}

IngestInput inputOf(const v1::ShapeHeader& h) {
  IngestInput in;
  in.name = h.name();
  in.format = h.format();
  in.label = h.label();
  for (const auto& [k, v] : h.metadata()) in.metadata[k] = v;
  return in;
}

Status tooLarge(const std::string& name, int64_t limit) {
  return Status(StatusCode::RESOURCE_EXHAUSTED,
                "'" + name + "' is larger than the limit of " + std::to_string(limit) +
                    " bytes (server flag --max-mesh-mb)");
}

FsgOptions fsgOptionsOf(const v1::FsgParams& p, int* eigenpairs) {
  FsgOptions o;
  if (p.scales_size() > 0) o.scales.assign(p.scales().begin(), p.scales().end());
  if (p.samples() != 0) o.samples = p.samples();
  *eigenpairs = p.eigenpairs() == 0 ? 100 : p.eigenpairs();
  return o;
}

}  // namespace

StatusCode statusCodeOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
    case ErrorCode::kInvalidMesh: return StatusCode::INVALID_ARGUMENT;
    case ErrorCode::kNotFound: return StatusCode::NOT_FOUND;
    case ErrorCode::kNotTrained:
    case ErrorCode::kFailedPrecondition: return StatusCode::FAILED_PRECONDITION;
    case ErrorCode::kResourceExhausted: return StatusCode::RESOURCE_EXHAUSTED;
    case ErrorCode::kAlreadyExists: return StatusCode::ALREADY_EXISTS;
    case ErrorCode::kCancelled: return StatusCode::CANCELLED;
    case ErrorCode::kUnavailable: return StatusCode::UNAVAILABLE;
    case ErrorCode::kNumericalFailure:
    case ErrorCode::kIo:
    case ErrorCode::kInternal: return StatusCode::INTERNAL;
  }
  return StatusCode::INTERNAL;
}

Status toStatus(const Error& error) {
  std::string message = error.what();
  if (error.code() == ErrorCode::kNumericalFailure) message = "numerical failure: " + message;
  return Status(statusCodeOf(error.code()), message);
}

Status ShapeService::authorize(grpc::ServerContext* context) const {
  if (options_.token.empty()) return Status::OK;
  const auto& md = context->client_metadata();
  auto it = md.find("authorization");
  if (it == md.end())
    return Status(StatusCode::UNAUTHENTICATED,
                  "this call changes the collection and needs the server's token "
                  "(metadata 'authorization: Bearer <token>'; shape-client --token)");
  const std::string given(it->second.data(), it->second.size());
  const std::string want = "Bearer " + options_.token;
  unsigned diff = given.size() != want.size();
  for (size_t i = 0; i < std::min(given.size(), want.size()); ++i) diff |= given[i] ^ want[i];
  if (diff) return Status(StatusCode::UNAUTHENTICATED, "wrong token");
  return Status::OK;
}

Status ShapeService::Ingest(grpc::ServerContext* context,
                            grpc::ServerReader<v1::IngestChunk>* reader, v1::IngestReply* reply) {
  if (Status s = authorize(context); !s.ok()) return s;
  return guarded(context, [&]() -> Status {
    v1::IngestChunk chunk;
    if (!reader->Read(&chunk))
      return Status(StatusCode::INVALID_ARGUMENT, "the ingest stream was empty");
    if (!chunk.has_header() || chunk.header().name().empty())
      return Status(StatusCode::INVALID_ARGUMENT,
                    "the first message of an ingest must carry a header with a name");
    IngestInput in = inputOf(chunk.header());
    const int64_t limit = collection_.options().max_mesh_bytes;
    do {
      if (chunk.has_header() && chunk.header().name() != in.name)
        return Status(StatusCode::INVALID_ARGUMENT,
                      "Ingest takes one shape; use IngestBatch for several");
      if (static_cast<int64_t>(in.bytes.size() + chunk.data().size()) > limit)
        return tooLarge(in.name, limit);
      in.bytes += chunk.data();
    } while (reader->Read(&chunk));
    const IngestResult r = collection_.ingest(in, cancelOf(context));
    fillIngest(r, in.name, reply);
    return Status::OK;
  });
}

Status ShapeService::IngestBatch(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<v1::IngestReply, v1::IngestChunk>* stream) {
  if (Status s = authorize(context); !s.ok()) return s;
  return guarded(context, [&]() -> Status {
    const int64_t limit = collection_.options().max_mesh_bytes;
    std::optional<IngestInput> current;
    bool too_large = false;
    auto finish = [&]() -> bool {
      if (!current) return true;
      v1::IngestReply reply;
      reply.set_name(current->name);
      Status s = too_large ? tooLarge(current->name, limit)
                           : guarded(context, [&]() -> Status {
                               fillIngest(collection_.ingest(*current, cancelOf(context)),
                                          current->name, &reply);
                               return Status::OK;
                             });
      reply.set_code(s.error_code());
      reply.set_error(s.error_message());
      current.reset();
      too_large = false;
      return stream->Write(reply);
    };
    v1::IngestChunk chunk;
    while (stream->Read(&chunk)) {
      if (chunk.has_header()) {
        if (!finish()) return Status(StatusCode::CANCELLED, "the client went away");
        if (chunk.header().name().empty())
          return Status(StatusCode::INVALID_ARGUMENT, "every shape's header needs a name");
        current = inputOf(chunk.header());
      } else if (!current) {
        return Status(StatusCode::INVALID_ARGUMENT,
                      "each shape must start with a message carrying its header");
      }
      if (too_large) continue;
      if (static_cast<int64_t>(current->bytes.size() + chunk.data().size()) > limit) {
        too_large = true;
        current->bytes.clear();
        continue;
      }
      current->bytes += chunk.data();
    }
    if (!finish()) return Status(StatusCode::CANCELLED, "the client went away");
    return Status::OK;
  });
}

Status ShapeService::Query(grpc::ServerContext* context, const v1::QueryRequest* request,
                           v1::QueryReply* reply) {
  return guarded(context, [&]() -> Status {
    const int top_k = request->top_k() == 0 ? 10 : request->top_k();
    QueryResult r;
    switch (request->target_case()) {
      case v1::QueryRequest::kId: r = collection_.queryById(request->id(), top_k, request->exact()); break;
      case v1::QueryRequest::kMesh:
        r = collection_.queryByMesh(request->mesh(), request->format(), top_k, request->exact());
        break;
      default:
        return Status(StatusCode::INVALID_ARGUMENT, "a query needs either an id or a mesh");
    }
    for (const QueryMatch& m : r.matches) {
      v1::Match* out = reply->add_matches();
      out->set_id(m.id);
      out->set_name(m.name);
      out->set_label(m.label);
      out->set_distance(m.distance);
      for (double d : m.level_distances) out->add_level_distances(d);
    }
    reply->set_vocabulary_id(r.vocabulary_id);
    reply->set_candidates(r.candidates);
    reply->set_seconds(r.seconds);
    return Status::OK;
  });
}

Status ShapeService::Get(grpc::ServerContext* context, const v1::GetRequest* request,
                         v1::ShapeInfo* reply) {
  return guarded(context, [&]() -> Status {
    const ShapeRecord r = collection_.get(request->id(), request->include_mesh());
    fillInfo(r, collection_.hasHistogram(r.id), reply);
    return Status::OK;
  });
}

Status ShapeService::List(grpc::ServerContext* context, const v1::ListRequest* request,
                          v1::ListReply* reply) {
  return guarded(context, [&]() -> Status {
    const int page = request->page_size() == 0 ? 100 : request->page_size();
    int64_t total = 0;
    const auto shapes = collection_.list(request->after_id(), page, request->label(), &total);
    for (const ShapeRecord& r : shapes) fillInfo(r, false, reply->add_shapes());
    reply->set_total(total);
    reply->set_next_after_id(static_cast<int>(shapes.size()) == page ? shapes.back().id : 0);
    return Status::OK;
  });
}

Status ShapeService::Delete(grpc::ServerContext* context, const v1::DeleteRequest* request,
                            v1::DeleteReply* reply) {
  if (Status s = authorize(context); !s.ok()) return s;
  return guarded(context, [&]() -> Status {
    collection_.remove(request->id());
    reply->set_id(request->id());
    return Status::OK;
  });
}

Status ShapeService::TrainVocabulary(grpc::ServerContext* context, const v1::TrainRequest* request,
                                     v1::TrainReply* reply) {
  if (Status s = authorize(context); !s.ok()) return s;
  return guarded(context, [&]() -> Status {
    TrainParams p;
    p.vocabulary_size = request->vocabulary_size();
    p.coding = request->coding();
    p.levels = request->levels();
    p.combine = request->combine();
    p.distance = request->distance();
    p.seed = request->seed();
    p.restarts = request->restarts();
    p.max_samples = request->max_samples();
    p.activate_id = request->activate_id();
    std::map<std::string, double> seconds;
    const VocabularyRecord v = collection_.train(p, cancelOf(context), &seconds);
    fillVocabulary(v, reply->mutable_vocabulary());
    for (const auto& [k, s] : seconds) (*reply->mutable_seconds())[k] = s;
    return Status::OK;
  });
}

Status ShapeService::Stats(grpc::ServerContext* context, const v1::StatsRequest*,
                           v1::StatsReply* reply) {
  return guarded(context, [&]() -> Status {
    const CollectionStats s = collection_.stats();
    reply->set_shapes(s.shapes);
    reply->set_labelled(s.labelled);
    reply->set_vocabularies(s.vocabularies);
    if (s.active) fillVocabulary(*s.active, reply->mutable_active());
    reply->set_index(s.index);
    reply->set_indexed(s.indexed);
    reply->set_database_bytes(s.database_bytes);
    reply->set_defaults(s.defaults);
    reply->set_features(s.features);
    reply->set_version(SHAPE_VERSION);
    reply->set_schema_version(s.schema_version);
    return Status::OK;
  });
}

Status ShapeService::Evaluate(grpc::ServerContext* context, const v1::EvaluateRequest*,
                              v1::EvaluateReply* reply) {
  return guarded(context, [&]() -> Status {
    const CollectionEvaluation e = collection_.evaluate(cancelOf(context));
    fillScores("overall", e.report.overall, reply->mutable_overall());
    for (const auto& [name, s] : e.report.per_class) fillScores(name, s, reply->add_per_class());
    for (double r : e.report.recall) reply->add_recall(r);
    for (double p : e.report.precision) reply->add_precision(p);
    reply->set_shapes(e.shapes);
    reply->set_vocabulary_id(e.vocabulary_id);
    reply->set_seconds(e.seconds);
    return Status::OK;
  });
}

Status ShapeService::Register(grpc::ServerContext* context, const v1::RegisterRequest* request,
                              v1::RegisterReply* reply) {
  return guarded(context, [&]() -> Status {
    Stopwatch w;
    int k = 0;
    const FsgOptions o = fsgOptionsOf(request->fsg(), &k);
    const FsgShape s = collection_.fsgOf(request->id(), o, k);
    const int v = s.preparedVertex(request->vertex());
    const Eigen::MatrixXd D = registrationDistances(s.descriptor, s.basis, o, v);
    const int top = request->top() == 0 ? 10 : std::clamp(request->top(), 1, 10000);
    for (int c = 0; c < D.cols(); ++c) {
      v1::ScaleDistances* out = reply->add_scales();
      out->set_scale(o.scales[c]);
      for (int p : s.mesh.vertex_map)  // file vertex -> prepared vertex
        out->add_distances(p >= 0 ? D(p, c) : std::numeric_limits<double>::quiet_NaN());
      std::vector<int> order(D.rows());
      for (int i = 0; i < static_cast<int>(order.size()); ++i) order[i] = i;
      const int n = std::min<int>(top, static_cast<int>(order.size()));
      std::partial_sort(order.begin(), order.begin() + n, order.end(), [&](int a, int b) {
        return D(a, c) < D(b, c) || (D(a, c) == D(b, c) && a < b);
      });
      for (int r = 0; r < n; ++r) out->add_most_similar(s.input_of[order[r]]);
    }
    reply->set_seconds(w.lap());
    return Status::OK;
  });
}

Status ShapeService::Correspond(grpc::ServerContext* context, const v1::CorrespondRequest* request,
                                v1::CorrespondReply* reply) {
  return guarded(context, [&]() -> Status {
    Stopwatch w;
    int k = 0;
    const FsgOptions o = fsgOptionsOf(request->fsg(), &k);
    const FsgShape a = collection_.fsgOf(request->id_a(), o, k);
    const FsgShape b = collection_.fsgOf(request->id_b(), o, k);
    const int points = request->points() == 0 ? 50 : request->points();
    if (points < 1 || points > 100000)
      return Status(StatusCode::INVALID_ARGUMENT, "points must be 1..100000");
    for (const PointMatch& m :
         correspond(a.descriptor, b.descriptor, farthestPoints(a.mesh.mesh.V, points))) {
      v1::PointMatch* out = reply->add_matches();
      out->set_a(a.input_of[m.a]);
      out->set_b(b.input_of[m.b]);
      out->set_distance(m.distance);
    }
    reply->set_seconds(w.lap());
    return Status::OK;
  });
}

Status ShapeService::Segment(grpc::ServerContext* context, const v1::SegmentRequest* request,
                             v1::SegmentReply* reply) {
  return guarded(context, [&]() -> Status {
    Stopwatch w;
    int k = 0;
    const FsgOptions o = fsgOptionsOf(request->fsg(), &k);
    const FsgShape s = collection_.fsgOf(request->id(), o, k);
    SegmentOptions so;
    if (request->k() != 0) so.k = request->k();
    if (request->seed() != 0) so.seed = request->seed();
    if (request->coordinate_weight() != 0) so.coordinate_weight = request->coordinate_weight();
    const Eigen::VectorXi labels = segment(s.descriptor, s.mesh.mesh.V, so);
    std::vector<int> sizes(so.k, 0);
    for (Eigen::Index v = 0; v < labels.size(); ++v) ++sizes[labels[v]];
    for (int p : s.mesh.vertex_map) reply->add_labels(p >= 0 ? labels[p] : -1);
    for (int n : sizes) reply->add_sizes(n);
    reply->set_seconds(w.lap());
    return Status::OK;
  });
}

}  // namespace shape
