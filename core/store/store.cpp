#include "store/store.h"

#include <sqlite3.h>

#include <cstring>
#include <ctime>
#include <filesystem>
#include <mutex>
#include <random>
#include <sstream>

#include "util/error.h"
#include "util/hash.h"

namespace shape {
namespace {

// Migration i takes a database from user_version i to i + 1. Never edit a released step;
// append a new one and raise kSchemaVersion.
const char* const kMigrations[] = {
    // 0 -> 1: the collection.
    R"sql(
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE shapes (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL,
  label TEXT NOT NULL DEFAULT '',
  metadata TEXT NOT NULL DEFAULT '',
  format TEXT NOT NULL,
  content_hash TEXT NOT NULL,
  mesh BLOB NOT NULL,
  vertices INTEGER NOT NULL,
  faces INTEGER NOT NULL,
  repairs TEXT NOT NULL DEFAULT '',
  created_at TEXT NOT NULL);
CREATE INDEX shapes_content_hash ON shapes(content_hash);
CREATE TABLE spectra (
  shape_id INTEGER PRIMARY KEY REFERENCES shapes(id) ON DELETE CASCADE,
  k INTEGER NOT NULL,
  n INTEGER NOT NULL,
  eigenvalues BLOB NOT NULL,
  phi2 BLOB NOT NULL,
  mass BLOB NOT NULL,
  vectors BLOB,
  max_residual REAL NOT NULL);
CREATE TABLE descriptors (
  shape_id INTEGER PRIMARY KEY REFERENCES shapes(id) ON DELETE CASCADE,
  rows INTEGER NOT NULL,
  cols INTEGER NOT NULL,
  data BLOB NOT NULL);
CREATE TABLE vocabularies (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  created_at TEXT NOT NULL,
  size INTEGER NOT NULL,
  dim INTEGER NOT NULL,
  s REAL NOT NULL,
  samples INTEGER NOT NULL,
  inertia REAL NOT NULL,
  restarts INTEGER NOT NULL,
  max_iterations INTEGER NOT NULL,
  max_samples INTEGER NOT NULL,
  seed INTEGER NOT NULL,
  normalize_rows INTEGER NOT NULL,
  descriptor TEXT NOT NULL,
  words BLOB NOT NULL,
  active INTEGER NOT NULL DEFAULT 0);
CREATE TABLE histograms (
  shape_id INTEGER NOT NULL REFERENCES shapes(id) ON DELETE CASCADE,
  vocabulary_id INTEGER NOT NULL REFERENCES vocabularies(id) ON DELETE CASCADE,
  data BLOB NOT NULL,
  PRIMARY KEY (shape_id, vocabulary_id));
)sql",
    // 1 -> 2: vocabularies record how their histograms are made; labels are searchable.
    R"sql(
ALTER TABLE vocabularies ADD COLUMN coding TEXT NOT NULL DEFAULT 'soft';
ALTER TABLE vocabularies ADD COLUMN levels INTEGER NOT NULL DEFAULT 0;
ALTER TABLE vocabularies ADD COLUMN combine TEXT NOT NULL DEFAULT 'spm';
ALTER TABLE vocabularies ADD COLUMN distance TEXT NOT NULL DEFAULT 'l2';
ALTER TABLE vocabularies ADD COLUMN area_weighted INTEGER NOT NULL DEFAULT 0;
ALTER TABLE vocabularies ADD COLUMN options TEXT NOT NULL DEFAULT '';
CREATE INDEX shapes_label ON shapes(label);
CREATE INDEX histograms_vocabulary ON histograms(vocabulary_id, shape_id);
)sql",
    // 2 -> 3: vocabularies of several fused descriptor channels (empty: one channel).
    R"sql(
ALTER TABLE vocabularies ADD COLUMN channels TEXT NOT NULL DEFAULT '';
)sql",
    // 3 -> 4: the spectrum channel (0 terms: none, as every vocabulary made before it).
    R"sql(
