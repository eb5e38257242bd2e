"""The fast training step: a hand-written forward + backward and one Adam update per mini-batch.

Why: a mini-batch is only 256 tuples, so the textbook loop (autograd, per-parameter Adam)
spends most of its time on per-operation overhead, not arithmetic. This step computes
exactly the same objective (maps.losses.map_loss) and the same Adam update, but

* all parameters of encoder and decoder live in ONE flat tensor (the modules' parameters
  become views of it), and so do their gradients, so Adam is a single fused kernel over
  ~140 k numbers instead of ~20 per-tensor updates;
* gradients are written straight into that flat buffer by `out=` GEMMs (no zero_grad,
  no autograd graph, no temporaries): every activation buffer is preallocated per batch
  size;
* a tensor layer is one GEMM of the outer products φ(x) ⊗ z (B, w·m) with H̄ᵀ, and its
  backward is three GEMMs and two small batched products;
* the "(Loss)" regulariser uses the decoders' structure where it is exact: SCN and SCL
  are odd in a and zero at a = 0 by construction, so f(x, −a) = −f(x, a) and f(x, 0) = 0
  in floating point too; their regularised objective is 1.5·‖ẋ − f(x, a)‖² + ‖g(x, 0)‖²
  (per sample, batch mean) and the decoder runs once per step. AE runs the full 3-copy
  batch, as map_loss does.

The maths is that of the reference loop (train.loop: the definition; its docstring says
which objective each implementation covers); only rounding differs (test_train_fast_loop.py
compares them step by step). Deterministic for a given torch thread count. All in fp32
(a bf16-operand option timed slower on the only CPU it ran on, which had no bf16 hardware,
and was removed: README, "Which path trains").
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from ..maps.models import AEDecoder, Encoder, SCLDecoder, SCNDecoder

GO_ROUTE_RATIO = 1.0
_tanh_backward = torch.ops.aten.tanh_backward.grad_input  # grad · (1 − y²) in one kernel


class FlatParameters:
    """All parameters of `modules` as views of one flat tensor, gradients likewise.

    After construction the modules still work as usual (forward, state_dict, in-place
    Lipschitz projection), but their weights live in `self.param`; `release()` gives each
    parameter its own storage again (do it before handing the modules out).
    """

    def __init__(self, modules: list[nn.Module], adopt: tuple[Tensor, Tensor] | None = None) -> None:
        """adopt=(param, grad): use these flat tensors (e.g. in shared memory, filled by
        another process) instead of new ones; the modules' own values are then dropped."""
        self.params = [p for m in modules for p in m.parameters()]
        total = sum(p.numel() for p in self.params)
        dtype = self.params[0].dtype
        if adopt is None:
            self.param = nn.Parameter(torch.empty(total, dtype=dtype))
            self.param.grad = torch.zeros(total, dtype=dtype)
        else:
            if any(t.shape != (total,) or t.dtype != dtype for t in adopt):
                raise ValueError(f"adopted flat tensors must be ({total},) {dtype}")
            self.param = nn.Parameter(adopt[0])
            self.param.grad = adopt[1]
        self.grads: dict[int, Tensor] = {}
        off = 0
        flat, grad = self.param.data, self.param.grad
        for p in self.params:
            n = p.numel()
            if adopt is None:
                flat[off : off + n].copy_(p.data.reshape(-1))
            p.data = flat[off : off + n].view_as(p)
            self.grads[id(p)] = grad[off : off + n].view_as(p)
            off += n

    def grad_of(self, p: Tensor) -> Tensor:
        return self.grads[id(p)]

    def snapshot(self) -> Tensor:
        return self.param.data.clone()

    def restore(self, snapshot: Tensor) -> None:
        self.param.data.copy_(snapshot)

    def share_memory(self) -> None:
        """Move weights and gradients to shared memory (the modules' views follow)."""
        self.param.data.share_memory_()
        self.param.grad.share_memory_()

    def release(self) -> None:
        for p in self.params:
            p.data = p.data.clone()


