// The collection's durable state in one SQLite database (every sqlite3 call is in store.cpp).
//
// Tables (schema version kSchemaVersion, migrated forward on open):
//   shapes        mesh bytes, content hash, name, label, metadata, what the reader repaired
//   spectra       per shape: eigenvalues, φ_2, lumped mass (eigenvectors only on request) and
//                 the geodesic channel's magnitudes (NULL without them)
//   descriptors   per shape: the #V by d point signature the pipeline options describe
//   vocabularies  versioned; words, s, descriptor channels and every option that made them;
//                 at most one active
//   histograms    per (shape, vocabulary): the ISPM vector and the shape's nearest others
//                 by histogram distance (local scaling, retrieval/local_scale.h)
//   meta          key/value: the pipeline options of the database, a change counter, the
//                 database's random identity (store_id)
//
// Durability: WAL journal, synchronous=FULL, foreign keys on. Every public write is one
// transaction, so a write either is entirely on disk when the call returns or leaves nothing
// (a crash in between rolls back on the next open). Thread-safe: calls are serialised on one
// connection.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bof/pyramid.h"
#include "bof/vocabulary.h"
#include "retrieval/features.h"
#include "retrieval/local_scale.h"
#include "util/hash.h"

namespace shape {

struct StoredRepairs {
  int duplicate_vertices = 0, unreferenced_vertices = 0, degenerate_faces = 0, duplicate_faces = 0,
      components = 0, triangulated = 0;
};

// A shape as stored (without the numeric features).
struct ShapeRecord {
  int64_t id = 0;
  std::string name, label, format;
  std::map<std::string, std::string> metadata;
  std::string content_hash;  // hex FNV-1a 64 of the mesh bytes
  int vertices = 0, faces = 0;
  StoredRepairs repairs;
  int64_t mesh_bytes = 0;
  std::string mesh;        // the file; filled only when asked for
  std::string created_at;  // UTC ISO 8601
  int eigenpairs = 0;
  double max_residual = 0;
};

// A vocabulary with the coding and pyramid options its histograms were made with.
struct VocabularyRecord {
  int64_t id = 0;
  Vocabulary vocabulary;
  Coding coding = Coding::kSoft;
  PyramidOptions pyramid;
  bool area_weighted = false;
  std::string options;  // one-line description of every option (describeOptions)
  std::string created_at;
  bool active = false;
  int histograms = 0;  // shapes with a histogram under it
};

class Store {
 public:
  static constexpr int kSchemaVersion = 6;

  // Opens or creates the database and migrates it to kSchemaVersion. Throws Error(kIo) when
  // it cannot be opened, is not a database, or has a newer schema than this build knows.
  explicit Store(const std::string& path);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  const std::string& path() const { return path_; }
  int schemaVersion();
  // Increases with every committed change of shapes or vocabularies (stale-index check).
  int64_t generation();
  // A random identity given to the database when it is created (or first opened by a build
  // that knows it: the meta row is added on open). Index files name it, so a file is never
  // brought up to date from another database.
  std::string storeId();
  std::string meta(const std::string& key);  // "" when unset
  void setMeta(const std::string& key, const std::string& value);
  std::string integrityCheck();  // "ok" or SQLite's findings
  int64_t fileBytes();

  // --- shapes ---------------------------------------------------------------------------
  // The id of a stored shape with exactly these bytes, if any.
  std::optional<int64_t> findDuplicate(const std::string& mesh_bytes);
  // Inserts the shape, its features and (when given) its histogram under `vocabulary_id`,
  // in one transaction. When identical bytes are already stored nothing is written and the
  // existing id is returned with *duplicate = true.
  int64_t insertShape(const ShapeRecord& shape, const std::string& mesh_bytes,
                      const ShapeFeatures& features, int64_t vocabulary_id,
                      const Eigen::VectorXd* histogram, bool* duplicate);
  ShapeRecord getShape(int64_t id, bool with_mesh);  // Error(kNotFound) for an unknown id
  std::vector<ShapeRecord> listShapes(int64_t after_id, int limit, const std::string& label,
                                      int64_t* total);
  void deleteShape(int64_t id);  // Error(kNotFound); cascades
  int64_t countShapes();
  int64_t countLabelled();
  // Every shape's features, by increasing id (ids returned alongside).
  std::vector<std::pair<int64_t, ShapeFeatures>> loadFeatures(
      const std::vector<int64_t>& only = {});
  // Ids of shapes with no histogram under the vocabulary.
  std::vector<int64_t> shapesWithoutHistogram(int64_t vocabulary_id);

  // --- vocabularies and histograms ------------------------------------------------------
  // Stores a vocabulary and its histograms; when `activate`, it becomes the active one.
  // One transaction. Returns the new id.
  int64_t insertVocabulary(const VocabularyRecord& vocabulary,
                           const std::vector<std::pair<int64_t, Eigen::VectorXd>>& histograms,
                           bool activate);
  // Adds histograms under an existing vocabulary and makes it active, in one transaction.
  void activateVocabulary(int64_t id,
                          const std::vector<std::pair<int64_t, Eigen::VectorXd>>& histograms);
  std::optional<VocabularyRecord> activeVocabulary();
  VocabularyRecord getVocabulary(int64_t id);  // Error(kNotFound)
  int countVocabularies();
  // (shape id, histogram) under the vocabulary, by increasing shape id.
  std::vector<std::pair<int64_t, Eigen::VectorXd>> histograms(int64_t vocabulary_id);
  // The stored nearest-others lists under the vocabulary (shapes without one are left out),
  // by increasing shape id.
  std::vector<std::pair<int64_t, Neighbours>> histogramNeighbours(int64_t vocabulary_id);
  // Replaces the lists of these shapes' histograms under the vocabulary, in one transaction
  // (a shape without a histogram there is skipped). Not a change of the collection: the
  // change counter stays.
  void setHistogramNeighbours(int64_t vocabulary_id,
                              const std::vector<std::pair<int64_t, Neighbours>>& lists);
  // For the catalog: id, name, label, content hash, vertices and faces of every shape, by
  // increasing id.
  std::vector<ShapeRecord> catalog();

  // Bulk insertion of synthetic shapes for benchmarks: rows with the given histograms under
  // `vocabulary_id` and placeholder meshes, in one transaction.
  void insertSyntheticShapes(const std::vector<std::pair<std::string, Eigen::VectorXd>>& named,
                             int64_t vocabulary_id);

 private:
  struct Impl;
  std::string path_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shape
