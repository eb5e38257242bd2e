// SCN's training step (both objectives, fp32) and Adam, hand-written over raw buffers.
//
// Why: at 128-256 rows the step is ~60 small GEMMs and ~100 elementwise passes. Through
// ATen each costs a dispatch, an output check and often a pass of its own; here the GEMMs
// go straight to the BLAS that torch links (sgemm_), and everything between two GEMMs is
// one loop: bias + tanh, tanh' + bias gradient, the outer products and the per-row
// contractions of the tensor layers (which ATen runs as slow 1-row batched products).
// The maths is FusedStep's (train/fused.py); the summation order differs, so results
// agree with it up to rounding (test_train_native.py). tanh is Sleef's with AVX-512 (the
// kernel libtorch_cpu exports), a rational approximation within 2.2 eps with AVX2 (tanh8),
// std::tanh elsewhere: rounding-level differences from torch.tanh (which is not bit-equal
// to Sleef's u10 either). Built for this CPU by train/native.py.
#include <torch/extension.h>

#include <dlfcn.h>
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

using at::Tensor;

#if defined(__AVX512F__)
extern "C" __m512 Sleef_tanhf16_u35(__m512);  // exported by libtorch_cpu: what torch.tanh runs
#elif defined(__AVX2__) && defined(__FMA__)
#define NATIVE_AVX2 1
#endif

