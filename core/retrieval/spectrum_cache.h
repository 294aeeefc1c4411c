// On-disk cache of eigenbases keyed by the mesh file's content and every option that shaped
// the result, so a parameter sweep computes each spectrum once. Descriptors are not cached:
// from a cached eigenbasis they take well under a millisecond per 250-vertex shape.
#pragma once

#include <optional>
#include <string>

#include "mesh/prepare_mesh.h"
#include "spectral/eigenbasis.h"

namespace shape {

class SpectrumCache {
 public:
  // An empty `dir` disables the cache (load misses, store does nothing).
  explicit SpectrumCache(std::string dir);

  // $XDG_CACHE_HOME/shape-retrieval, else $HOME/.cache/shape-retrieval.
  static std::string defaultDir();

  // A hex key over the bytes and the options (FNV-1a 64 of both, plus the sizes).
  // `count_rule` describes any rule that cuts the solved eigenpairs after the solve (empty:
  // none, and the key is the one computed before such rules existed).
  static std::string key(const std::string& mesh_bytes, const PrepareOptions& prepare,
                         const EigenOptions& eigen, const std::string& count_rule = "");

  // A cached basis, or nothing when absent, unreadable or corrupt (then recompute).
  std::optional<Eigenbasis> load(const std::string& key) const;

  // Writes atomically (temporary file, then rename); failures are ignored: a cache is an
  // optimisation, never a reason to fail an evaluation.
  void store(const std::string& key, const Eigenbasis& basis) const;

  // The same for a plain vector of doubles (a geodesic spectrum), in files of their own.
  std::optional<Eigen::VectorXd> loadVector(const std::string& key) const;
  void storeVector(const std::string& key, const Eigen::VectorXd& values) const;

  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
};

}  // namespace shape
