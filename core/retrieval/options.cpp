#include "retrieval/options.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "spectral/laplacian.h"
#include "util/error.h"

namespace shape {

std::string describeOptions(const RetrievalOptions& o) {
  std::ostringstream s;
  s << "faces=" << o.prepare.target_faces << " k=" << o.eigen.k << " k_fraction=" << o.k_fraction;
  // Absent when 0, so that the descriptions stored before the rule existed still match.
  if (o.edges_per_wavelength > 0) s << " edges_per_wavelength=" << o.edges_per_wavelength;
  // Absent when 0 too: features stored before the channel existed have none.
  if (o.geodesic_faces > 0) s << " geodesic_faces=" << o.geodesic_faces;
  s << " mass=" << massTypeName(o.eigen.mass) << " descriptor=" << descriptorChannelsName(o);
  const std::vector<DescriptorOptions> channels = channelOptions(o);
  auto uses = [&](DescriptorType t) {
    return std::any_of(channels.begin(), channels.end(),
                       [t](const DescriptorOptions& d) { return d.type == t; });
  };
  if (uses(DescriptorType::kSgws))
    s << " R=" << o.descriptor.sgws.resolution
      << " scales=" << sgwsScalesName(o.descriptor.sgws.scales)
      << " dedup=" << o.descriptor.sgws.drop_duplicates;
  if (o.use_fsg) {
    s << " scales=";
    for (size_t i = 0; i < o.fsg.scales.size(); ++i) s << (i ? "," : "") << o.fsg.scales[i];
    s << " samples=" << o.fsg.samples << " eigenvalues=" << o.fsg.eigenvalues
      << " hks_times=" << o.fsg.hks.num_times;
  }
  s << " vocab=" << o.vocabulary.size << " normalize=" << o.vocabulary.normalize_rows
    << " seed=" << o.vocabulary.seed << " coding=" << codingName(o.coding)
    << " levels=" << o.pyramid.levels << " combine=" << combineName(o.pyramid.combine)
    << " distance=" << histogramDistanceName(o.pyramid.distance)
    << " area_weighted=" << o.area_weighted << " spectrum=" << o.pyramid.spectrum;
  if (o.pyramid.geodesic > 0) s << " geodesic=" << o.pyramid.geodesic;
  if (o.pyramid.global_weight != 1) s << " global_weight=" << o.pyramid.global_weight;
  return s.str();
}

std::string describeAllOptions(const RetrievalOptions& o) {
  std::ostringstream s;
  s << describeOptions(o) << " local_scale=" << o.local_scale
    << " query_expansion=" << o.query_expansion << " diffusion=" << o.diffusion.neighbours;
  if (o.diffusion.neighbours > 0)
    s << " diffusion_alpha=" << o.diffusion.alpha << " diffusion_pool=" << o.diffusion.pool;
  return s.str();
}

std::string describeFeatureOptions(const RetrievalOptions& o) {
  const std::string all = describeOptions(o);
  return all.substr(0, all.find(" vocab="));
}

RetrievalOptions withFeatureOptions(const RetrievalOptions& base, const std::string& description) {
  auto refuse = [&](const std::string& why) {
    return Error(ErrorCode::kInvalidArgument,
                 "cannot read the feature options '" + description + "': " + why);
  };
  RetrievalOptions o = base;
  o.edges_per_wavelength = 0;  // absent when off
  o.geodesic_faces = 0;        // absent when off
  std::istringstream in(description);
  std::string item;
  while (in >> item) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos) throw refuse("'" + item + "' is not key=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    bool known = true;
    try {
      size_t used = 0;
      auto number = [&](auto parse) {
        const auto v = parse(value, &used);
        if (used != value.size()) throw std::invalid_argument(value);
        return v;
      };
      auto integer = [&] {
        return number([](const std::string& t, size_t* n) { return std::stoi(t, n); });
      };
      auto real = [&] {
        return number([](const std::string& t, size_t* n) { return std::stod(t, n); });
      };
      if (key == "faces")
        o.prepare.target_faces = integer();
      else if (key == "k")
        o.eigen.k = integer();
      else if (key == "k_fraction")
        o.k_fraction = real();
      else if (key == "edges_per_wavelength")
        o.edges_per_wavelength = real();
      else if (key == "geodesic_faces")
        o.geodesic_faces = integer();
      else if (key == "mass")
        o.eigen.mass = parseMassType(value);
      else if (key == "descriptor")
        setDescriptorChannels(o, value);
      else if (key == "R")
        o.descriptor.sgws.resolution = integer();
      else if (key == "scales")
        o.descriptor.sgws.scales = parseSgwsScales(value);
      else if (key == "dedup")
        o.descriptor.sgws.drop_duplicates = integer() != 0;
      else
        known = false;
    } catch (const std::logic_error&) {  // std::stoi/stod: not a number, out of range
      throw refuse("'" + item + "' is not a number");
    } catch (const Error& e) {  // a name the parsers do not know
      throw refuse(e.what());
    }
    if (!known) throw refuse("unknown key '" + key + "'");
  }
  if (o.use_fsg) throw refuse("the FSG descriptor is not served");
  // The command lines' bounds (evaluate --k, --R, --k-fraction, --edges-per-wavelength).
  if (o.prepare.target_faces < 0 || o.eigen.k < 2 || o.eigen.k > 100000 || !(o.k_fraction >= 0) ||
      o.k_fraction > 1 || !(o.edges_per_wavelength >= 0) || o.edges_per_wavelength > 100 ||
      o.geodesic_faces < 0 || (o.geodesic_faces > 0 && o.geodesic_faces < 4) ||
      o.geodesic_faces > 100000 || o.descriptor.sgws.resolution < 1 ||
      o.descriptor.sgws.resolution > 12)
    throw refuse("a value is out of bounds");
  if (describeFeatureOptions(o) != description)
    throw refuse("it reads back as '" + describeFeatureOptions(o) + "'");
  return o;
}

