#include "descriptors/descriptor.h"

#include "util/enum_names.h"
#include "util/error.h"

namespace shape {
namespace {
constexpr EnumName<DescriptorType> kDescriptorNames[] = {{DescriptorType::kSgws, "sgws"},
                                                         {DescriptorType::kHks, "hks"},
                                                         {DescriptorType::kWks, "wks"},
                                                         {DescriptorType::kSihks, "sihks"}};
constexpr EnumName<SgwsScales> kScalesNames[] = {{SgwsScales::kPaper, "paper"},
                                                 {SgwsScales::kAuthors, "authors"}};
}  // namespace

DescriptorType parseDescriptorType(const std::string& name) {
  return parseEnum(kDescriptorNames, name, "descriptor");
}
const char* descriptorTypeName(DescriptorType type) { return enumName(kDescriptorNames, type); }
SgwsScales parseSgwsScales(const std::string& name) {
  return parseEnum(kScalesNames, name, "SGWS scales");
}
const char* sgwsScalesName(SgwsScales scales) { return enumName(kScalesNames, scales); }

int descriptorDimension(const DescriptorOptions& options) {
  switch (options.type) {
    case DescriptorType::kSgws:
      return sgwsDimension(options.sgws);
    case DescriptorType::kHks:
      return options.hks.num_times;
    case DescriptorType::kWks:
      return options.wks.num_energies;
    case DescriptorType::kSihks:
      return options.sihks.num_frequencies;
  }
  return sgwsDimension(options.sgws);
}

Eigen::MatrixXd computeDescriptor(const Eigenbasis& basis, const DescriptorOptions& options) {
  switch (options.type) {
    case DescriptorType::kSgws:
      return sgws(basis, options.sgws);
    case DescriptorType::kHks:
      return hks(basis, options.hks);
    case DescriptorType::kWks:
      return wks(basis, options.wks);
    case DescriptorType::kSihks:
      return sihks(basis, options.sihks);
  }
  return sgws(basis, options.sgws);
}

}  // namespace shape
