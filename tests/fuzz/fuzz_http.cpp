// libFuzzer target over the daemon's HTTP request parser (built by -DSINDYRL_FUZZ=ON with
// clang; see scripts/fuzz.sh).

#include <cstddef>
#include <cstdint>

#include "http_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sindyrl_fuzz::RunOneHttp(data, size);
  return 0;
}
