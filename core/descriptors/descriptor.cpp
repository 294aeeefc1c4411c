#include "descriptors/descriptor.h"

#include "util/error.h"

namespace shape {

DescriptorType parseDescriptorType(const std::string& name) {
  if (name == "sgws") return DescriptorType::kSgws;
  if (name == "hks") return DescriptorType::kHks;
  if (name == "wks") return DescriptorType::kWks;
  if (name == "sihks") return DescriptorType::kSihks;
  if (name == "fsg") return DescriptorType::kFsg;
  throw Error(ErrorCode::kInvalidArgument,
              "unknown descriptor '" + name + "' (use sgws, hks, wks, sihks or fsg)");
}

const char* descriptorTypeName(DescriptorType type) {
  switch (type) {
    case DescriptorType::kSgws: return "sgws";
    case DescriptorType::kHks: return "hks";
    case DescriptorType::kWks: return "wks";
    case DescriptorType::kSihks: return "sihks";
    case DescriptorType::kFsg: return "fsg";
  }
  return "sgws";
}

int descriptorDimension(const DescriptorOptions& options) {
  switch (options.type) {
    case DescriptorType::kSgws: return sgwsDimension(options.sgws);
    case DescriptorType::kHks: return options.hks.num_times;
    case DescriptorType::kWks: return options.wks.num_energies;
    case DescriptorType::kSihks: return options.sihks.num_frequencies;
    case DescriptorType::kFsg: break;
  }
  throw Error(ErrorCode::kInvalidArgument, "the fsg descriptor's width depends on its scales");
}

Eigen::MatrixXd computeDescriptor(const Eigenbasis& basis, const DescriptorOptions& options) {
  switch (options.type) {
    case DescriptorType::kSgws: return sgws(basis, options.sgws);
    case DescriptorType::kHks: return hks(basis, options.hks);
    case DescriptorType::kWks: return wks(basis, options.wks);
    case DescriptorType::kSihks: return sihks(basis, options.sihks);
    case DescriptorType::kFsg:
      throw Error(ErrorCode::kInvalidArgument,
                  "the fsg descriptor is computed by fsgDescriptor() (core/fsg), not here");
  }
  return sgws(basis, options.sgws);
}

}  // namespace shape