class _MLP:
    """Dense layers of an nn.Sequential of Linear/Tanh, forward and backward with preallocated buffers."""

    def __init__(self, seq: nn.Sequential, flat: FlatParameters) -> None:
        mods = list(seq)
        self.layers: list[tuple[Tensor, Tensor, Tensor, Tensor, bool]] = []
        for i, m in enumerate(mods):
            if isinstance(m, nn.Linear):
                tanh = i + 1 < len(mods) and isinstance(mods[i + 1], nn.Tanh)
                W, b = m.weight.data, m.bias.data
                self.layers.append((W, b, flat.grad_of(m.weight), flat.grad_of(m.bias), tanh))
            elif not isinstance(m, nn.Tanh):
                raise TypeError(f"fused step supports Linear/Tanh stacks, got {type(m).__name__}")
        self.out_features = self.layers[-1][0].shape[0]
        self._bufs: dict[int, tuple[list[Tensor], list[Tensor], list[Tensor]]] = {}

    def _buffers(self, B: int) -> tuple[list[Tensor], list[Tensor], list[Tensor]]:
        bufs = self._bufs.get(B)
        if bufs is None:
            dtype = self.layers[0][0].dtype
            acts = [torch.empty(B, W.shape[0], dtype=dtype) for W, *_ in self.layers]
            pre = [torch.empty(B, W.shape[0], dtype=dtype) for W, *_ in self.layers]
            gin = [torch.empty(B, W.shape[1], dtype=dtype) for W, *_ in self.layers]
            bufs = self._bufs[B] = (acts, pre, gin)
        return bufs

    def forward(self, u: Tensor) -> Tensor:
        acts = self._buffers(u.shape[0])[0]
        for (W, b, _, _, tanh), out in zip(self.layers, acts, strict=True):
            torch.addmm(b, u, W.t(), out=out)
            if tanh:
                out.tanh_()
            u = out
        return u

    def backward(self, u0: Tensor, gout: Tensor, input_grad: bool) -> Tensor | None:
        """Parameter gradients into the flat buffer; returns ∂/∂input when input_grad."""
        acts, pre, gin = self._buffers(u0.shape[0])
        for i in range(len(self.layers) - 1, -1, -1):
            W, _, gW, gb, tanh = self.layers[i]
            g = _tanh_backward(gout, acts[i], grad_input=pre[i]) if tanh else gout
            u = acts[i - 1] if i > 0 else u0
            torch.mm(g.t(), u, out=gW)
            torch.sum(g, 0, out=gb)
            if i == 0 and not input_grad:
                return None
            gout = torch.mm(g, W, out=gin[i])
        return gout


