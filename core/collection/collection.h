// The retrieval service's domain logic, free of gRPC: a stored collection of shapes (Store),
// the active vocabulary and the index (PyramidIndex) of every shape's pyramid under it in
// memory. The gRPC service in server/ is a thin adapter over this class, and
// tests and benchmarks call it directly.
//
// Concurrency: any number of queries run at once (shared lock on the in-memory state);
// writes (ingest commit, delete, train) are serialised; the expensive part of an ingest (the
// spectrum) runs before the write lock is taken, so ingests overlap on several cores.
// Failures are shape::Error; none leaves the store changed.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <vector>

#include "fsg/fsg_apps.h"
#include "index/index.h"
#include "retrieval/features.h"
#include "retrieval/local_scale.h"
#include "retrieval/measures.h"
#include "retrieval/options.h"
#include "store/store.h"
#include "util/cancel.h"

namespace shape {

struct IngestInput;

// Runs an ingest's extraction somewhere else (the extraction workers of server/): returns
// what extractShape(input.bytes, input.format, input.name, pipeline, limits, keep_spectra)
// returns, or throws shape::Error.
using ShapeExtractor = std::function<ShapeExtraction(const IngestInput&, const Cancellation&)>;

struct CollectionOptions {
  RetrievalOptions pipeline;            // what new shapes and vocabularies get
  IndexOptions index;                   // candidate index (exact below 5,000 shapes)
  int64_t max_mesh_bytes = 64ll << 20;  // larger meshes: Error(kResourceExhausted)
  int max_vertices = 250000;            // after reading; larger: Error(kResourceExhausted)
  bool keep_spectra = false;            // store whole eigenvector matrices too
  std::string index_path;               // "" = the database path + ".index"
  int candidates = 200;                 // index candidates re-ranked exactly per query
                                        // (at least 20 x top_k)
  int64_t index_save_changes = 0;       // inserts and deletes between saves of the index
                                        // file; 0 = max(1000, 5 % of the shapes)
  ShapeExtractor extractor;             // empty = ingests and queries by mesh extract here
};

struct IngestInput {
  std::string name;
  std::string format;  // "" = from the name's extension, then from the content
  std::string label;
  std::map<std::string, std::string> metadata;
  std::string bytes;
  // A query by mesh sent to an extractor: the collection's size, which a much finer query is
  // simplified to (extractShape's `collection`). Zero for an ingest.
  CollectionResolution query_collection;
};

struct IngestResult {
  int64_t id = 0;
  bool duplicate = false;
  StoredRepairs repairs;
  int vertices = 0, faces = 0;
  std::map<std::string, double> seconds;
};

// What a training changes; an unset field takes the collection's default. Values are
// typed and range-checked by the caller (the gRPC adapter checks every request field).
struct TrainParams {
  std::optional<int> vocabulary_size;  // words per channel; default the active vocabulary's
  std::optional<Coding> coding;
  std::optional<int> levels;  // ISPM levels, 0 = no partitions
  std::optional<Combine> combine;
  std::optional<HistogramDistance> distance;
  std::optional<int> spectrum;  // spectrum channel terms, 0 = none
  std::optional<int> geodesic;  // geodesic channel terms, 0 = none
  std::optional<unsigned> seed;
  std::optional<int> restarts;
  std::optional<int> max_samples;  // descriptors sampled for k-means
  int64_t activate_id = 0;         // > 0: activate this stored vocabulary instead
};

struct QueryMatch {
  int64_t id = 0;
  std::string name, label;
  double distance = 0;
  std::vector<double> level_distances;
  double spectrum_distance = 0;  // the global channels' part (spectrum and geodesic)
};

struct QueryResult {
  std::vector<QueryMatch> matches;
  int64_t vocabulary_id = 0;
  int candidates = 0;
  double seconds = 0;
  // A query by mesh: the faces it was compared with, and when it was simplified to the
  // collection's size first, its faces before (else 0).
  int query_faces = 0, query_simplified_from = 0;
};

struct CollectionStats {
  int64_t shapes = 0, labelled = 0, indexed = 0, database_bytes = 0;
  int vocabularies = 0;
  std::optional<VocabularyRecord> active;
  std::string index, defaults, features;
  std::string index_opened;  // how the served index was made: loaded (and what was applied), built
  CollectionResolution resolution;  // the indexed shapes' sizes (queries by mesh)
  double index_open_seconds = 0;
  int schema_version = 0;
};

struct CollectionEvaluation {
  RetrievalReport report;
  int shapes = 0;
  int64_t vocabulary_id = 0;
  double seconds = 0;
};

class Collection {
 public:
  static constexpr int kMaxTopK = 10000;
  static constexpr int kMaxEvaluatedShapes = 20000;  // evaluate(): N x N doubles (3.2 GB)

  // Opens (or creates) the database, loads the active vocabulary's pyramids and loads the
  // index file, bringing it up to date with the inserts and deletes since it was saved (a
  // kill -9 included), or builds it when there is no usable file. Throws Error(kIo) for an
  // unusable database and Error(kFailedPrecondition) when the database was made with other
  // feature options.
  Collection(const std::string& db_path, CollectionOptions options = {});
  ~Collection();

  // The feature options (describeFeatureOptions) the database at `db_path` was made with; ""
  // when it holds none yet or there is no file (none is created). Throws Error(kIo) for a
  // file that is not a usable database.
  static std::string storedFeatures(const std::string& db_path);