ALTER TABLE vocabularies ADD COLUMN spectrum INTEGER NOT NULL DEFAULT 0;
ALTER TABLE vocabularies ADD COLUMN spectrum_weight REAL NOT NULL DEFAULT 1;
)sql",
    // 4 -> 5: each histogram's nearest others under its vocabulary (local scaling; NULL:
    // not computed yet).
    R"sql(
ALTER TABLE histograms ADD COLUMN neighbours BLOB;
)sql",
    // 5 -> 6: the geodesic channel (NULL magnitudes and 0 terms: none, as before it).
    R"sql(
ALTER TABLE spectra ADD COLUMN geodesic BLOB;
ALTER TABLE vocabularies ADD COLUMN geodesic INTEGER NOT NULL DEFAULT 0;
ALTER TABLE vocabularies ADD COLUMN geodesic_weight REAL NOT NULL DEFAULT 1;
)sql",
};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == Store::kSchemaVersion);

std::string nowUtc() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Blobs are raw little-endian doubles (x86-64 and aarch64 are both little-endian).
std::string toBlob(const double* data, size_t count) {
  return std::string(reinterpret_cast<const char*>(data), count * sizeof(double));
}

// Metadata and repairs are stored as "key=value" lines with \n and = escaped.
std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\\')
      out += "\\\\";
    else if (c == '\n')
      out += "\\n";
    else if (c == '=')
      out += "\\e";
    else
      out += c;
  }
  return out;
}
std::string unescape(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\' && i + 1 < s.size()) {
      const char n = s[++i];
      out += n == 'n' ? '\n' : n == 'e' ? '=' : n;
    } else {
      out += s[i];
    }
  }
  return out;
}
std::string encodeMap(const std::map<std::string, std::string>& m) {
  std::string out;
  for (const auto& [k, v] : m) out += escape(k) + "=" + escape(v) + "\n";
  return out;
}
std::map<std::string, std::string> decodeMap(const std::string& s) {
  std::map<std::string, std::string> m;
  std::istringstream in(s);
  std::string line;
  while (std::getline(in, line)) {
    const size_t eq = line.find('=');
    if (eq != std::string::npos) m[unescape(line.substr(0, eq))] = unescape(line.substr(eq + 1));
  }
  return m;
}
std::string encodeRepairs(const StoredRepairs& r) {
  std::ostringstream s;
  s << r.duplicate_vertices << " " << r.unreferenced_vertices << " " << r.degenerate_faces << " "
    << r.duplicate_faces << " " << r.components << " " << r.triangulated;
  return s.str();
}
StoredRepairs decodeRepairs(const std::string& text) {
  StoredRepairs r;
  std::istringstream s(text);
  s >> r.duplicate_vertices >> r.unreferenced_vertices >> r.degenerate_faces >> r.duplicate_faces >>
      r.components >> r.triangulated;
  return r;
}

}  // namespace

