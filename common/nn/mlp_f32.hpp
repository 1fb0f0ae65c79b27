#pragma once
// A float32 inference copy of an Mlp, for the planner's batched evaluations: each layer's
// weights row-major (in × out, out padded with zeros to the kernel's column alignment), run by
// nn/dense_kernel on whichever instruction set is active. Training stays in double (Mlp).

#include <cstddef>
#include <vector>

#include "nn/dense_kernel.hpp"
#include "nn/mlp.hpp"

namespace sindyrl {

class MlpF32 {
 public:
  MlpF32() = default;
  explicit MlpF32(const Mlp& net);  // weights and biases rounded to nearest float

  int input_dim() const { return layers_.empty() ? 0 : static_cast<int>(layers_.front().in); }
  int output_dim() const { return layers_.empty() ? 0 : static_cast<int>(layers_.back().out); }
  // Columns Forward writes to each output row (output_dim() then zero padding).
  long padded_output_dim() const { return layers_.empty() ? 0 : layers_.back().out_p; }
  // Floats of scratch Forward needs for n rows.
  size_t ScratchFloats(long n) const { return 2 * static_cast<size_t>(n * max_hidden_p_); }

  // x: n × input_dim() floats, row stride ldx; y: n rows of padded_output_dim() floats, row
  // stride ldy ≥ padded_output_dim(). scratch: ScratchFloats(n) floats, overlapping neither.
  // Row i of y depends on row i of x only, and not on n or i (the same bits row by row).
  void Forward(const float* x, long ldx, long n, float* y, long ldy, float* scratch) const;
  // The same on a given kernel path (tests); false if it is not available.
  bool Forward(const float* x, long ldx, long n, float* y, long ldy, float* scratch,
               nn::KernelIsa isa) const;

 private:
  struct Layer {
    std::vector<float> w, b;  // in × out_p row-major, out_p
    long in = 0, out = 0, out_p = 0;
  };
  template <typename Run>
  void Layers(const float* x, long ldx, long n, float* y, long ldy, float* scratch,
              const Run& run) const;

  std::vector<Layer> layers_;
  long max_hidden_p_ = 0;
};

}  // namespace sindyrl
