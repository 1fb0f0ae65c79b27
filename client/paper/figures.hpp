#pragma once
// `paper`'s figures: a gnuplot script per figure next to its PNG (pngcairo), drawn from the
// runs' trajectory CSVs and recorded models.

#include <filesystem>
#include <string>
#include <vector>

#include "paper/schedule.hpp"

namespace sindyrl {

struct Figure {
  std::string file;  // figures/<file>
  std::string caption;
};

// Writes out/figures/*.gp (and their data) and runs gnuplot on each; a figure gnuplot fails on
// is left out with a warning.
std::vector<Figure> MakeFigures(const std::filesystem::path& out, const std::vector<Job>& jobs,
                                std::vector<std::string>* warnings);

}  // namespace sindyrl
