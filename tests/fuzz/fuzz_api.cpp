// libFuzzer target over the v1 API (built by -DSINDYRL_FUZZ=ON with clang; see scripts/fuzz.sh).

#include <cstddef>
#include <cstdint>

#include "harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sindyrl_fuzz::RunOne(data, size);
  return 0;
}