// A prepared statement with checked binds; steps throw Error(kIo) with SQLite's message.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK)
      throw Error(ErrorCode::kIo, std::string("database: ") + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement& bind(int i, int64_t v) {
    check(sqlite3_bind_int64(stmt_, i, v));
    return *this;
  }
  Statement& bind(int i, int v) { return bind(i, static_cast<int64_t>(v)); }
  Statement& bind(int i, double v) {
    check(sqlite3_bind_double(stmt_, i, v));
    return *this;
  }
  Statement& bind(int i, const std::string& v) {
    check(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
    return *this;
  }
  Statement& blob(int i, const std::string& v) {
    check(sqlite3_bind_blob64(stmt_, i, v.data(), v.size(), SQLITE_TRANSIENT));
    return *this;
  }
  Statement& null(int i) {
    check(sqlite3_bind_null(stmt_, i));
    return *this;
  }
  // True while there is a row.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw Error(rc == SQLITE_FULL ? ErrorCode::kResourceExhausted : ErrorCode::kIo,
                std::string("database: ") + sqlite3_errmsg(db_));
  }
  void run() { step(); }
  // Ready to bind and step again (bindings are replaced by the next binds).
  void reset() { sqlite3_reset(stmt_); }
  int64_t i64(int c) { return sqlite3_column_int64(stmt_, c); }
  int i32(int c) { return sqlite3_column_int(stmt_, c); }
  double f64(int c) { return sqlite3_column_double(stmt_, c); }
  std::string text(int c) {
    const auto* p = sqlite3_column_text(stmt_, c);
    return p ? std::string(reinterpret_cast<const char*>(p),
                           static_cast<size_t>(sqlite3_column_bytes(stmt_, c)))
             : std::string();
  }
  std::string bytes(int c) {
    const void* p = sqlite3_column_blob(stmt_, c);
    return p ? std::string(static_cast<const char*>(p),
                           static_cast<size_t>(sqlite3_column_bytes(stmt_, c)))
             : std::string();
  }
  bool isNull(int c) { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
  Eigen::VectorXd vector(int c) {
    const int n = sqlite3_column_bytes(stmt_, c) / static_cast<int>(sizeof(double));
    Eigen::VectorXd v(n);
    if (n) std::memcpy(v.data(), sqlite3_column_blob(stmt_, c), n * sizeof(double));
    return v;
  }
  Eigen::MatrixXd matrix(int c, int rows, int cols) {
    Eigen::MatrixXd m(rows, cols);
    if (sqlite3_column_bytes(stmt_, c) != static_cast<int>(rows * cols * sizeof(double)))
      throw Error(ErrorCode::kIo, "database: a stored matrix has the wrong size (corrupt row)");
    if (rows > 0 && cols > 0)
      std::memcpy(m.data(), sqlite3_column_blob(stmt_, c), rows * cols * sizeof(double));
    return m;
  }

 private:
  void check(int rc) {
    if (rc != SQLITE_OK)
      throw Error(ErrorCode::kIo, std::string("database: ") + sqlite3_errmsg(db_));
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

struct Store::Impl {
  sqlite3* db = nullptr;
  std::mutex mutex;

  void exec(const char* sql) {
    char* msg = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &msg) != SQLITE_OK) {
      std::string m = msg ? msg : sqlite3_errmsg(db);
      sqlite3_free(msg);
      throw Error(ErrorCode::kIo, "database: " + m);
    }
  }
  // BEGIN IMMEDIATE ... COMMIT, rolled back when the body throws.
  template <class F>
  auto transaction(F&& body) {
    exec("BEGIN IMMEDIATE");
    try {
      if constexpr (std::is_void_v<decltype(body())>) {
        body();
        exec("COMMIT");
      } else {
        auto r = body();
        exec("COMMIT");
        return r;
      }
    } catch (...) {
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }
  // The id of a stored shape with exactly these bytes (hash first, then the bytes).
  std::optional<int64_t> duplicateOf(const std::string& mesh_bytes) {
    Statement st(db, "SELECT id, mesh FROM shapes WHERE content_hash = ? ORDER BY id");
    st.bind(1, contentHash(mesh_bytes));
    while (st.step())
      if (st.bytes(1) == mesh_bytes) return st.i64(0);
    return std::nullopt;
  }
  void bumpGeneration() {
    exec(
        "INSERT INTO meta(key, value) VALUES('generation', '1') ON CONFLICT(key) DO UPDATE "
        "SET value = CAST(value AS INTEGER) + 1");
  }
  void insertHistograms(int64_t vocabulary_id,
                        const std::vector<std::pair<int64_t, Eigen::VectorXd>>& histograms) {
    Statement st(db,
                 "INSERT OR REPLACE INTO histograms(shape_id, vocabulary_id, data) VALUES(?,?,?)");
    for (const auto& [id, h] : histograms) {
      st.reset();
      st.bind(1, id).bind(2, vocabulary_id).blob(3, toBlob(h.data(), h.size())).run();
    }
  }
};

Store::Store(const std::string& path) : path_(path), impl_(std::make_unique<Impl>()) {
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent))
    throw Error(ErrorCode::kIo, "database folder '" + parent.string() + "' does not exist");
  if (sqlite3_open_v2(path.c_str(), &impl_->db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    const std::string msg = impl_->db ? sqlite3_errmsg(impl_->db) : "out of memory";
    sqlite3_close(impl_->db);
    throw Error(ErrorCode::kIo, "cannot open database '" + path + "': " + msg);
  }
  try {
    sqlite3_busy_timeout(impl_->db, 10000);
    impl_->exec("PRAGMA journal_mode=WAL");
    impl_->exec("PRAGMA synchronous=FULL");
    impl_->exec("PRAGMA foreign_keys=ON");
    const int version = schemaVersion();
    if (version > kSchemaVersion)
      throw Error(ErrorCode::kIo, "database '" + path + "' has schema version " +
                                      std::to_string(version) + ", newer than this server's " +
                                      std::to_string(kSchemaVersion) + ": upgrade the server");
    for (int v = version; v < kSchemaVersion; ++v) {
      impl_->transaction([&] {
        impl_->exec(kMigrations[v]);
        impl_->exec(("PRAGMA user_version=" + std::to_string(v + 1)).c_str());
      });
    }
    // Not a schema change: a database made before store ids gets one on its first open.
    std::random_device entropy;
    std::ostringstream id;
    id << std::hex;
    for (int i = 0; i < 4; ++i) id << entropy();
    Statement st(impl_->db, "INSERT OR IGNORE INTO meta(key, value) VALUES('store_id', ?)");
    st.bind(1, id.str()).run();
  } catch (const Error& e) {
    sqlite3_close(impl_->db);
    impl_->db = nullptr;
    throw Error(ErrorCode::kIo, std::string(e.what()).rfind("database '", 0) == 0
                                    ? e.what()
                                    : "database '" + path + "': " + e.what());
  }
}