namespace {

using sgemm_fn = void (*)(const char*, const char*, const int*, const int*, const int*, const float*,
                          const float*, const int*, const float*, const int*, const float*, float*,
                          const int*);
sgemm_fn sgemm_ptr = nullptr;
constexpr int GO_ROWS = 32;  // rows of g·H̄ (32 × w·m floats: ~200 kB for SCN) computed and used at a time

// Row-major C (M×N) = alpha·op(A)·op(B) + beta·C, with the column-major BLAS: Cᵀ = op(B)ᵀ op(A)ᵀ.
void gemm(bool ta, bool tb, int M, int N, int K, float alpha, const float* A, int lda, const float* B,
          int ldb, float beta, float* C, int ldc) {
  const char a = ta ? 'T' : 'N', b = tb ? 'T' : 'N';
  sgemm_ptr(&b, &a, &N, &M, &K, &alpha, B, &ldb, A, &lda, &beta, C, &ldc);
}

#if defined(NATIVE_AVX2)
// tanh as x·P(x²)/Q(x²) on x clamped to ±7.905 (Eigen's generic_fast_tanh_float, the
// coefficients TensorFlow uses too): at most 2.2 eps from the exact tanh over [-10, 10]
// and down to |x| = 1e-8, against 1.0 eps for Sleef's tanhf8_u10; measured on the AVX2 AMD
// EPYC, one thread: 0.34-0.48 ns a value against 3.0 ns (Sleef u10) and 3.7 (torch.tanh),
// which had made tanh about a tenth of the whole native step. NaN stays NaN (the clamp's
// operand order: maxps/minps return their second operand when one is NaN); beyond the clamp
// (and at ±inf) it gives ±0.99999976, where tanh rounds to ±1: 2 eps.
inline __m256 tanh8(__m256 x) {
  const __m256 c = _mm256_set1_ps(7.90531110763549805f);
  x = _mm256_min_ps(c, _mm256_max_ps(_mm256_sub_ps(_mm256_setzero_ps(), c), x));
  const __m256 x2 = _mm256_mul_ps(x, x);
  __m256 p = _mm256_set1_ps(-2.76076847742355e-16f);
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(2.00018790482477e-13f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(-8.60467152213735e-11f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(5.12229709037114e-08f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(1.48572235717979e-05f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(6.37261928875436e-04f));
  p = _mm256_fmadd_ps(x2, p, _mm256_set1_ps(4.89352455891786e-03f));
  __m256 q = _mm256_set1_ps(1.19825839466702e-06f);
  q = _mm256_fmadd_ps(x2, q, _mm256_set1_ps(1.18534705686654e-04f));
  q = _mm256_fmadd_ps(x2, q, _mm256_set1_ps(2.26843463243900e-03f));
  q = _mm256_fmadd_ps(x2, q, _mm256_set1_ps(4.89352518554385e-03f));
  return _mm256_div_ps(_mm256_mul_ps(x, p), q);
}
#endif

void tanh_row(float* y, const float* bias, int n) {  // y ← tanh(y + bias), bias may be null
  int i = 0;
#if defined(__AVX512F__)
  for (; i + 16 <= n; i += 16) {
    __m512 v = _mm512_loadu_ps(y + i);
    if (bias) v = _mm512_add_ps(v, _mm512_loadu_ps(bias + i));
    _mm512_storeu_ps(y + i, Sleef_tanhf16_u35(v));
  }
  if (i < n) {
    const __mmask16 k = (__mmask16)((1u << (n - i)) - 1);
    __m512 v = _mm512_maskz_loadu_ps(k, y + i);
    if (bias) v = _mm512_add_ps(v, _mm512_maskz_loadu_ps(k, bias + i));
    _mm512_mask_storeu_ps(y + i, k, Sleef_tanhf16_u35(v));
  }
#elif defined(NATIVE_AVX2)
  for (; i + 8 <= n; i += 8) {
    __m256 v = _mm256_loadu_ps(y + i);
    if (bias) v = _mm256_add_ps(v, _mm256_loadu_ps(bias + i));
    _mm256_storeu_ps(y + i, tanh8(v));
  }
  if (i < n) {  // the tail through a zero-padded vector
    alignas(32) float t[8] = {0};
    for (int k = i; k < n; ++k) t[k - i] = bias ? y[k] + bias[k] : y[k];
    _mm256_store_ps(t, tanh8(_mm256_load_ps(t)));
    for (int k = i; k < n; ++k) y[k] = t[k - i];
  }
#else
  for (; i < n; ++i) y[i] = std::tanh(bias ? y[i] + bias[i] : y[i]);
#endif
}

void add_row(float* __restrict y, const float* __restrict b, int n) {
  for (int i = 0; i < n; ++i) y[i] += b[i];
}

// g ← g·(1 − y²) (the gradient through y = tanh), row by row, and gb += Σ_rows g.
void tanh_backward_sum(float* __restrict g, const float* __restrict y, float* __restrict gb, int R, int n,
                       bool tanh) {
  std::memset(gb, 0, sizeof(float) * n);
  for (int r = 0; r < R; ++r) {
    float* gr = g + (size_t)r * n;
    const float* yr = y + (size_t)r * n;
    if (tanh)
      for (int c = 0; c < n; ++c) gr[c] *= 1.0f - yr[c] * yr[c];
    for (int c = 0; c < n; ++c) gb[c] += gr[c];
  }
}

// Per row r of GO (R, w, m): ∂φ_j += Σ_k z_k GO_jk and ∂z_k = Σ_j φ_j GO_jk. With AVX-512 and
// m a multiple of 16 up to 64 (SCN's 32-wide layers), ∂z stays in registers over j.
void contract_go(const float* GO, const float* phi, const float* z, float* gphi, float* gz, int R, int w,
                 int m) {
#if defined(__AVX512F__)
  if (m % 16 == 0 && m <= 64) {
    const int V = m / 16;
    for (int r = 0; r < R; ++r) {
      const float* zr = z + (size_t)r * m;
      const float* pr = phi + (size_t)r * w;
      float* gpr = gphi + (size_t)r * w;
      __m512 zv[4], acc[4];
      for (int c = 0; c < V; ++c) zv[c] = _mm512_loadu_ps(zr + 16 * c), acc[c] = _mm512_setzero_ps();
      for (int j = 0; j < w; ++j) {
        const float* go = GO + ((size_t)r * w + j) * m;
        const __m512 pj = _mm512_set1_ps(pr[j]);
        __m512 s = _mm512_setzero_ps();
        for (int c = 0; c < V; ++c) {
          const __m512 g = _mm512_loadu_ps(go + 16 * c);
          s = _mm512_fmadd_ps(g, zv[c], s);
          acc[c] = _mm512_fmadd_ps(g, pj, acc[c]);
        }
        gpr[j] += _mm512_reduce_add_ps(s);
      }
      for (int c = 0; c < V; ++c) _mm512_storeu_ps(gz + (size_t)r * m + 16 * c, acc[c]);
    }
    return;
  }
#elif defined(NATIVE_AVX2)
  if (m % 8 == 0 && m <= 64) {
    const int V = m / 8;
    for (int r = 0; r < R; ++r) {
      const float* zr = z + (size_t)r * m;
      const float* pr = phi + (size_t)r * w;
      float* gpr = gphi + (size_t)r * w;
      __m256 zv[8], acc[8];
      for (int c = 0; c < V; ++c) zv[c] = _mm256_loadu_ps(zr + 8 * c), acc[c] = _mm256_setzero_ps();
      for (int j = 0; j < w; ++j) {
        const float* go = GO + ((size_t)r * w + j) * m;
        const __m256 pj = _mm256_set1_ps(pr[j]);
        __m256 s = _mm256_setzero_ps();
        for (int c = 0; c < V; ++c) {
          const __m256 g = _mm256_loadu_ps(go + 8 * c);
          s = _mm256_fmadd_ps(g, zv[c], s);
          acc[c] = _mm256_fmadd_ps(g, pj, acc[c]);
        }
        const __m128 q = _mm_add_ps(_mm256_castps256_ps128(s), _mm256_extractf128_ps(s, 1));
        const __m128 h = _mm_add_ps(q, _mm_movehl_ps(q, q));
        gpr[j] += _mm_cvtss_f32(_mm_add_ss(h, _mm_movehdup_ps(h)));
      }
      for (int c = 0; c < V; ++c) _mm256_storeu_ps(gz + (size_t)r * m + 8 * c, acc[c]);
    }
    return;
  }
#endif
  for (int r = 0; r < R; ++r) {
    const float* __restrict zr = z + (size_t)r * m;
    const float* pr = phi + (size_t)r * w;
    float* __restrict gzr = gz + (size_t)r * m;
    float* gpr = gphi + (size_t)r * w;
    for (int k = 0; k < m; ++k) gzr[k] = 0.0f;
    for (int j = 0; j < w; ++j) {
      const float* __restrict go = GO + ((size_t)r * w + j) * m;
      const float pj = pr[j];
      float s = 0.0f;
#pragma omp simd reduction(+ : s)
      for (int k = 0; k < m; ++k) {
        s += zr[k] * go[k];
        gzr[k] += pj * go[k];
      }
      gpr[j] += s;
    }
  }
}

// Raw pointers into torch tensors are looked up again at every step (bind()): moving the
// flat buffers to shared memory (train.data_parallel) moves their storage.
struct Dense {
  Tensor W_, b_, gW_, gb_;
  const float* W;  // (out, in)
  const float* b;
  float* gW;
  float* gb;
  int in, out;
  bool tanh;
  void bind() {
    W = W_.data_ptr<float>(), b = b_.data_ptr<float>(), gW = gW_.data_ptr<float>(), gb = gb_.data_ptr<float>();
  }
};

struct Tensorial {  // a tensor layer: H (h, w, m), B (h, m)
  Tensor H_, Bm_, gH_, gB_;
  const float* H;
  const float* Bm;
  float* gH;
  float* gB;
  int h, w, m;
  bool narrow() const { return m <= h; }  // build φ⊗z (else contract z with H first)
  void bind() {
    H = H_.data_ptr<float>(), Bm = Bm_.data_ptr<float>(), gH = gH_.data_ptr<float>(), gB = gB_.data_ptr<float>();
  }
};

struct Buffers {  // for R rows
  std::vector<std::vector<float>> enc_act, phi_act;  // each dense layer's output
  std::vector<std::vector<float>> out, outer, inner, gz;  // per tensor layer (see buffers())
  std::vector<float> enc_in, ga, gphi, diff, p0, p1;  // p0/p1: dense layers' input gradients
};

Dense dense(const Tensor& W, const Tensor& b, const Tensor& gW, const Tensor& gb, bool tanh) {
  return Dense{W, b, gW, gb, nullptr, nullptr, nullptr, nullptr, (int)W.size(1), (int)W.size(0), tanh};
}

}  // namespace

class SCNStep {
 public:
  SCNStep(std::vector<Tensor> enc, std::vector<bool> enc_tanh, std::vector<Tensor> phi,
          std::vector<bool> phi_tanh, std::vector<Tensor> layers, bool odd)
      : odd_(odd) {
    if (!sgemm_ptr) throw std::runtime_error("no sgemm_ in this torch build");
    for (const auto* group : {&enc, &phi, &layers})
      for (const Tensor& t : *group)
        if (t.scalar_type() != at::kFloat || !t.is_contiguous())
          throw std::invalid_argument("the native step needs contiguous float32 weights");
    for (size_t i = 0; i < enc_tanh.size(); ++i)
      enc_.push_back(dense(enc[4 * i], enc[4 * i + 1], enc[4 * i + 2], enc[4 * i + 3], enc_tanh[i]));
    for (size_t i = 0; i < phi_tanh.size(); ++i)
      phi_.push_back(dense(phi[4 * i], phi[4 * i + 1], phi[4 * i + 2], phi[4 * i + 3], phi_tanh[i]));
    for (size_t i = 0; i + 3 < layers.size(); i += 4) {
      const Tensor& H = layers[i];
      tl_.push_back(Tensorial{H, layers[i + 1], layers[i + 2], layers[i + 3], nullptr, nullptr, nullptr,
                              nullptr, (int)H.size(0), (int)H.size(1), (int)H.size(2)});
    }
    d_ = enc_.front().in / 2;
  }

  // The gradient of these rows' share of a `batch`-row mini-batch's objective (the batch
  // mean: their terms / batch) into the gradient buffers; their loss share added to loss_sum
  // (a 0-dim float32 tensor).
  void gradients(const Tensor& u, int64_t batch, Tensor loss_sum) {
    if (u.scalar_type() != at::kFloat || u.dim() != 2 || u.size(1) != 2 * d_ || u.stride(1) != 1 ||
        u.stride(0) != 2 * d_ || u.size(0) < 1)
      throw std::invalid_argument("rows must be a contiguous (R, 2d) float32 tensor of [x, xdot]");
    if (loss_sum.scalar_type() != at::kFloat || loss_sum.numel() != 1)
      throw std::invalid_argument("loss_sum must be a one-element float32 tensor");
    for (Dense& l : enc_) l.bind();
    for (Dense& l : phi_) l.bind();
    for (Tensorial& t : tl_) t.bind();
    const int R = (int)u.size(0);
    const float* rows = u.data_ptr<float>();
    Buffers& bf = buffers(R);
    const float inv_b = 1.0f / (float)batch;
    const int n = enc_.back().out, w = phi_.back().out, ld = 2 * d_;
    // Encoder on [x, ẋ] (and, for the odd objective, on [x, 0] below it).
    const float* enc_in = rows;
    int RE = R;
    if (odd_) {
      RE = 2 * R;
      float* e = bf.enc_in.data();
      std::memcpy(e, rows, sizeof(float) * R * ld);
      for (int r = 0; r < R; ++r) std::memcpy(e + (size_t)(R + r) * ld, rows + (size_t)r * ld, sizeof(float) * d_);
      enc_in = e;
    }
    const float* a = mlp_forward(enc_, bf.enc_act, enc_in, ld, RE);
    const float* phi = mlp_forward(phi_, bf.phi_act, rows, ld, R);
    // Decoder: tensor layers z ← W(x) z.
    const int L = (int)tl_.size();
    std::vector<const float*> zin(L);
    const float* z = a;
    for (int i = 0; i < L; ++i) {
      zin[i] = z;
      tensor_forward(tl_[i], bf, i, phi, z, R, i < L - 1);
      z = bf.out[i].data();
    }
    // Loss and its gradient wrt the output.
    const float scale = odd_ ? 1.5f : 0.5f;  // odd: 1.5‖ẋ − f(x, a)‖² + ‖g(x, 0)‖² (FusedStep._odd_exact)
    float* diff = bf.diff.data();
    double sq = 0.0;
    for (int r = 0; r < R; ++r)
      for (int c = 0; c < d_; ++c) {
        const float e = z[(size_t)r * d_ + c] - rows[(size_t)r * ld + d_ + c];
        sq += (double)e * e;
        diff[(size_t)r * d_ + c] = e * (2.0f * scale * inv_b);
      }
    double sq0 = 0.0;
    float* ga = bf.ga.data();  // (RE, n): ∂/∂a, both halves for odd
    if (odd_) {
      const float* a0 = a + (size_t)R * n;
      for (int k = 0; k < R * n; ++k) {
        sq0 += (double)a0[k] * a0[k];
        ga[R * n + k] = a0[k] * (2.0f * inv_b);
      }
    }
    *loss_sum.data_ptr<float>() += (float)((scale * sq + sq0) / (double)batch);
    // Backward through the tensor layers, last first.
    float* gphi = bf.gphi.data();
    std::memset(gphi, 0, sizeof(float) * R * w);
    const float* gl = diff;
    for (int i = L - 1; i >= 0; --i) {
      float* gz = i > 0 ? bf.gz[i].data() : ga;  // the first layer's ∂z is ∂a
      tensor_backward(tl_[i], bf, i, phi, zin[i], gl, gphi, gz, R);
      if (i > 0) {  // through the tanh that made z (no bias on the action path)
        const float* y = zin[i];
        for (int k = 0; k < R * tl_[i].m; ++k) gz[k] *= 1.0f - y[k] * y[k];
        gl = gz;
      }
    }
    mlp_backward(phi_, bf.phi_act, rows, ld, gphi, R, bf);
    mlp_backward(enc_, bf.enc_act, enc_in, ld, ga, RE, bf);
  }

  // Adam (torch.optim.Adam's maths, no weight decay) on flat elements [start, stop) at step t,
  // after adding `others` (the other processes' gradients) to this one, in that order.
  static void adam(Tensor param, Tensor grad, Tensor m, Tensor v, std::vector<Tensor> others, int64_t start,
                   int64_t stop, int64_t t, double lr, double beta1, double beta2, double eps) {
    float* __restrict p = param.data_ptr<float>();
    float* __restrict g = grad.data_ptr<float>();
    float* __restrict mm = m.data_ptr<float>();
    float* __restrict vv = v.data_ptr<float>();
    // All but the last other gradient are added in place; the last one (the only one with
    // two processes) is added in the Adam pass itself, which saves a pass over the gradient.
    const float* __restrict last = nullptr;
    for (size_t q = 0; q < others.size(); ++q) {
      const float* __restrict og = others[q].data_ptr<float>();
      if (q + 1 == others.size()) {
        last = og;
        break;
      }
      for (int64_t e = start; e < stop; ++e) g[e] += og[e];
    }
    const float b1 = (float)beta1, b2 = (float)beta2, epsf = (float)eps;
    const float step_size = (float)(lr / (1.0 - std::pow(beta1, (double)t)));
    const float inv_bc2_sqrt = (float)(1.0 / std::sqrt(1.0 - std::pow(beta2, (double)t)));
    auto update = [&](int64_t e, float ge) {
      const float me = mm[e] + (1.0f - b1) * (ge - mm[e]);  // lerp, as torch's fused kernel
      const float ve = b2 * vv[e] + (1.0f - b2) * ge * ge;
      mm[e] = me;
      vv[e] = ve;
      p[e] -= step_size * me / (std::sqrt(ve) * inv_bc2_sqrt + epsf);
    };
    if (last)
      for (int64_t e = start; e < stop; ++e) update(e, g[e] + last[e]);
    else
      for (int64_t e = start; e < stop; ++e) update(e, g[e]);
  }

 private:
  Buffers& buffers(int R) {
    auto it = bufs_.find(R);
    if (it != bufs_.end()) return *it->second;
    auto b = std::make_unique<Buffers>();
    const int RE = odd_ ? 2 * R : R;
    for (const Dense& l : enc_) b->enc_act.emplace_back((size_t)RE * l.out);
    for (const Dense& l : phi_) b->phi_act.emplace_back((size_t)R * l.out);
    int widest = 0;
    for (const Dense& l : enc_) widest = std::max({widest, l.in, l.out});
    for (const Dense& l : phi_) widest = std::max({widest, l.in, l.out});
    for (const Tensorial& t : tl_) {
      b->out.emplace_back((size_t)R * t.h);
      b->outer.emplace_back((size_t)R * t.w * (t.narrow() ? t.m : t.h));  // φ⊗z, or g⊗φ
      b->inner.emplace_back((size_t)(t.narrow() ? std::min(R, GO_ROWS) * t.w * t.m : R * t.h * t.w));  // g·H̄, z·Hᵀ
      b->gz.emplace_back((size_t)R * t.m);
    }
    if (odd_) b->enc_in.assign((size_t)RE * 2 * d_, 0.0f);  // the ẋ columns of the copy stay 0
    b->ga.resize((size_t)RE * enc_.back().out);
    b->p0.resize((size_t)RE * widest);
    b->p1.resize((size_t)RE * widest);
    b->gphi.resize((size_t)R * phi_.back().out);
    b->diff.resize((size_t)R * d_);
    return *(bufs_[R] = std::move(b));
  }

  static const float* mlp_forward(const std::vector<Dense>& net, std::vector<std::vector<float>>& act,
                                  const float* in, int ld, int R) {
    for (size_t i = 0; i < net.size(); ++i) {
      const Dense& l = net[i];
      float* y = act[i].data();
      gemm(false, true, R, l.out, l.in, 1.0f, in, ld, l.W, l.in, 0.0f, y, l.out);
      for (int r = 0; r < R; ++r) {
        if (l.tanh)
          tanh_row(y + (size_t)r * l.out, l.b, l.out);
        else
          add_row(y + (size_t)r * l.out, l.b, l.out);
      }
      in = y;
      ld = l.out;
    }
    return in;
  }

  // gout (R, out of the last layer; not p0/p1) is overwritten; gradients go to each layer's gW, gb.
  static void mlp_backward(const std::vector<Dense>& net, std::vector<std::vector<float>>& act,
                           const float* in0, int ld0, float* gout, int R, Buffers& bf) {
    float* g = gout;
    for (int i = (int)net.size() - 1; i >= 0; --i) {
      const Dense& l = net[i];
      tanh_backward_sum(g, act[i].data(), l.gb, R, l.out, l.tanh);
      const float* in = i > 0 ? act[i - 1].data() : in0;
      const int ld = i > 0 ? net[i - 1].out : ld0;
      gemm(true, false, l.out, l.in, R, 1.0f, g, l.out, in, ld, 0.0f, l.gW, l.in);
      if (i == 0) return;
      float* gin = g == bf.p0.data() ? bf.p1.data() : bf.p0.data();
      gemm(false, false, R, l.in, l.out, 1.0f, g, l.out, l.W, l.in, 0.0f, gin, l.in);
      g = gin;
    }
  }

  static void tensor_forward(const Tensorial& t, Buffers& bf, int i, const float* phi, const float* z, int R,
                             bool tanh) {
    const int h = t.h, w = t.w, m = t.m;
    float* out = bf.out[i].data();
    if (t.narrow()) {  // out = (φ⊗z) H̄ᵀ, H̄ = H as (h, w·m)
      float* P = bf.outer[i].data();
      for (int r = 0; r < R; ++r) {
        const float* zr = z + (size_t)r * m;
        for (int j = 0; j < w; ++j) {
          const float pj = phi[(size_t)r * w + j];
          float* __restrict pr = P + ((size_t)r * w + j) * m;
          for (int k = 0; k < m; ++k) pr[k] = pj * zr[k];
        }
      }
      gemm(false, true, R, h, w * m, 1.0f, P, w * m, t.H, w * m, 0.0f, out, h);
    } else {  // Y = z H_(hw×m)ᵀ, then out_i = Σ_j Y_ij φ_j
      float* Y = bf.inner[i].data();
      gemm(false, true, R, h * w, m, 1.0f, z, m, t.H, m, 0.0f, Y, h * w);
      for (int r = 0; r < R; ++r) {
        const float* pr = phi + (size_t)r * w;
        for (int o = 0; o < h; ++o) {
          const float* __restrict yr = Y + ((size_t)r * h + o) * w;
          float s = 0.0f;
#pragma omp simd reduction(+ : s)
          for (int j = 0; j < w; ++j) s += yr[j] * pr[j];
          out[(size_t)r * h + o] = s;
        }
      }
    }
    gemm(false, true, R, h, m, 1.0f, z, m, t.Bm, m, 1.0f, out, h);  // + z Bᵀ
    if (tanh)
      for (int r = 0; r < R; ++r) tanh_row(out + (size_t)r * h, nullptr, h);
  }

  // g (R, h): ∂/∂ of the layer's output (before its tanh). Writes ∂H, ∂B, adds ∂φ to gphi,
  // writes ∂z (R, m) to gz.
  static void tensor_backward(const Tensorial& t, Buffers& bf, int i, const float* phi, const float* z,
                              const float* g, float* gphi, float* gz, int R) {
    const int h = t.h, w = t.w, m = t.m;
    gemm(true, false, h, m, R, 1.0f, g, h, z, m, 0.0f, t.gB, m);  // ∂B = gᵀ z
    if (t.narrow()) {
      const float* P = bf.outer[i].data();
      gemm(true, false, h, w * m, R, 1.0f, g, h, P, w * m, 0.0f, t.gH, w * m);  // ∂H̄ = gᵀ (φ⊗z)
      float* GO = bf.inner[i].data();  // g H̄: (R, w, m), a block of rows at a time, so it stays in cache
      for (int r0 = 0; r0 < R; r0 += GO_ROWS) {
        const int rb = std::min(GO_ROWS, R - r0);
        gemm(false, false, rb, w * m, h, 1.0f, g + (size_t)r0 * h, h, t.H, w * m, 0.0f, GO, w * m);
        contract_go(GO, phi + (size_t)r0 * w, z + (size_t)r0 * m, gphi + (size_t)r0 * w, gz + (size_t)r0 * m, rb,
                    w, m);
      }
    } else {
      float* PG = bf.outer[i].data();  // g⊗φ: (R, h·w)
      for (int r = 0; r < R; ++r)
        for (int o = 0; o < h; ++o) {
          const float go = g[(size_t)r * h + o];
          float* __restrict pg = PG + ((size_t)r * h + o) * w;
          const float* __restrict pr = phi + (size_t)r * w;
          for (int j = 0; j < w; ++j) pg[j] = go * pr[j];
        }
      gemm(true, false, h * w, m, R, 1.0f, PG, h * w, z, m, 0.0f, t.gH, m);  // ∂H = (g⊗φ)ᵀ z
      gemm(false, false, R, m, h * w, 1.0f, PG, h * w, t.H, m, 0.0f, gz, m);  // ∂z = (g⊗φ) H
      const float* Y = bf.inner[i].data();  // forward's z Hᵀ: ∂φ_j = Σ_o g_o Y_oj
      for (int r = 0; r < R; ++r) {
        float* __restrict gpr = gphi + (size_t)r * w;
        for (int o = 0; o < h; ++o) {
          const float go = g[(size_t)r * h + o];
          const float* __restrict yr = Y + ((size_t)r * h + o) * w;
          for (int j = 0; j < w; ++j) gpr[j] += go * yr[j];
        }
      }
    }
    gemm(false, false, R, m, h, 1.0f, g, h, t.Bm, m, 1.0f, gz, m);  // ∂z += g B
  }

  bool odd_;
  int d_ = 0;
  std::vector<Dense> enc_, phi_;
  std::vector<Tensorial> tl_;
  std::map<int, std::unique_ptr<Buffers>> bufs_;
};

std::string find_blas() {
  if (!sgemm_ptr) sgemm_ptr = reinterpret_cast<sgemm_fn>(dlsym(RTLD_DEFAULT, "sgemm_"));
  return sgemm_ptr ? "" : "this torch build exports no sgemm_";
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, mod) {
  mod.def("find_blas", &find_blas, "'' when the BLAS torch links was found, else why not");
  pybind11::class_<SCNStep>(mod, "SCNStep", pybind11::module_local())
      .def(pybind11::init<std::vector<Tensor>, std::vector<bool>, std::vector<Tensor>, std::vector<bool>,
                          std::vector<Tensor>, bool>())
      .def("gradients", &SCNStep::gradients, pybind11::call_guard<pybind11::gil_scoped_release>())
      .def_static("adam", &SCNStep::adam, pybind11::call_guard<pybind11::gil_scoped_release>());
}
