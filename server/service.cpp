#include "service.h"

#include <algorithm>
#include <deque>
#include <future>
#include <iostream>
#include <limits>
#include <new>
#include <optional>

#include "correspondence/shape_map.h"
#include "mesh/prepare_mesh.h"
#include "util/timer.h"

namespace shape {
namespace {

using grpc::Status;
using grpc::StatusCode;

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
  out->set_spectrum(v.pyramid.spectrum);
  out->set_spectrum_weight(v.vocabulary.spectrum_weight);
  out->set_geodesic(v.pyramid.geodesic);
  out->set_geodesic_weight(v.vocabulary.geodesic_weight);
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

}  // namespace

ShapeService::ShapeService(Collection& collection, ServiceOptions options)
    : collection_(collection), options_(std::move(options)), guard_(options_) {}

ShapeService::~ShapeService() = default;

Status ShapeService::Ingest(grpc::ServerContext* context,
                            grpc::ServerReader<v1::IngestChunk>* reader, v1::IngestReply* reply) {
  return guard_.heavy(
      context, guard_.ingestAdmission(), [] {},
      [&](const HeavyCall& call) -> Status {
        v1::IngestChunk chunk;
        if (!reader->Read(&chunk)) {
          if (call.gone()) return call.cancelled("the ingest ended before its mesh arrived");
          return Status(StatusCode::INVALID_ARGUMENT, "the ingest stream was empty");
        }
        if (!chunk.has_header())
          return Status(StatusCode::INVALID_ARGUMENT,
                        "the first message of an ingest must carry a header with a name");
        checkHeader(chunk.header());
        IngestInput in = inputOf(chunk.header());
        do {
          if (chunk.has_header() && chunk.header().name() != in.name)
            return Status(StatusCode::INVALID_ARGUMENT,
                          "Ingest takes one shape; use IngestBatch for several");
          checkMeshSize(in.bytes.size() + chunk.data().size(), in.name, options_.limits);
          in.bytes += chunk.data();
        } while (reader->Read(&chunk));
        // Read() also ends when the call is cancelled: then the bytes are incomplete.
        if (call.gone()) return call.cancelled("the ingest ended before its mesh arrived");
        const IngestResult r = collection_.ingest(in, call.cancel());
        fillIngest(r, in.name, reply);
        return Status::OK;
      });
}

Status ShapeService::IngestBatch(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<v1::IngestReply, v1::IngestChunk>* stream) {
  return guard_.heavy(
      context, guard_.ingestAdmission(), [] {},
      [&](const HeavyCall& call) -> Status {
        const Cancellation& cancel = call.cancel();
        std::optional<IngestInput> current;
        Status refused;  // a shape refused before its bytes are all in (header, size)
        // Shapes being ingested, oldest first. With extraction workers several are in flight
        // (each waits on a worker, not on this machine); without, one at a time, in order.
        const size_t window = static_cast<size_t>(std::max(1, options_.remote_ingests));
        std::deque<std::future<v1::IngestReply>> pending;
        auto ingestOne = [this, &cancel](const IngestInput& in, const Status& refusal) {
          v1::IngestReply reply;
          reply.set_name(in.name);
          Status s = refusal;
          if (s.ok())
            s = guarded(
                [&]() -> Status {
                  fillIngest(collection_.ingest(in, cancel), in.name, &reply);
                  return Status::OK;
                },
                {});
          reply.set_code(s.error_code());
          reply.set_error(s.error_message());
          return reply;
        };
        // Writes the oldest shape's reply once it is done; false when the client has gone.
        auto writeOldest = [&]() -> bool {
          const v1::IngestReply reply = pending.front().get();
          pending.pop_front();
          if (reply.code() == StatusCode::CANCELLED) cancel.check("the batch");
          return stream->Write(reply);
        };
        auto finish = [&]() -> bool {
          if (!current) return true;
          if (window == 1) {
            std::promise<v1::IngestReply> done;
            done.set_value(ingestOne(*current, refused));
            pending.push_back(done.get_future());
          } else {
            pending.push_back(std::async(
                std::launch::async,
                [ingestOne](IngestInput in, Status refusal) { return ingestOne(in, refusal); },
                std::move(*current), refused));
          }
          current.reset();
          refused = Status::OK;
          while (pending.size() >= window)
            if (!writeOldest()) return false;
          return true;
        };
        v1::IngestChunk chunk;
        while (stream->Read(&chunk)) {
          if (chunk.has_header()) {
            if (!finish()) return Status(StatusCode::CANCELLED, "the client went away");
            current = inputOf(chunk.header());
            try {
              checkHeader(chunk.header());
            } catch (const Error& e) {
              refused = toStatus(e);
              current->name = current->name.substr(0, kMaxNameBytes);
            }
          } else if (!current) {
            return Status(StatusCode::INVALID_ARGUMENT,
                          "each shape must start with a message carrying its header");
          }
          if (!refused.ok()) continue;
          try {
            checkMeshSize(current->bytes.size() + chunk.data().size(), current->name,
                          options_.limits);
            current->bytes += chunk.data();
          } catch (const Error& e) {
            refused = toStatus(e);
            current->bytes.clear();
            current->bytes.shrink_to_fit();
          }
        }
        // Read() also ends when the call is cancelled: then the last shape is incomplete.
        if (call.gone()) return call.cancelled("the batch ended before its last mesh arrived");
        if (!finish()) return Status(StatusCode::CANCELLED, "the client went away");
        while (!pending.empty())
          if (!writeOldest()) return Status(StatusCode::CANCELLED, "the client went away");
        return Status::OK;
      });
}

Status ShapeService::Query(grpc::ServerContext* context, const v1::QueryRequest* request,
                           v1::QueryReply* reply) {
  auto fill = [reply](const QueryResult& r) {
    for (const QueryMatch& m : r.matches) {
      v1::Match* out = reply->add_matches();
      out->set_id(m.id);
      out->set_name(m.name);
      out->set_label(m.label);
      out->set_distance(m.distance);
      for (double d : m.level_distances) out->add_level_distances(d);
      out->set_spectrum_distance(m.spectrum_distance);
    }
    reply->set_vocabulary_id(r.vocabulary_id);
    reply->set_candidates(r.candidates);
    reply->set_seconds(r.seconds);
    reply->set_query_faces(r.query_faces);
    reply->set_query_simplified_from(r.query_simplified_from);
    return Status::OK;
  };
  if (request->target_case() == v1::QueryRequest::kMesh) {
    int top_k = 0;
    return heavy(
        context, [&] { top_k = checkQuery(*request, options_.limits); },
        [&](const HeavyCall& call) -> Status {
          return fill(collection_.queryByMesh(request->mesh(), request->format(), top_k,
                                              request->exact(), request->as_sent(), call.cancel()));
        });
  }
  return cheap(context, Access::kRead, [&]() -> Status {
    const int top_k = checkQuery(*request, options_.limits);
    return fill(collection_.queryById(request->id(), top_k, request->exact()));
  });
}

Status ShapeService::Get(grpc::ServerContext* context, const v1::GetRequest* request,
                         v1::ShapeInfo* reply) {
  return cheap(context, Access::kRead, [&]() -> Status {
    checkId(request->id(), "id");
    const ShapeRecord r = collection_.get(request->id(), request->include_mesh());
    fillInfo(r, collection_.hasHistogram(r.id), reply);
    return Status::OK;
  });
}

Status ShapeService::List(grpc::ServerContext* context, const v1::ListRequest* request,
                          v1::ListReply* reply) {
  return cheap(context, Access::kRead, [&]() -> Status {
    const int page = checkList(*request);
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
  // Heavy: a delete waits for the collection's write lock, which training holds for long.
  return heavy(
      context, [&] { checkId(request->id(), "id"); },
      [&](const HeavyCall&) -> Status {
        collection_.remove(request->id());
        reply->set_id(request->id());
        return Status::OK;
      });
}

Status ShapeService::TrainVocabulary(grpc::ServerContext* context, const v1::TrainRequest* request,
                                     v1::TrainReply* reply) {
  TrainParams params;
  return heavy(
      context, [&] { params = trainParamsOf(*request); },
      [&](const HeavyCall& call) -> Status {
        std::map<std::string, double> seconds;
        const VocabularyRecord v = collection_.train(params, call.cancel(), &seconds);
        fillVocabulary(v, reply->mutable_vocabulary());
        for (const auto& [k, s] : seconds) (*reply->mutable_seconds())[k] = s;
        return Status::OK;
      });
}

Status ShapeService::Stats(grpc::ServerContext* context, const v1::StatsRequest*,
                           v1::StatsReply* reply) {
  return cheap(context, Access::kRead, [&]() -> Status {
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
    reply->set_heavy_running(guard_.admission().running());
    reply->set_heavy_waiting(guard_.admission().waiting());
    reply->set_heavy_refused(guard_.admission().refused());
    reply->set_heap_releases(guard_.heapReleases());
    reply->set_median_vertices(s.resolution.vertices);
    reply->set_median_faces(s.resolution.faces);
    reply->set_faces_90th(s.resolution.faces_high);
    return Status::OK;
  });
}

Status ShapeService::Evaluate(grpc::ServerContext* context, const v1::EvaluateRequest*,
                              v1::EvaluateReply* reply) {
  return heavy(
      context, [] {},
      [&](const HeavyCall& call) -> Status {
        const CollectionEvaluation e = collection_.evaluate(call.cancel());
        fillScores("overall", e.report.overall, reply->mutable_overall());
        for (const auto& [name, s] : e.report.per_class)
          fillScores(name, s, reply->add_per_class());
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
  int k = 0, top = 0;
  FsgOptions o;
  auto validate = [&] {
    top = checkRegister(*request);
    o = fsgOptionsOf(request->fsg(), &k);
  };
  return heavy(context, validate, [&](const HeavyCall& call) -> Status {
    Stopwatch w;
    const FsgShape s = collection_.fsgOf(request->id(), o, k, call.cancel());
    const ShapeRegistration r = shapeRegistration(s, o, s.preparedVertex(request->vertex()), top);
    for (const ScaleRegistration& sc : r.scales) {
      v1::ScaleDistances* out = reply->add_scales();
      out->set_scale(sc.scale);
      for (double d : sc.distances) out->add_distances(d);
      for (const VertexDistance& m : sc.most_similar) out->add_most_similar(m.vertex);
    }
    reply->set_seconds(w.lap());
    return Status::OK;
  });
}

Status ShapeService::Correspond(grpc::ServerContext* context, const v1::CorrespondRequest* request,
                                v1::CorrespondReply* reply) {
  int k = 0, points = 0;
  FsgOptions o;
  auto validate = [&] {
    points = checkCorrespond(*request);
    o = fsgOptionsOf(request->fsg(), &k);
  };
  return heavy(context, validate, [&](const HeavyCall& call) -> Status {
    Stopwatch w;
    if (request->dense()) {  // the basis alone: no FSG descriptor
      auto basisOf = [&](int64_t id) {
        const ShapeRecord r = collection_.get(id, true);
        return shapeWithBasis(loadMeshFromBytes(r.mesh, r.format), k, call.cancel());
      };
      const FsgShape a = basisOf(request->id_a()), b = basisOf(request->id_b());
      const ShapeDenseMap m = shapeDenseMap(a, b, {}, call.cancel());
      for (int j : m.map) reply->add_map(j);
      reply->set_orientation_agreement(m.prepared.orientation_agreement);
      reply->set_seconds(w.lap());
      return Status::OK;
    }
    const FsgShape a = collection_.fsgOf(request->id_a(), o, k, call.cancel());
    const FsgShape b = collection_.fsgOf(request->id_b(), o, k, call.cancel());
    const ShapeCorrespondence c =
        request->by_descriptor()
            ? shapeCorrespondence(a, b, points, call.cancel())
            : sparseFromDense(a, b, shapeDenseMap(a, b, {}, call.cancel()).prepared, points);
    for (const PointMatch& m : c.matches) {
      v1::PointMatch* out = reply->add_matches();
      out->set_a(m.a);
      out->set_b(m.b);
      out->set_distance(m.distance);
    }
    reply->set_seconds(w.lap());
    return Status::OK;
  });
}

Status ShapeService::Segment(grpc::ServerContext* context, const v1::SegmentRequest* request,
                             v1::SegmentReply* reply) {
  int k = 0;
  FsgOptions o;
  SegmentOptions so;
  auto validate = [&] {
    so = segmentOptionsOf(*request);
    o = fsgOptionsOf(request->fsg(), &k);
  };
  return heavy(context, validate, [&](const HeavyCall& call) -> Status {
    Stopwatch w;
    const FsgShape s = collection_.fsgOf(request->id(), o, k, call.cancel());
    const ShapeSegmentation r = shapeSegmentation(s, so, call.cancel());
    for (int label : r.input_labels) reply->add_labels(label);
    for (int n : r.sizes) reply->add_sizes(n);
    reply->set_seconds(w.lap());
    return Status::OK;
  });
}

}  // namespace shape