Store::~Store() {
  if (impl_ && impl_->db) sqlite3_close(impl_->db);
}

int Store::schemaVersion() {
  Statement st(impl_->db, "PRAGMA user_version");
  return st.step() ? st.i32(0) : 0;
}

int64_t Store::generation() {
  const std::string g = meta("generation");
  return g.empty() ? 0 : std::stoll(g);
}

std::string Store::storeId() { return meta("store_id"); }

std::string Store::meta(const std::string& key) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db, "SELECT value FROM meta WHERE key = ?");
  st.bind(1, key);
  return st.step() ? st.text(0) : std::string();
}

void Store::setMeta(const std::string& key, const std::string& value) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db,
               "INSERT INTO meta(key, value) VALUES(?, ?) ON CONFLICT(key) DO UPDATE SET value = "
               "excluded.value");
  st.bind(1, key).bind(2, value).run();
}

std::string Store::integrityCheck() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db, "PRAGMA integrity_check");
  std::string out;
  while (st.step()) out += (out.empty() ? "" : "; ") + st.text(0);
  return out;
}

int64_t Store::fileBytes() {
  std::error_code ec;
  int64_t total = 0;
  for (const char* suffix : {"", "-wal"}) {
    const auto n = std::filesystem::file_size(path_ + suffix, ec);
    if (!ec) total += static_cast<int64_t>(n);
  }
  return total;
}

std::optional<int64_t> Store::findDuplicate(const std::string& mesh_bytes) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->duplicateOf(mesh_bytes);
}

