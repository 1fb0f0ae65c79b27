#pragma once
// Numbers as `paper`'s report writes them, and the statistics over seeds.

#include <cstdint>
#include <string>
#include <vector>

namespace sindyrl {

struct Stats {
  int n = 0;
  double mean = 0.0, std = 0.0;  // NaN when n = 0
};

// Mean and sample standard deviation (n − 1; 0 for one value).
Stats Summarize(const std::vector<double>& v);

// digits after the point; "—" when not finite.
std::string Fixed(double v, int digits);
// Thousands separated by commas, as the report's prose writes them.
std::string Count(int64_t n);
// Three significant digits (losses span orders of magnitude).
std::string Significant(double v);

}  // namespace sindyrl
