#include "nn/mlp_f32.hpp"

#include <algorithm>

#include "core/error.hpp"

namespace sindyrl {

MlpF32::MlpF32(const Mlp& net) {
  // The kernel applies ReLU; a tanh network has no float32 path (policies run in double).
  if (net.activation() != Activation::kRelu) {
    throw Error(ErrorCode::kInternal, "the float32 network supports ReLU layers only");
  }
  const MlpParameters& p = net.layers();
  layers_.resize(p.size());
  for (size_t l = 0; l < p.size(); ++l) {
    Layer& f = layers_[l];
    f.in = p[l].w.rows();
    f.out = p[l].w.cols();
    f.out_p = nn::PaddedColumns(f.out);
    f.w.assign(static_cast<size_t>(f.in * f.out_p), 0.0f);
    f.b.assign(static_cast<size_t>(f.out_p), 0.0f);
    for (long i = 0; i < f.in; ++i) {
      for (long j = 0; j < f.out; ++j) {
        f.w[static_cast<size_t>(i * f.out_p + j)] = static_cast<float>(p[l].w(i, j));
      }
    }
    for (long j = 0; j < f.out; ++j) f.b[static_cast<size_t>(j)] = static_cast<float>(p[l].b(j));
    if (l + 1 < p.size()) max_hidden_p_ = std::max(max_hidden_p_, f.out_p);
  }
}

template <typename Run>
void MlpF32::Layers(const float* x, long ldx, long n, float* y, long ldy, float* scratch,
                    const Run& run) const {
  float* buf[2] = {scratch, scratch + n * max_hidden_p_};
  const float* in = x;
  long ld_in = ldx;
  const size_t last = layers_.size() - 1;
  for (size_t l = 0; l <= last; ++l) {
    const Layer& f = layers_[l];
    nn::DenseArgs a;
    a.x = in;
    a.ldx = ld_in;
    a.n = n;
    a.in = f.in;
    a.w = f.w.data();
    a.b = f.b.data();
    a.out_p = f.out_p;
    a.y = l == last ? y : buf[l % 2];
    a.ldy = l == last ? ldy : f.out_p;
    a.relu = l < last;
    run(a);
    in = a.y;
    ld_in = a.ldy;
  }
}

void MlpF32::Forward(const float* x, long ldx, long n, float* y, long ldy, float* scratch) const {
  Layers(x, ldx, n, y, ldy, scratch, [](const nn::DenseArgs& a) { nn::DenseForward(a); });
}

bool MlpF32::Forward(const float* x, long ldx, long n, float* y, long ldy, float* scratch,
                     nn::KernelIsa isa) const {
  if (!nn::KernelIsaAvailable(isa)) return false;
  Layers(x, ldx, n, y, ldy, scratch, [isa](const nn::DenseArgs& a) { nn::DenseForward(a, isa); });
  return true;
}

}  // namespace sindyrl