int64_t Store::insertShape(const ShapeRecord& shape, const std::string& mesh_bytes,
                           const ShapeFeatures& f, int64_t vocabulary_id,
                           const Eigen::VectorXd* histogram, bool* duplicate) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->transaction([&]() -> int64_t {
    if (const auto existing = impl_->duplicateOf(mesh_bytes)) {
      if (duplicate) *duplicate = true;
      return *existing;
    }
    const std::string hash = contentHash(mesh_bytes);
    if (duplicate) *duplicate = false;
    Statement ins(impl_->db,
                  "INSERT INTO shapes(name, label, metadata, format, content_hash, mesh, "
                  "vertices, faces, repairs, created_at) VALUES(?,?,?,?,?,?,?,?,?,?)");
    ins.bind(1, shape.name)
        .bind(2, shape.label)
        .bind(3, encodeMap(shape.metadata))
        .bind(4, shape.format)
        .bind(5, hash)
        .blob(6, mesh_bytes)
        .bind(7, shape.vertices)
        .bind(8, shape.faces)
        .bind(9, encodeRepairs(shape.repairs))
        .bind(10, nowUtc())
        .run();
    const int64_t id = sqlite3_last_insert_rowid(impl_->db);
    Statement sp(impl_->db,
                 "INSERT INTO spectra(shape_id, k, n, eigenvalues, phi2, mass, vectors, "
                 "max_residual, geodesic) VALUES(?,?,?,?,?,?,?,?,?)");
    sp.bind(1, id)
        .bind(2, static_cast<int>(f.eigenvalues.size()))
        .bind(3, static_cast<int>(f.phi2.size()))
        .blob(4, toBlob(f.eigenvalues.data(), f.eigenvalues.size()))
        .blob(5, toBlob(f.phi2.data(), f.phi2.size()))
        .blob(6, toBlob(f.mass.data(), f.mass.size()));
    if (f.vectors.size())
      sp.blob(7, toBlob(f.vectors.data(), f.vectors.size()));
    else
      sp.null(7);
    sp.bind(8, f.max_residual);
    if (f.geodesic.size())
      sp.blob(9, toBlob(f.geodesic.data(), f.geodesic.size()));
    else
      sp.null(9);
    sp.run();
    Statement de(impl_->db, "INSERT INTO descriptors(shape_id, rows, cols, data) VALUES(?,?,?,?)");
    de.bind(1, id)
        .bind(2, static_cast<int>(f.descriptor.rows()))
        .bind(3, static_cast<int>(f.descriptor.cols()))
        .blob(4, toBlob(f.descriptor.data(), f.descriptor.size()))
        .run();
    if (histogram && vocabulary_id > 0) impl_->insertHistograms(vocabulary_id, {{id, *histogram}});
    impl_->bumpGeneration();
    return id;
  });
}

namespace {
constexpr const char* kShapeColumns =
    "s.id, s.name, s.label, s.metadata, s.format, s.content_hash, s.vertices, s.faces, "
    "s.repairs, length(s.mesh), s.created_at, COALESCE(p.k, 0), COALESCE(p.max_residual, 0)";

ShapeRecord readShape(Statement& st) {
  ShapeRecord r;
  r.id = st.i64(0);
  r.name = st.text(1);
  r.label = st.text(2);
  r.metadata = decodeMap(st.text(3));
  r.format = st.text(4);
  r.content_hash = st.text(5);
  r.vertices = st.i32(6);
  r.faces = st.i32(7);
  r.repairs = decodeRepairs(st.text(8));
  r.mesh_bytes = st.i64(9);
  r.created_at = st.text(10);
  r.eigenpairs = st.i32(11);
  r.max_residual = st.f64(12);
  return r;
}
}  // namespace

ShapeRecord Store::getShape(int64_t id, bool with_mesh) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const std::string sql = std::string("SELECT ") + kShapeColumns + (with_mesh ? ", s.mesh" : "") +
                          " FROM shapes s LEFT JOIN spectra p ON p.shape_id = s.id WHERE s.id = ?";
  Statement st(impl_->db, sql.c_str());
  st.bind(1, id);
  if (!st.step()) throw Error(ErrorCode::kNotFound, "no shape with id " + std::to_string(id));
  ShapeRecord r = readShape(st);
  if (with_mesh) r.mesh = st.bytes(13);
  return r;
}

std::vector<ShapeRecord> Store::listShapes(int64_t after_id, int limit, const std::string& label,
                                           int64_t* total) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const std::string filter = label.empty() ? "" : " AND s.label = ?2";
  const std::string sql =
      std::string("SELECT ") + kShapeColumns +
      " FROM shapes s LEFT JOIN spectra p ON p.shape_id = s.id WHERE s.id > ?1" + filter +
      " ORDER BY s.id LIMIT ?3";
  Statement st(impl_->db, sql.c_str());
  st.bind(1, after_id).bind(3, limit);
  if (!label.empty()) st.bind(2, label);
  std::vector<ShapeRecord> out;
  while (st.step()) out.push_back(readShape(st));
  if (total) {
    Statement c(impl_->db, label.empty() ? "SELECT COUNT(*) FROM shapes"
                                         : "SELECT COUNT(*) FROM shapes WHERE label = ?");
    if (!label.empty()) c.bind(1, label);
    *total = c.step() ? c.i64(0) : 0;
  }
  return out;
}