class _SCN:
    """SCN decoder: φ MLP, then tensor layers z <- W(x) z (tanh between them).

    A tensor layer (H: h×w×m) contracts φ (w), z (m) and its output gradient g (h) with H.
    Each of its products is done as ONE GEMM against a reshaped H, with whichever outer
    product (φ⊗z, g⊗φ or g⊗z, built by a broadcast multiply) is smallest for the layer's
    shape, because building outer products, not the GEMMs, is what costs the most here:
        s  = (φ⊗z) H̄ᵀ              or  Σ_j φ_j · (z H_(hw×m)ᵀ)_(·j)     (forward, + z Bᵀ)
        ∂H = gᵀ (φ⊗z)               or  (g⊗φ)ᵀ z
        ∂z = (g⊗φ) H_(hw×m)         or  Σ_j φ_j (g H̄)_(j·)              (+ g B)
        ∂φ = (g⊗z) H_(hm×w)         or  Σ_k z_k (g H̄)_(·k)
    """

    def __init__(self, dec: SCNDecoder, flat: FlatParameters) -> None:
        self.phi = _MLP(dec.phi, flat)
        self.layers = [(L.H.data, L.B.data, flat.grad_of(L.H), flat.grad_of(L.B)) for L in dec.layers]
        w = self.phi.out_features
        # Per layer: build φ⊗z in forward (else the z-first contraction), and use g·H̄ ("go")
        # for ∂z, ∂φ when the input is narrower than the output (else g⊗φ and g⊗z).
        self.outer_forward = [H.shape[2] <= H.shape[0] for H, *_ in self.layers]
        self.go_route = [H.shape[2] <= GO_ROUTE_RATIO * H.shape[0] for H, *_ in self.layers]
        self.hperm = [None if go else torch.empty(H.shape[0], H.shape[2], w)
                      for (H, *_), go in zip(self.layers, self.go_route, strict=True)]
        self._bufs: dict[int, list[dict[str, Tensor]]] = {}
        self._gphi: dict[int, tuple[Tensor, Tensor]] = {}

    def _buffers(self, B: int) -> list[dict[str, Tensor]]:
        bufs = self._bufs.get(B)
        if bufs is None:
            w = self.phi.out_features
            bufs = []
            for (H, *_), outer, go in zip(self.layers, self.outer_forward, self.go_route, strict=True):
                h, _, m = H.shape
                b = {"out": torch.empty(B, h), "gz": torch.empty(B, m), "gpre": torch.empty(B, m)}
                if outer:
                    b["pzf"] = torch.empty(B, w, m)
                else:
                    b["y"] = torch.empty(B, h * w)
                if go:
                    b["go"] = torch.empty(B, w * m)
                else:
                    b["pgphi"] = torch.empty(B, h, w)
                    b["pgz"] = torch.empty(B, h, m)
                bufs.append(b)
            self._bufs[B] = bufs
            self._gphi[B] = (torch.empty(B, w), torch.empty(B, w))
        return bufs

    def forward(self, x: Tensor, a: Tensor) -> Tensor:
        B = x.shape[0]
        bufs = self._buffers(B)
        phi = self.phi.forward(x)
        self._phi, self._inputs = phi, []
        z = a
        last = len(self.layers) - 1
        for i, (H, Bm, _, _) in enumerate(self.layers):
            h, w, m = H.shape
            b = bufs[i]
            self._inputs.append(z)
            out = b["out"]
            if self.outer_forward[i]:
                p = torch.mul(phi.unsqueeze(2), z.unsqueeze(1), out=b["pzf"])
                torch.mm(p.view(B, w * m), H.view(h, w * m).t(), out=out)
            else:
                y = torch.mm(z, H.view(h * w, m).t(), out=b["y"])
                torch.bmm(y.view(B, h, w), phi.unsqueeze(2), out=out.unsqueeze(2))
            out.addmm_(z, Bm.t())
            if i < last:
                out.tanh_()
            z = out
        return z

    def backward(self, x: Tensor, gy: Tensor) -> Tensor:
        """Parameter gradients; returns ∂/∂a."""
        B = x.shape[0]
        bufs = self._buffers(B)
        gphi, tmp = self._gphi[B]
        phi = self._phi
        g = gy
        first = True
        for i in range(len(self.layers) - 1, -1, -1):
            H, Bm, gH, gB = self.layers[i]
            h, w, m = H.shape
            b = bufs[i]
            z = self._inputs[i]
            target = gphi if first else tmp
            torch.mm(g.t(), z, out=gB)
            if self.go_route[i]:
                torch.mm(g.t(), b["pzf"].view(B, w * m), out=gH.view(h, w * m))
                go = torch.mm(g, H.view(h, w * m), out=b["go"]).view(B, w, m)
                torch.bmm(z.unsqueeze(1), go.transpose(1, 2), out=target.unsqueeze(1))
                gz = torch.bmm(phi.unsqueeze(1), go, out=b["gz"].unsqueeze(1)).squeeze(1)
            else:
                pgphi = torch.mul(g.unsqueeze(2), phi.unsqueeze(1), out=b["pgphi"]).view(B, h * w)
                if self.outer_forward[i]:
                    torch.mm(g.t(), b["pzf"].view(B, w * m), out=gH.view(h, w * m))
                else:
                    torch.mm(pgphi.t(), z, out=gH.view(h * w, m))
                gz = torch.mm(pgphi, H.view(h * w, m), out=b["gz"])
                pgz = torch.mul(g.unsqueeze(2), z.unsqueeze(1), out=b["pgz"]).view(B, h * m)
                hperm = self.hperm[i]
                hperm.copy_(H.permute(0, 2, 1))
                torch.mm(pgz, hperm.view(h * m, w), out=target)
            if not first:
                gphi.add_(tmp)
            first = False
            gz.addmm_(g, Bm)
            g = _tanh_backward(gz, z, grad_input=b["gpre"]) if i > 0 else gz
        self.phi.backward(x, gphi, input_grad=False)
        return g


