// Replays a fuzz corpus and every recorded finding through a fuzz harness, without
// libFuzzer, so the regressions run in every build's ctest. Arguments: files or directories.
// A finding aborts (the harness prints the request); exit 0 when every input passed. Built
// once per harness: the API's (fuzz_replay), and with SINDYRL_REPLAY_HTTP the HTTP parser's
// (fuzz_http_replay).

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#ifdef SINDYRL_REPLAY_HTTP
#include "http_harness.hpp"
#define SINDYRL_RUN_ONE sindyrl_fuzz::RunOneHttp
#else
#include "harness.hpp"
#define SINDYRL_RUN_ONE sindyrl_fuzz::RunOne
#endif

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (int i = 1; i < argc; ++i) {
    const fs::path p = argv[i];
    if (fs::is_directory(p)) {
      for (const auto& e : fs::directory_iterator(p)) {
        if (e.is_regular_file() && e.path().filename().string()[0] != '.') files.push_back(e);
      }
    } else if (fs::is_regular_file(p)) {
      files.push_back(p);
    } else {
      std::fprintf(stderr, "fuzz_replay: %s is neither a file nor a directory\n", argv[i]);
      return 2;
    }
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::fprintf(stderr, "%s\n", f.c_str());
    SINDYRL_RUN_ONE(reinterpret_cast<const uint8_t*>(data.data()), data.size());
  }
  std::printf("fuzz_replay: %zu inputs, no finding\n", files.size());
  return files.empty() ? 1 : 0;
}
