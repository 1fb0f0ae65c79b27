#pragma once
// One dense layer in float32 on raw row-major arrays, y = act(x·W + b), for the NN model's
// planner path. The same source (dense_kernel_impl.inc) is compiled once per instruction set
// (baseline x86-64 SSE2, AVX2, AVX-512F) and picked at run time. Every output element is
// computed by the same operations in the same order on every path (a multiply, then an add, per
// input in index order, then the bias, then the ReLU; no FMA, -ffp-contract=off), so all paths
// give the same bits, whatever the row count or a row's position in the batch.

#include "nn/kernel_isa.hpp"

namespace sindyrl::nn {

// Output columns are padded to a multiple of this (zero weights and biases in the padding).
constexpr long kDenseColumnAlign = 4;
constexpr long PaddedColumns(long out) {
  return (out + kDenseColumnAlign - 1) / kDenseColumnAlign * kDenseColumnAlign;
}

// x: n × in with row stride ldx; w: in × out_p row-major (out_p a multiple of
// kDenseColumnAlign); b: out_p; y: n × out_p with row stride ldy ≥ out_p. relu: max(·, 0)
// keeping NaN. y must not overlap x.
struct DenseArgs {
  const float* x;
  long ldx;
  long n;
  long in;
  const float* w;
  const float* b;
  long out_p;
  float* y;
  long ldy;
  bool relu;
};

// On the instruction set chosen at start-up (nn/kernel_isa.hpp: the best this CPU supports,
// unless SINDYRL_KERNEL or its former name SINDYRL_NN_KERNEL names another).
void DenseForward(const DenseArgs& a);
// On a given path; false (and nothing computed) if this build or CPU does not have it.
bool DenseForward(const DenseArgs& a, KernelIsa isa);

}  // namespace sindyrl::nn
