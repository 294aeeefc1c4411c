// One entry point over every point signature, for the commands and the pipeline.
#pragma once

#include <Eigen/Core>
#include <string>

#include "descriptors/hks.h"
#include "descriptors/sgws.h"
#include "descriptors/sihks.h"
#include "descriptors/wks.h"

namespace shape {

// kFsg (the feature structural graph, core/fsg/) is computed one layer up, by the
// retrieval pipeline; computeDescriptor() rejects it.
enum class DescriptorType { kSgws, kHks, kWks, kSihks, kFsg };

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

// d, the width of computeDescriptor()'s result (not defined for kFsg: throws).
int descriptorDimension(const DescriptorOptions& options);

// #V by d signature of the chosen type.
Eigen::MatrixXd computeDescriptor(const Eigenbasis& basis, const DescriptorOptions& options);

}  // namespace shape
