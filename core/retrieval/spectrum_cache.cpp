#include "retrieval/spectrum_cache.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "util/hash.h"

namespace fs = std::filesystem;

namespace shape {
namespace {

constexpr char kMagic[8] = {'S', 'H', 'P', 'E', 'I', 'G', '0', '1'};
constexpr char kVectorMagic[8] = {'S', 'H', 'P', 'V', 'E', 'C', '0', '1'};

// Writes `name` in `dir` through a temporary file renamed over it; any failure leaves nothing
// (a cache is an optimisation, never a reason to fail).
template <typename Write>
void writeAtomically(const std::string& dir, const std::string& name, Write write) {
  if (dir.empty()) return;
  std::error_code ec;
  fs::create_directories(dir, ec);
  std::random_device rd;
  const fs::path final_path = fs::path(dir) / name;
  const fs::path tmp = fs::path(dir) / (name + ".tmp" + std::to_string(rd()));
  {
    std::ofstream o(tmp, std::ios::binary);
    if (!o) return;
    write(o);
    if (!o) {
      o.close();
      fs::remove(tmp, ec);
      return;
    }
  }
  fs::rename(tmp, final_path, ec);
  if (ec) fs::remove(tmp, ec);
}

}  // namespace

SpectrumCache::SpectrumCache(std::string dir) : dir_(std::move(dir)) {}

std::string SpectrumCache::defaultDir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x)
    return (fs::path(x) / "shape-retrieval").string();
  if (const char* h = std::getenv("HOME"); h && *h)
    return (fs::path(h) / ".cache" / "shape-retrieval").string();
  return "";
}

std::string SpectrumCache::key(const std::string& bytes, const PrepareOptions& p,
                               const EigenOptions& e, const std::string& count_rule) {
  std::ostringstream opts;
  opts.precision(17);
  // v2: decimation that refuses collapses turning a face by more than 45° (v1 spectra of
  // undecimated meshes are unchanged).
  opts << (p.target_faces > 0 ? "v2" : "v1") << "|faces=" << p.target_faces
       << "|norm=" << p.normalize_area << "|k=" << e.k << "|mass=" << static_cast<int>(e.mass)
       << "|shift=" << e.shift << "|solver=" << static_cast<int>(e.solver)
       << "|block=" << e.block_size << "|ncv=" << e.ncv << "|tol=" << e.tolerance
       << "|dense=" << e.dense_below
       << "|lanczos=2";  // raised whenever the solver's numbers change
  if (!count_rule.empty()) opts << "|rule=" << count_rule;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%016llx%016llx%08zx",
                static_cast<unsigned long long>(fnv1a64(bytes)),
                static_cast<unsigned long long>(fnv1a64(opts.str(), fnv1a64(bytes, 7))),
                bytes.size() & 0xffffffff);
  return buf;
}

std::optional<Eigenbasis> SpectrumCache::load(const std::string& key) const {
  if (dir_.empty()) return std::nullopt;
  std::ifstream in(fs::path(dir_) / (key + ".eig"), std::ios::binary);
  if (!in) return std::nullopt;
  char magic[8];
  int64_t n = 0, k = 0;
  if (!in.read(magic, 8) || std::string(magic, 8) != std::string(kMagic, 8)) return std::nullopt;
  if (!in.read(reinterpret_cast<char*>(&n), 8) || !in.read(reinterpret_cast<char*>(&k), 8))
    return std::nullopt;
  if (n < 1 || k < 1 || k > n || n > 100000000) return std::nullopt;
  Eigenbasis b;
  b.values.resize(k);
  b.mass.resize(n);
  b.vectors.resize(n, k);
  double stats[3];
  in.read(reinterpret_cast<char*>(b.values.data()), 8 * k);
  in.read(reinterpret_cast<char*>(b.mass.data()), 8 * n);
  in.read(reinterpret_cast<char*>(b.vectors.data()), 8 * n * k);
  in.read(reinterpret_cast<char*>(stats), sizeof stats);
  if (!in || in.peek() != EOF) return std::nullopt;
  if (!b.values.allFinite() || !b.vectors.allFinite() || !b.mass.allFinite()) return std::nullopt;
  b.max_residual = stats[0];
  b.relative_residual = stats[1];
  b.orthonormality_error = stats[2];
  b.method = "cached";
  return b;
}

void SpectrumCache::store(const std::string& key, const Eigenbasis& b) const {
  writeAtomically(dir_, key + ".eig", [&](std::ofstream& o) {
    const int64_t n = b.vectors.rows(), k = b.vectors.cols();
    const double stats[3] = {b.max_residual, b.relative_residual, b.orthonormality_error};
    o.write(kMagic, 8);
    o.write(reinterpret_cast<const char*>(&n), 8);
    o.write(reinterpret_cast<const char*>(&k), 8);
    o.write(reinterpret_cast<const char*>(b.values.data()), 8 * k);
    o.write(reinterpret_cast<const char*>(b.mass.data()), 8 * n);
    o.write(reinterpret_cast<const char*>(b.vectors.data()), 8 * n * k);
    o.write(reinterpret_cast<const char*>(stats), sizeof stats);
  });
}

std::optional<Eigen::VectorXd> SpectrumCache::loadVector(const std::string& key) const {
  if (dir_.empty()) return std::nullopt;
  std::ifstream in(fs::path(dir_) / (key + ".vec"), std::ios::binary);
  if (!in) return std::nullopt;
  char magic[8];
  int64_t n = 0;
  if (!in.read(magic, 8) || std::string(magic, 8) != std::string(kVectorMagic, 8))
    return std::nullopt;
  if (!in.read(reinterpret_cast<char*>(&n), 8) || n < 0 || n > 100000000) return std::nullopt;
  Eigen::VectorXd v(n);
  in.read(reinterpret_cast<char*>(v.data()), 8 * n);
  if (!in || in.peek() != EOF || !v.allFinite()) return std::nullopt;
  return v;
}

void SpectrumCache::storeVector(const std::string& key, const Eigen::VectorXd& v) const {
  writeAtomically(dir_, key + ".vec", [&](std::ofstream& o) {
    const int64_t n = v.size();
    o.write(kVectorMagic, 8);
    o.write(reinterpret_cast<const char*>(&n), 8);
    o.write(reinterpret_cast<const char*>(v.data()), 8 * n);
  });
}

}  // namespace shape