  // Long calls take a Cancellation: once it fires they stop (within about a second) with
  // Error(kCancelled), and nothing is stored.
  IngestResult ingest(const IngestInput& input, const Cancellation& cancel = {});
  QueryResult queryById(int64_t id, int top_k, bool exact = false);
  // A mesh with more than twice the faces of nine in ten of the collection's shapes, and more
  // eigenpairs by its vertex count than the median one, is simplified to the median face
  // count first (queryTargetFaces), unless `as_sent`. A mesh whose bytes are stored is ranked
  // by that shape's stored features.
  QueryResult queryByMesh(const std::string& bytes, const std::string& format, int top_k,
                          bool exact = false, bool as_sent = false,
                          const Cancellation& cancel = {});
  ShapeRecord get(int64_t id, bool with_mesh);
  std::vector<ShapeRecord> list(int64_t after_id, int page_size, const std::string& label,
                                int64_t* total);
  void remove(int64_t id);
  // Whether the shape has a histogram under the active vocabulary.
  bool hasHistogram(int64_t id) const;
  // Trains (or re-activates) a vocabulary. The new index is built off to the side (queries
  // are served from the old one meanwhile) before the vocabulary is committed, so a failure at
  // any step leaves the database and the served state as they were.
  VocabularyRecord train(const TrainParams& params, const Cancellation& cancel = {},
                         std::map<std::string, double>* seconds = nullptr);
  CollectionStats stats();
  CollectionEvaluation evaluate(const Cancellation& cancel = {});

  // A stored shape's mesh read back (as ingested) with its FSG descriptor.
  FsgShape fsgOf(int64_t id, const FsgOptions& options, int eigenpairs,
                 const Cancellation& cancel = {});

  // Writes the index file for the current state (also done after training, every
  // index_save_changes inserts and deletes, and on close). Queries go on meanwhile.
  void saveIndex();
  // From now on writes fail with Error(kUnavailable); reads keep working.
  void beginShutdown() { shutting_down_ = true; }
  const CollectionOptions& options() const { return options_; }

  // The pyramid of a shape's stored features under a vocabulary record.
  static Eigen::VectorXd pyramidOf(const ShapeFeatures& features, const VocabularyRecord& v);

 private:
  struct Entry {
    std::string name, label;
    int vertices = 0, faces = 0;  // as prepared
  };
  // What queries are served from: the active vocabulary, the names and labels of the shapes
  // with a histogram under it, and the index, which holds their pyramids and ranks them.
  struct State {
    std::optional<VocabularyRecord> active;
    std::map<int64_t, Entry> entries;
    std::unique_ptr<PyramidIndex> index;
    NeighbourScales scales;  // every indexed shape's nearest others (local scaling)
    std::vector<std::pair<int64_t, Neighbours>> computed;  // the lists not read from the store
    bool loaded_from_file = false;
    std::string opened;  // CollectionStats::index_opened
    double seconds = 0;
    int64_t unsaved = 0;  // changes applied on top of the file
  };
  // The indexed shapes' median vertex and face counts and the 90th percentile of their face
  // counts (caller holds a lock on state_), computed once after each change to entries_.
  CollectionResolution resolution() const;
  // Replaces the in-memory state with the store's active vocabulary (caller holds write_).
  void reloadState(bool try_index_file);
  // The state of a vocabulary, its pyramids and the shapes' names and labels; loads the
  // index file when asked and it matches (any unreadable file is rebuilt), else builds the
  // index. Changes nothing; may throw.
  State makeState(std::optional<VocabularyRecord> active, Pyramids pyramids,
                  const std::vector<ShapeRecord>& catalog, bool try_index_file);
  // Serves `state` from now on (caller holds write_). The state it replaces is freed on
  // return, outside the state lock. Does not throw.
  void installState(State state) noexcept;
  // saveIndex(), a failure only logged (the index file is a cache: the next start rebuilds).
  void saveIndexQuietly();
  // Names the database and vocabulary an index file belongs to.
  std::string indexTag(int64_t vocabulary_id);
  // After an insert or delete reached the index (caller holds write_): rebuilds it off to the
  // side when it has drifted (or should change kind), saves it every index_save_changes.
  void indexChanged();
  // Removes index temporary files left by a killed process.
  void removeStaleTemporaries() const;
  QueryResult rank(const PyramidRef& query, int64_t exclude, int top_k, bool exact) const;
  // (id, histogram distance) of the shapes a search for `pyramid` scores in `index`, `exclude`
  // left out: exact below the index's exact_below, else the index's candidates.
  Neighbours histogramDistances(const PyramidIndex& index, const PyramidRef& pyramid,
                                int64_t exclude) const;
  // Stores lists under the active vocabulary; a failure is only logged (they are recomputed
  // on the next start).
  void saveNeighboursQuietly(int64_t vocabulary_id,
                             const std::vector<std::pair<int64_t, Neighbours>>& lists);
  // The lists of `ids` from `scales_` (caller holds a lock on state_).
  std::vector<std::pair<int64_t, Neighbours>> listsOf(const std::vector<int64_t>& ids) const;
  void checkWritable() const;
  // The limits of client meshes (--max-mesh-mb, --max-vertices).
  ShapeLimits limits() const;

  CollectionOptions options_;
  std::string index_path_;
  std::unique_ptr<Store> store_;
  std::mutex write_;                 // serialises every change
  mutable std::shared_mutex state_;  // guards the members below
  std::optional<VocabularyRecord> active_;
  std::map<int64_t, Entry> entries_;     // every shape with a histogram under active_
  mutable std::mutex resolution_mutex_;  // resolution() of entries_, reset when they change
  mutable std::optional<CollectionResolution> resolution_;
  std::unique_ptr<PyramidIndex> index_;  // their pyramids
  NeighbourScales scales_;               // their nearest others (local scaling)
  std::string index_opened_;
  double index_open_seconds_ = 0;
  std::atomic<int64_t> unsaved_changes_{0};  // inserts and deletes since the index file
  std::atomic<bool> shutting_down_{false};
};

}  // namespace shape