void Store::deleteShape(int64_t id) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->transaction([&] {
    Statement st(impl_->db, "DELETE FROM shapes WHERE id = ?");
    st.bind(1, id).run();
    if (sqlite3_changes(impl_->db) == 0)
      throw Error(ErrorCode::kNotFound, "no shape with id " + std::to_string(id));
    impl_->bumpGeneration();
  });
}

int64_t Store::countShapes() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db, "SELECT COUNT(*) FROM shapes");
  return st.step() ? st.i64(0) : 0;
}

int64_t Store::countLabelled() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db, "SELECT COUNT(*) FROM shapes WHERE label <> ''");
  return st.step() ? st.i64(0) : 0;
}

std::vector<std::pair<int64_t, ShapeFeatures>> Store::loadFeatures(
    const std::vector<int64_t>& only) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(
      impl_->db,
      "SELECT s.id, p.eigenvalues, p.phi2, p.mass, p.max_residual, d.rows, d.cols, d.data, "
      "p.geodesic "
      "FROM shapes s JOIN spectra p ON p.shape_id = s.id JOIN descriptors d ON "
      "d.shape_id = s.id ORDER BY s.id");
  std::vector<std::pair<int64_t, ShapeFeatures>> out;
  size_t next = 0;
  while (st.step()) {
    const int64_t id = st.i64(0);
    if (!only.empty()) {
      while (next < only.size() && only[next] < id) ++next;
      if (next >= only.size()) break;
      if (only[next] != id) continue;
    }
    ShapeFeatures f;
    f.eigenvalues = st.vector(1);
    f.phi2 = st.vector(2);
    f.mass = st.vector(3);
    f.max_residual = st.f64(4);
    f.descriptor = st.matrix(7, st.i32(5), st.i32(6));
    f.geodesic = st.vector(8);  // empty when NULL
    out.emplace_back(id, std::move(f));
  }
  return out;
}

std::vector<int64_t> Store::shapesWithoutHistogram(int64_t vocabulary_id) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db,
               "SELECT id FROM shapes WHERE id NOT IN (SELECT shape_id FROM histograms WHERE "
               "vocabulary_id = ?) ORDER BY id");
  st.bind(1, vocabulary_id);
  std::vector<int64_t> out;
  while (st.step()) out.push_back(st.i64(0));
  return out;
}

int64_t Store::insertVocabulary(const VocabularyRecord& v,
                                const std::vector<std::pair<int64_t, Eigen::VectorXd>>& histograms,
                                bool activate) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->transaction([&]() -> int64_t {
    const Vocabulary& w = v.vocabulary;
    Statement st(impl_->db,
                 "INSERT INTO vocabularies(created_at, size, dim, s, samples, inertia, restarts, "
                 "max_iterations, max_samples, seed, normalize_rows, descriptor, words, active, "
                 "coding, levels, combine, distance, area_weighted, options, channels, "
                 "spectrum, spectrum_weight, geodesic, geodesic_weight) "
                 "VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,0,?,?,?,?,?,?,?,?,?,?,?)");
    st.bind(1, nowUtc())
        .bind(2, w.size())
        .bind(3, w.dimension())
        .bind(4, w.s)
        .bind(5, w.samples)
        .bind(6, w.inertia)
        .bind(7, w.options.restarts)
        .bind(8, w.options.max_iterations)
        .bind(9, w.options.max_samples)
        .bind(10, static_cast<int64_t>(w.options.seed))
        .bind(11, w.options.normalize_rows ? 1 : 0)
        .bind(12, w.descriptor)
        .blob(13, toBlob(w.words.data(), w.words.size()))
        .bind(14, std::string(codingName(v.coding)))
        .bind(15, v.pyramid.levels)
        .bind(16, std::string(combineName(v.pyramid.combine)))
        .bind(17, std::string(histogramDistanceName(v.pyramid.distance)))
        .bind(18, v.area_weighted ? 1 : 0)
        .bind(19, v.options)
        .bind(20, channelsToString(w.channels))
        .bind(21, v.pyramid.spectrum)
        .bind(22, w.spectrum_weight)
        .bind(23, v.pyramid.geodesic)
        .bind(24, w.geodesic_weight)
        .run();
    const int64_t id = sqlite3_last_insert_rowid(impl_->db);
    impl_->insertHistograms(id, histograms);
    if (activate) {
      Statement a(impl_->db, "UPDATE vocabularies SET active = (id = ?)");
      a.bind(1, id).run();
    }
    impl_->bumpGeneration();
    return id;
  });
}