class _SCL:
    """SCL decoder: f = h(x) a with h an MLP reshaped to (d, n)."""

    def __init__(self, dec: SCLDecoder, flat: FlatParameters) -> None:
        self.net = _MLP(dec.net, flat)
        self.d, self.n = dec.state_dim, dec.action_dim
        self._bufs: dict[int, tuple[Tensor, Tensor, Tensor]] = {}

    def _buffers(self, B: int) -> tuple[Tensor, Tensor, Tensor]:
        bufs = self._bufs.get(B)
        if bufs is None:
            bufs = self._bufs[B] = (torch.empty(B, self.d, 1), torch.empty(B, self.d, self.n),
                                    torch.empty(B, 1, self.n))
        return bufs

    def forward(self, x: Tensor, a: Tensor) -> Tensor:
        y, _, _ = self._buffers(x.shape[0])
        self._M = self.net.forward(x).view(-1, self.d, self.n)
        self._a = a
        return torch.bmm(self._M, a.unsqueeze(2), out=y).squeeze(2)

    def backward(self, x: Tensor, gy: Tensor) -> Tensor:
        _, gM, ga = self._buffers(x.shape[0])
        torch.mul(gy.unsqueeze(2), self._a.unsqueeze(1), out=gM)
        torch.bmm(gy.unsqueeze(1), self._M, out=ga)
        self.net.backward(x, gM.view(x.shape[0], -1), input_grad=False)
        return ga.squeeze(1)


class _AE:
    """AE decoder: an MLP on [x, a]."""

    def __init__(self, dec: AEDecoder, flat: FlatParameters) -> None:
        self.net = _MLP(dec.net, flat)
        self.d = self.net.out_features
        self._bufs: dict[int, Tensor] = {}

    def input_buffer(self, B: int) -> Tensor:
        buf = self._bufs.get(B)
        if buf is None:
            n_in = self.net.layers[0][0].shape[1]
            buf = self._bufs[B] = torch.zeros(B, n_in)
        return buf

    def forward_filled(self, u: Tensor) -> Tensor:
        return self.net.forward(u)

    def backward_filled(self, u: Tensor, gy: Tensor) -> Tensor:
        """∂/∂a for the input [x, a] in `u` (its action columns)."""
        return self.net.backward(u, gy, input_grad=True)[:, self.d :]


class _FlatAdam:
    """torch.optim.Adam (defaults: betas 0.9/0.999, eps 1e-8, no weight decay) over the flat
    parameter, calling the kernel Adam(fused=True) runs, without the optimiser's per-step
    Python bookkeeping; or, native=True, train.native's loop (the same maths)."""

    def __init__(self, flat: FlatParameters, lr: float, betas=(0.9, 0.999), eps: float = 1e-8,
                 native: bool = False) -> None:
        self.p, self.g = flat.param.data, flat.param.grad
        self.m, self.v = torch.zeros_like(self.p), torch.zeros_like(self.p)
        self.t = torch.zeros((), dtype=torch.float32)
        self.steps = 0
        self.lr, self.betas, self.eps = lr, betas, eps
        self.native = None
        if native:
            from .native import adam

            self.native = adam

    def step(self, part: slice = slice(None), others: list[Tensor] = ()) -> None:
        """One Adam step of the elements `part` of the flat parameter (all by default) with the
        gradient plus `others` (flat gradients of the same parameter), added in that order
        (the sum may be left in the gradient). Data-parallel processes each step their own
        part (train.data_parallel)."""
        self.steps += 1
        if self.native is not None:
            start, stop, _ = part.indices(self.p.numel())
            self.native(self.p, self.g, self.m, self.v, list(others), start, stop, self.steps, self.lr,
                        self.betas[0], self.betas[1], self.eps)
            return
        acc = self.g[part]
        for g in others:
            acc.add_(g[part])
        self.t.add_(1)
        torch._fused_adam_(
            [self.p[part]], [acc], [self.m[part]], [self.v[part]], [], [self.t], lr=self.lr,
            beta1=self.betas[0], beta2=self.betas[1], weight_decay=0.0, eps=self.eps, amsgrad=False,
            maximize=False,
        )


