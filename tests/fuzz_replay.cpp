// Replays inputs through a fuzz target's entry point, LLVMFuzzerTestOneInput (its .cpp is
// linked beside this driver in the normal build): every argument is a file or a folder of
// files. The targets catch shape::Error themselves, so any exception that reaches this
// driver fails the run, as does a crash; the input is named before it runs.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  std::vector<std::filesystem::path> inputs;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path p(argv[i]);
    if (!std::filesystem::is_directory(p)) {
      inputs.push_back(p);
      continue;
    }
    for (const auto& e : std::filesystem::directory_iterator(p))
      if (e.is_regular_file()) inputs.push_back(e.path());
  }
  std::sort(inputs.begin(), inputs.end());
  if (inputs.empty()) {
    std::cerr << "fuzz_replay: no inputs (usage: fuzz_replay FILE_OR_FOLDER...)\n";
    return 1;
  }
  for (const auto& path : inputs) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      std::cerr << "fuzz_replay: cannot open " << path << "\n";
      return 1;
    }
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::cout << path.filename().string() << " (" << bytes.size() << " bytes)" << std::endl;
    try {
      LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    } catch (const std::exception& e) {
      std::cerr << "fuzz_replay: " << path << ": an exception escaped: " << e.what() << "\n";
      return 1;
    } catch (...) {
      std::cerr << "fuzz_replay: " << path << ": a non-standard exception escaped\n";
      return 1;
    }
  }
  std::cout << inputs.size() << " inputs replayed\n";
  return 0;
}