void Store::activateVocabulary(int64_t id,
                               const std::vector<std::pair<int64_t, Eigen::VectorXd>>& histograms) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->transaction([&] {
    Statement c(impl_->db, "SELECT 1 FROM vocabularies WHERE id = ?");
    c.bind(1, id);
    if (!c.step()) throw Error(ErrorCode::kNotFound, "no vocabulary with id " + std::to_string(id));
    impl_->insertHistograms(id, histograms);
    Statement a(impl_->db, "UPDATE vocabularies SET active = (id = ?)");
    a.bind(1, id).run();
    impl_->bumpGeneration();
  });
}

namespace {
constexpr const char* kVocabularyColumns =
    "v.id, v.created_at, v.size, v.dim, v.s, v.samples, v.inertia, v.restarts, "
    "v.max_iterations, v.max_samples, v.seed, v.normalize_rows, v.descriptor, v.words, v.active, "
    "v.coding, v.levels, v.combine, v.distance, v.area_weighted, v.options, "
    "(SELECT COUNT(*) FROM histograms h WHERE h.vocabulary_id = v.id), v.channels, v.spectrum, "
    "v.spectrum_weight, v.geodesic, v.geodesic_weight";

VocabularyRecord readVocabulary(Statement& st) {
  VocabularyRecord r;
  r.id = st.i64(0);
  r.created_at = st.text(1);
  Vocabulary& w = r.vocabulary;
  const int size = st.i32(2), dim = st.i32(3);
  w.s = st.f64(4);
  w.samples = st.i32(5);
  w.inertia = st.f64(6);
  w.options.size = size;
  w.options.restarts = st.i32(7);
  w.options.max_iterations = st.i32(8);
  w.options.max_samples = st.i32(9);
  w.options.seed = static_cast<unsigned>(st.i64(10));
  w.options.normalize_rows = st.i32(11) != 0;
  w.descriptor = st.text(12);
  w.words = st.matrix(13, size, dim);
  r.active = st.i32(14) != 0;
  r.coding = parseCoding(st.text(15));
  r.pyramid.levels = st.i32(16);
  r.pyramid.combine = parseCombine(st.text(17));
  r.pyramid.distance = parseHistogramDistance(st.text(18));
  r.area_weighted = st.i32(19) != 0;
  r.options = st.text(20);
  r.histograms = st.i32(21);
  w.channels = channelsFromString(st.text(22));
  if (!w.channels.empty()) w.options.size = w.channels[0].words;
  r.pyramid.spectrum = st.i32(23);
  w.spectrum_weight = st.f64(24);
  r.pyramid.geodesic = st.i32(25);
  w.geodesic_weight = st.f64(26);
  return r;
}
}  // namespace

std::optional<VocabularyRecord> Store::activeVocabulary() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const std::string sql =
      std::string("SELECT ") + kVocabularyColumns + " FROM vocabularies v WHERE v.active = 1";
  Statement st(impl_->db, sql.c_str());
  if (!st.step()) return std::nullopt;
  return readVocabulary(st);
}

VocabularyRecord Store::getVocabulary(int64_t id) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const std::string sql =
      std::string("SELECT ") + kVocabularyColumns + " FROM vocabularies v WHERE v.id = ?";
  Statement st(impl_->db, sql.c_str());
  st.bind(1, id);
  if (!st.step()) throw Error(ErrorCode::kNotFound, "no vocabulary with id " + std::to_string(id));
  return readVocabulary(st);
}

int Store::countVocabularies() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db, "SELECT COUNT(*) FROM vocabularies");
  return st.step() ? st.i32(0) : 0;
}

