#pragma once
// The lists the kind tables' messages quote ("must be mbrl, dqn or dyna").

#include <string>
#include <vector>

namespace sindyrl {

// "a, b or c" (`last` between the last two).
inline std::string JoinNames(const std::vector<std::string>& names, const char* last = " or ") {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    out += (i == 0 ? "" : i + 1 == names.size() ? last : ", ") + names[i];
  }
  return out;
}

}  // namespace sindyrl
