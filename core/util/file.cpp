#include "util/file.h"

#include <fstream>
#include <sstream>

namespace shape {

std::string readFileBytes(const std::string& path, const std::string& what, ErrorCode code) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(code, "cannot open the " + what + " '" + path + "'");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) throw Error(ErrorCode::kIo, "reading the " + what + " '" + path + "' failed");
  return bytes.str();
}

}  // namespace shape