std::vector<std::pair<int64_t, Eigen::VectorXd>> Store::histograms(int64_t vocabulary_id) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db,
               "SELECT shape_id, data FROM histograms WHERE vocabulary_id = ? ORDER BY shape_id");
  st.bind(1, vocabulary_id);
  std::vector<std::pair<int64_t, Eigen::VectorXd>> out;
  while (st.step()) out.emplace_back(st.i64(0), st.vector(1));
  return out;
}

std::vector<std::pair<int64_t, Neighbours>> Store::histogramNeighbours(int64_t vocabulary_id) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db,
               "SELECT shape_id, neighbours FROM histograms WHERE vocabulary_id = ? AND "
               "neighbours IS NOT NULL ORDER BY shape_id");
  st.bind(1, vocabulary_id);
  std::vector<std::pair<int64_t, Neighbours>> out;
  constexpr size_t kPair = sizeof(int64_t) + sizeof(double);
  while (st.step()) {
    const std::string b = st.bytes(1);
    if (b.size() % kPair != 0) continue;  // not this code's: recomputed by the caller
    Neighbours list(b.size() / kPair);
    for (size_t i = 0; i < list.size(); ++i) {
      std::memcpy(&list[i].first, b.data() + i * kPair, sizeof(int64_t));
      std::memcpy(&list[i].second, b.data() + i * kPair + sizeof(int64_t), sizeof(double));
    }
    out.emplace_back(st.i64(0), std::move(list));
  }
  return out;
}

void Store::setHistogramNeighbours(int64_t vocabulary_id,
                                   const std::vector<std::pair<int64_t, Neighbours>>& lists) {
  if (lists.empty()) return;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->transaction([&] {
    Statement up(impl_->db,
                 "UPDATE histograms SET neighbours = ? WHERE shape_id = ? AND vocabulary_id = ?");
    std::string b;
    for (const auto& [id, list] : lists) {
      b.resize(list.size() * (sizeof(int64_t) + sizeof(double)));
      for (size_t i = 0; i < list.size(); ++i) {
        char* at = b.data() + i * (sizeof(int64_t) + sizeof(double));
        std::memcpy(at, &list[i].first, sizeof(int64_t));
        std::memcpy(at + sizeof(int64_t), &list[i].second, sizeof(double));
      }
      up.reset();
      up.blob(1, b).bind(2, id).bind(3, vocabulary_id).run();
    }
  });
}

std::vector<ShapeRecord> Store::catalog() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Statement st(impl_->db,
               "SELECT id, name, label, content_hash, vertices, faces FROM shapes ORDER BY id");
  std::vector<ShapeRecord> out;
  while (st.step()) {
    ShapeRecord r;
    r.id = st.i64(0);
    r.name = st.text(1);
    r.label = st.text(2);
    r.content_hash = st.text(3);
    r.vertices = st.i32(4);
    r.faces = st.i32(5);
    out.push_back(std::move(r));
  }
  return out;
}

void Store::insertSyntheticShapes(const std::vector<std::pair<std::string, Eigen::VectorXd>>& named,
                                  int64_t vocabulary_id) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->transaction([&] {
    Statement ins(impl_->db,
                  "INSERT INTO shapes(name, label, metadata, format, content_hash, mesh, "
                  "vertices, faces, repairs, created_at) VALUES(?, '', 'synthetic=1\n', 'off', ?, "
                  "?, 0, 0, '', ?)");
    Statement h(impl_->db, "INSERT INTO histograms(shape_id, vocabulary_id, data) VALUES(?,?,?)");
    const std::string now = nowUtc();
    for (const auto& [name, histogram] : named) {
      ins.reset();
      const std::string placeholder = "synthetic " + name;
      ins.bind(1, name).bind(2, contentHash(placeholder)).blob(3, placeholder).bind(4, now).run();
      h.reset();
      h.bind(1, static_cast<int64_t>(sqlite3_last_insert_rowid(impl_->db)))
          .bind(2, vocabulary_id)
          .blob(3, toBlob(histogram.data(), histogram.size()))
          .run();
    }
    impl_->bumpGeneration();
  });
}

}  // namespace shape