namespace {

constexpr int kMinEigenpairs = 8;

// (2π / (s h))²: the largest eigenvalue whose wavelength spans s edges of length h.
double resolvedBound(const RetrievalOptions& options, const Mesh& mesh) {
  const double h = meanEdgeLength(mesh);
  const double wavelength = options.edges_per_wavelength * h;
  return wavelength > 0 ? std::pow(2 * M_PI / wavelength, 2) : 0;
}

}  // namespace

int eigenpairsForVertices(const RetrievalOptions& options, int vertices) {
  if (options.k_fraction <= 0) return options.eigen.k;
  return std::min(options.eigen.k,
                  std::max(kMinEigenpairs, static_cast<int>(options.k_fraction * vertices)));
}

EigenOptions eigenOptionsFor(const RetrievalOptions& options, const Mesh& mesh) {
  EigenOptions e = options.eigen;
  e.k = eigenpairsForVertices(options, mesh.numVertices());
  if (options.edges_per_wavelength > 0) {
    // Weyl's law: about A Λ / 4π eigenvalues lie below Λ; solve a third more (and 8) so the
    // cut falls on computed eigenvalues (computeShapeSpectrum solves again if it does not).
    const double predicted = surfaceArea(mesh) * resolvedBound(options, mesh) / (4 * M_PI);
    if (std::isfinite(predicted) && predicted < e.k)
      e.k = std::max(kMinEigenpairs, static_cast<int>(std::ceil(1.34 * predicted)) + 8);
  }
  return e;
}

int resolvedEigenpairs(const Eigen::VectorXd& values, const RetrievalOptions& options,
                       const Mesh& mesh) {
  const int n = static_cast<int>(values.size());
  if (options.edges_per_wavelength <= 0) return n;
  const double bound = resolvedBound(options, mesh);
  int kept = 0;
  while (kept < n && values[kept] <= bound) ++kept;
  return std::min(n, std::max(kept, kMinEigenpairs));
}

std::vector<DescriptorOptions> channelOptions(const RetrievalOptions& options) {
  if (options.use_fsg) return {};
  std::vector<DescriptorOptions> out{options.descriptor};
  for (DescriptorType t : options.fused) {
    out.push_back(options.descriptor);
    out.back().type = t;
  }
  return out;
}

std::string descriptorChannelsName(const RetrievalOptions& options) {
  if (options.use_fsg) return "fsg";
  std::string name;
  for (const DescriptorOptions& d : channelOptions(options))
    name += (name.empty() ? "" : "+") + std::string(descriptorTypeName(d.type));
  return name;
}

void setDescriptorChannels(RetrievalOptions& options, const std::string& names) {
  std::vector<std::string> parts;
  for (size_t start = 0;;) {
    const size_t plus = names.find('+', start);
    parts.push_back(names.substr(start, plus - start));
    if (plus == std::string::npos) break;
    start = plus + 1;
  }
  if (std::find(parts.begin(), parts.end(), "fsg") != parts.end()) {
    if (parts.size() > 1)
      throw Error(ErrorCode::kInvalidArgument, "fsg cannot be fused with other descriptors");
    options.use_fsg = true;
    options.fused.clear();
    return;
  }
  std::vector<DescriptorType> types;
  for (const std::string& part : parts) {
    DescriptorType t;
    try {
      t = parseDescriptorType(part);
    } catch (const Error&) {
      throw Error(ErrorCode::kInvalidArgument,
                  "unknown descriptor '" + part + "' (use sgws, hks, wks, sihks or fsg)");
    }
    if (std::find(types.begin(), types.end(), t) != types.end())
      throw Error(ErrorCode::kInvalidArgument, "descriptor '" + names + "' names one twice");
    types.push_back(t);
  }
  options.use_fsg = false;
  options.descriptor.type = types[0];
  options.fused.assign(types.begin() + 1, types.end());
}

std::vector<int> channelDimensions(const RetrievalOptions& options) {
  std::vector<int> dims;
  for (const DescriptorOptions& d : channelOptions(options)) dims.push_back(descriptorDimension(d));
  return dims;
}

}  // namespace shape
