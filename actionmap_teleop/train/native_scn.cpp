// SCN's plain training objective (fp32) as ATen calls from C++: train/fused.py's
// FusedStep._plain for an SCN map, op for op (the same buffers, routes and order, so the
// same bits), without Python between the ~150 operations of a step. Built on first use by
// train/native.py; FusedStep(native=True) calls it.
#include <torch/extension.h>
using at::Tensor;
using TL = std::vector<Tensor>;

struct MLP { TL W, b, gW, gb, acts, pre, gin; std::vector<bool> tanh; };

static MLP mk(TL W, TL b, TL gW, TL gb, TL acts, TL pre, TL gin, std::vector<bool> tanh) {
  return MLP{W, b, gW, gb, acts, pre, gin, tanh};
}

static Tensor mlp_fwd(MLP& n, Tensor u) {
  for (size_t i = 0; i < n.W.size(); ++i) {
    at::addmm_out(n.acts[i], n.b[i], u, n.W[i].t());
    if (n.tanh[i]) n.acts[i].tanh_();
    u = n.acts[i];
  }
  return u;
}

static void mlp_bwd(MLP& n, Tensor u0, Tensor gout) {
  for (int i = (int)n.W.size() - 1; i >= 0; --i) {
    Tensor g = n.tanh[i] ? at::tanh_backward_out(n.pre[i], gout, n.acts[i]) : gout;
    Tensor u = i > 0 ? n.acts[i - 1] : u0;
    at::mm_out(n.gW[i], g.t(), u);
    at::sum_out(n.gb[i], g, {0});
    if (i == 0) return;
    gout = at::mm_out(n.gin[i], g, n.W[i]);
  }
}

void scn_plain(TL eW, TL eb, TL egW, TL egb, TL eacts, TL epre, TL egin, std::vector<bool> etanh,
               TL pW, TL pb, TL pgW, TL pgb, TL pacts, TL ppre, TL pgin, std::vector<bool> ptanh,
               TL H, TL Bm, TL gH, TL gB, std::vector<bool> outer, std::vector<bool> gor, TL hperm,
               TL out, TL gzb, TL gpre, TL pzf_or_y, TL go_or_pgphi, TL pgz,
               Tensor gphi, Tensor tmp, Tensor diff, Tensor loss_sum, Tensor u, Tensor x, Tensor xdot,
               double Bn) {
  MLP enc = mk(eW, eb, egW, egb, eacts, epre, egin, etanh);
  MLP phin = mk(pW, pb, pgW, pgb, pacts, ppre, pgin, ptanh);
  const int64_t B = x.size(0);
  Tensor a = mlp_fwd(enc, u);
  Tensor phi = mlp_fwd(phin, x);
  const int L = H.size();
  TL inputs(L);
  Tensor z = a;
  for (int i = 0; i < L; ++i) {
    int64_t h = H[i].size(0), w = H[i].size(1), m = H[i].size(2);
    inputs[i] = z;
    if (outer[i]) {
      Tensor p = at::mul_out(pzf_or_y[i], phi.unsqueeze(2), z.unsqueeze(1));
      at::mm_out(out[i], p.view({B, w * m}), H[i].view({h, w * m}).t());
    } else {
      Tensor y = at::mm_out(pzf_or_y[i], z, H[i].view({h * w, m}).t());
      Tensor o = out[i].unsqueeze(2);
      at::bmm_out(o, y.view({B, h, w}), phi.unsqueeze(2));
    }
    out[i].addmm_(z, Bm[i].t());
    if (i < L - 1) out[i].tanh_();
    z = out[i];
  }
  at::sub_out(diff, z, xdot);
  Tensor dv = diff.view({-1});
  loss_sum.add_(at::dot(dv, dv), 0.5 / Bn);
  diff.mul_(1.0 / Bn);
  Tensor g = diff;
  bool first = true;
  for (int i = L - 1; i >= 0; --i) {
    int64_t h = H[i].size(0), w = H[i].size(1), m = H[i].size(2);
    Tensor zi = inputs[i];
    Tensor target = first ? gphi : tmp;
    at::mm_out(gB[i], g.t(), zi);
    Tensor gz;
    if (gor[i]) {
      Tensor gHv = gH[i].view({h, w * m});
      at::mm_out(gHv, g.t(), pzf_or_y[i].view({B, w * m}));
      Tensor go = at::mm_out(go_or_pgphi[i], g, H[i].view({h, w * m})).view({B, w, m});
      Tensor t1 = target.unsqueeze(1);
      at::bmm_out(t1, zi.unsqueeze(1), go.transpose(1, 2));
      Tensor g1 = gzb[i].unsqueeze(1);
      gz = at::bmm_out(g1, phi.unsqueeze(1), go).squeeze(1);
    } else {
      Tensor pgphi = at::mul_out(go_or_pgphi[i], g.unsqueeze(2), phi.unsqueeze(1)).view({B, h * w});
      if (outer[i]) {
        Tensor gHv = gH[i].view({h, w * m});
        at::mm_out(gHv, g.t(), pzf_or_y[i].view({B, w * m}));
      } else {
        Tensor gHv = gH[i].view({h * w, m});
        at::mm_out(gHv, pgphi.t(), zi);
      }
      gz = at::mm_out(gzb[i], pgphi, H[i].view({h * w, m}));
      Tensor pg = at::mul_out(pgz[i], g.unsqueeze(2), zi.unsqueeze(1)).view({B, h * m});
      hperm[i].copy_(H[i].permute({0, 2, 1}));
      at::mm_out(target, pg, hperm[i].view({h * m, w}));
    }
    if (!first) gphi.add_(tmp);
    first = false;
    gz.addmm_(g, Bm[i]);
    g = i > 0 ? at::tanh_backward_out(gpre[i], gz, zi) : gz;
  }
  mlp_bwd(phin, x, gphi);
  mlp_bwd(enc, u, g);
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, mod) { mod.def("scn_plain", &scn_plain); }
