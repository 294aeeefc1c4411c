#include "util/file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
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

void writeFileDurably(const std::string& path, const std::string& bytes) {
  writeFileDurably(path, std::vector<std::string_view>{bytes});
}

void writeFileDurably(const std::string& path, const std::vector<std::string_view>& parts) {
  static std::atomic<int> counter{0};
  const std::string tmp =
      path + ".tmp." + std::to_string(getpid()) + "." + std::to_string(counter++);
  auto fail = [&](const char* step) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw Error(ErrorCode::kIo, std::string(step) + " '" + path + "' failed: " + why);
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail("creating a temporary file for");
  for (const std::string_view bytes : parts)
    for (size_t done = 0; done < bytes.size();) {
      const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        ::close(fd);
        fail("writing");
      }
      done += static_cast<size_t>(n);
    }
  if (::fsync(fd) != 0) {
    ::close(fd);
    fail("syncing");
  }
  if (::close(fd) != 0) fail("closing");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("renaming over");
  std::string folder = std::filesystem::path(path).parent_path().string();
  if (folder.empty()) folder = ".";
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {  // the rename is durable once the folder is synced
    ::fsync(dir);
    ::close(dir);
  }
}

}  // namespace shape
