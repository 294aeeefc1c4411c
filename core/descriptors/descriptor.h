// One entry point over every spectral point signature, for the commands and the pipeline.
// (The feature structural graph descriptor, core/fsg/, is a retrieval channel of its own:
// see retrieval/options.h.)
#pragma once

#include <Eigen/Core>
#include <string>

#include "descriptors/hks.h"
#include "descriptors/sgws.h"
#include "descriptors/sihks.h"
#include "descriptors/wks.h"

namespace shape {

enum class DescriptorType { kSgws, kHks, kWks, kSihks };

struct DescriptorOptions {
  DescriptorType type = DescriptorType::kSgws;  // which signature
  HksOptions hks;
  WksOptions wks;
  SihksOptions sihks;
  SgwsOptions sgws;
};

// "sgws", "hks", "wks", "sihks"; throws Error(kInvalidArgument) on anything else.
DescriptorType parseDescriptorType(const std::string& name);
const char* descriptorTypeName(DescriptorType type);
// "paper", "authors".
SgwsScales parseSgwsScales(const std::string& name);
const char* sgwsScalesName(SgwsScales scales);

// d, the width of computeDescriptor()'s result.
int descriptorDimension(const DescriptorOptions& options);

// #V by d signature of the chosen type.
Eigen::MatrixXd computeDescriptor(const Eigenbasis& basis, const DescriptorOptions& options);

}  // namespace shape