class FusedStep:
    """One optimiser step of map_loss + Adam on a mini-batch, hand-fused (see the module docstring).

    Call `step(u, x, xdot)` with u = [x, ẋ] (B, 2d), x (B, d), ẋ (B, d), all normalised,
    contiguous; it updates the weights and adds the batch objective to `loss_sum` (a 0-dim
    tensor, read once per epoch so a step never waits on `.item()`).
    """

    def __init__(self, encoder: Encoder, decoder: nn.Module, lr: float, odd: bool,
                 adopt: tuple[Tensor, Tensor] | None = None, native: bool = False) -> None:
        self.flat = FlatParameters([encoder, decoder], adopt=adopt)
        if native:
            from . import native as native_step

            if not native_step.covers(getattr(decoder, "kind", "")):
                raise ValueError("the native step covers SCN maps, in fp32")
        self.adam = _FlatAdam(self.flat, lr, native=native)
        self.enc = _MLP(encoder.net, self.flat)
        self.odd = odd
        if isinstance(decoder, SCNDecoder):
            self.dec, self.kind = _SCN(decoder, self.flat), "scn"
        elif isinstance(decoder, SCLDecoder):
            self.dec, self.kind = _SCL(decoder, self.flat), "scl"
        elif isinstance(decoder, AEDecoder):
            self.dec, self.kind = _AE(decoder, self.flat), "ae"
        else:
            raise TypeError(f"no fused step for {type(decoder).__name__}")
        self.loss_sum = torch.zeros(())
        self._bufs: dict[int, dict[str, Tensor]] = {}
        # native=True: SCN's step runs in C++ on the same weights and gradients (train.native).
        self.native = native_step.scn_step(self) if native else None

    def _buffers(self, B: int) -> dict[str, Tensor]:
        bufs = self._bufs.get(B)
        if bufs is None:
            d = self.enc.layers[0][0].shape[1] // 2
            n = self.enc.out_features
            bufs = {"diff": torch.empty(B, d), "ga2": torch.empty(2 * B, n),
                    "enc_in": torch.zeros(2 * B, 2 * d),  # [x, ẋ; x, 0]: the ẋ of the copy stays 0
                    "target3": torch.zeros(3 * B, d), "diff3": torch.empty(3 * B, d)}
            self._bufs[B] = bufs
        return bufs

    @torch.no_grad()
    def step(self, u: Tensor, x: Tensor, xdot: Tensor) -> None:
        self.gradients(u, x, xdot, x.shape[0])
        self.adam.step()

    @torch.no_grad()
    def gradients(self, u: Tensor, x: Tensor, xdot: Tensor, batch: int) -> None:
        """Write into flat.grad the gradient of these rows' share of the objective of a
        mini-batch of `batch` rows (the batch mean: their terms / batch), and add that
        share to loss_sum. Rows of one batch split over processes add up to the batch's
        gradient (train.data_parallel)."""
        if self.native is not None:
            self.native.gradients(u, batch, self.loss_sum)
        elif not self.odd:
            self._plain(u, x, xdot, batch)
        elif self.kind == "ae":
            self._odd_ae(u, x, xdot, batch)
        else:
            self._odd_exact(u, x, xdot, batch)

    def _decode(self, x: Tensor, a: Tensor) -> tuple[Tensor, Tensor | None]:
        if self.kind == "ae":
            buf = self.dec.input_buffer(x.shape[0])
            buf[:, : self.dec.d].copy_(x)
            buf[:, self.dec.d :].copy_(a)
            return self.dec.forward_filled(buf), buf
        return self.dec.forward(x, a), None

    def _decode_backward(self, x: Tensor, u_dec: Tensor | None, gy: Tensor) -> Tensor:
        if self.kind == "ae":
            return self.dec.backward_filled(u_dec, gy)
        return self.dec.backward(x, gy)

    # In the three objectives below, R = x.shape[0] rows are this call's share of a
    # mini-batch of B rows: buffers and slices use R, the batch mean divides by B.
    def _plain(self, u: Tensor, x: Tensor, xdot: Tensor, B: int) -> None:
        diff = self._buffers(x.shape[0])["diff"]
        a = self.enc.forward(u)
        y, u_dec = self._decode(x, a)
        torch.sub(y, xdot, out=diff)
        self.loss_sum.add_(torch.dot(diff.view(-1), diff.view(-1)), alpha=0.5 / B)
        diff.mul_(1.0 / B)
        ga = self._decode_backward(x, u_dec, diff)
        self.enc.backward(u, ga, input_grad=False)

    def _odd_exact(self, u: Tensor, x: Tensor, xdot: Tensor, B: int) -> None:
        # SCN/SCL: f(x, −a) = −f(x, a), f(x, 0) = 0 exactly, so
        # ½‖ẋ − f_a‖² + ‖−ẋ − f_−a‖² + ‖f_0‖² + ‖g_0‖² = 1.5‖ẋ − f_a‖² + ‖g(x, 0)‖².
        R = x.shape[0]
        bufs = self._buffers(R)
        diff, enc_in, ga2 = bufs["diff"], bufs["enc_in"], bufs["ga2"]
        enc_in[:R].copy_(u)
        enc_in[R:, : x.shape[1]].copy_(x)
        a2 = self.enc.forward(enc_in)
        a, a0 = a2[:R], a2[R:]
        y = self.dec.forward(x, a)
        torch.sub(y, xdot, out=diff)
        self.loss_sum.add_(torch.dot(diff.view(-1), diff.view(-1)), alpha=1.5 / B)
        self.loss_sum.add_(torch.dot(a0.reshape(-1), a0.reshape(-1)), alpha=1.0 / B)
        diff.mul_(3.0 / B)
        ga2[:R].copy_(self.dec.backward(x, diff))
        torch.mul(a0, 2.0 / B, out=ga2[R:])
        self.enc.backward(enc_in, ga2, input_grad=False)

    def _odd_ae(self, u: Tensor, x: Tensor, xdot: Tensor, B: int) -> None:
        # map_loss's batch: decoder on [x; x; x] with [a; −a; 0], targets [ẋ; −ẋ; 0].
        R = x.shape[0]
        bufs = self._buffers(R)
        enc_in, ga2, target, diff = bufs["enc_in"], bufs["ga2"], bufs["target3"], bufs["diff3"]
        d = x.shape[1]
        enc_in[:R].copy_(u)
        enc_in[R:, :d].copy_(x)
        a2 = self.enc.forward(enc_in)
        a, a0 = a2[:R], a2[R:]
        dec_in = self.dec.input_buffer(3 * R)  # its last R rows keep a = 0
        dec_in[:, :d].view(3, R, d).copy_(x.unsqueeze(0).expand(3, R, d))
        dec_in[:R, d:].copy_(a)
        torch.neg(a, out=dec_in[R : 2 * R, d:])
        target[:R].copy_(xdot)
        torch.neg(xdot, out=target[R : 2 * R])
        y = self.dec.forward_filled(dec_in)
        torch.sub(y, target, out=diff)
        da, drest = diff[:R].reshape(-1), diff[R:].reshape(-1)
        self.loss_sum.add_(torch.dot(da, da), alpha=0.5 / B)
        self.loss_sum.add_(torch.dot(drest, drest), alpha=1.0 / B)
        self.loss_sum.add_(torch.dot(a0.reshape(-1), a0.reshape(-1)), alpha=1.0 / B)
        diff[:R].mul_(1.0 / B)
        diff[R:].mul_(2.0 / B)
        g_in = self.dec.backward_filled(dec_in, diff)  # (3R, n): ∂/∂ of the action columns
        torch.sub(g_in[:R], g_in[R : 2 * R], out=ga2[:R])
        torch.mul(a0, 2.0 / B, out=ga2[R:])
        self.enc.backward(enc_in, ga2, input_grad=False)

    def take_loss_sum(self) -> float:
        value = float(self.loss_sum)
        self.loss_sum.zero_()
        return value
