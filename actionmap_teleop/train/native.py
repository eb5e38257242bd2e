"""The native fused step: native_scn.cpp, SCN's plain objective as ATen calls from C++.

Why: at 128-256 rows a fused step is ~150 short operations, and calling each from Python
costs about a microsecond; the same sequence from C++ took 0.79 of the time at 128 rows
(one half of a two-process batch) and 0.90 at 256 here (one forward + backward, one
thread; bench/bench_training.py compares whole epochs). It is the
exact op sequence of FusedStep._plain for SCN, so it writes bit-identical gradients
(test_train_native.py).

Built on first use with torch.utils.cpp_extension (g++ and ninja; about 30 s) into
~/.cache/actionmap_teleop/native/torch-<version>-<source hash>, then loaded from there. `load()` raises
NativeUnavailableError with the reason when it cannot be built, so callers can say so.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType

import torch
from torch import Tensor

SOURCE = Path(__file__).with_name("native_scn.cpp")
_module: ModuleType | None = None


class NativeUnavailableError(RuntimeError):
    """The native step cannot be built or loaded here."""


def covers(kind: str, odd: bool, precision: str) -> bool:
    """Whether the native step implements this objective: SCN, plain loss, fp32."""
    return kind == "scn" and not odd and precision == "fp32"


def load() -> ModuleType:
    """The compiled extension (built once per source and torch version)."""
    global _module
    if _module is None:
        from torch.utils.cpp_extension import load as build

        code = SOURCE.read_bytes()
        tag = hashlib.sha256(code).hexdigest()[:12]
        where = Path.home() / ".cache" / "actionmap_teleop" / "native" / f"torch-{torch.__version__}-{tag}"
        try:
            where.mkdir(parents=True, exist_ok=True)
            # Built from a copy in the cache, so that every checkout of the same source
            # shares one build (ninja rebuilds when a source's path changes).
            source = where / SOURCE.name
            if not source.exists() or source.read_bytes() != code:
                source.write_bytes(code)
            _module = build("actionmap_native_scn", [str(source)], extra_cflags=["-O2"],
                            build_directory=str(where))
        except Exception as err:  # compiler, ninja or headers missing, or a failed build
            last = (str(err).strip().splitlines() or [""])[-1]
            raise NativeUnavailableError(
                f"cannot build the native step ({type(err).__name__}: {last})") from err
    return _module


def _mlp_args(mlp, B: int) -> tuple:
    acts, pre, gin = mlp._buffers(B)
    layers = mlp.layers
    return ([L[0] for L in layers], [L[1] for L in layers], [L[2] for L in layers], [L[3] for L in layers],
            acts, pre, gin, [L[4] for L in layers])


def scn_plain_args(step, rows: int, diff: Tensor) -> tuple:
    """native_scn.scn_plain's arguments but the last four (u, x, ẋ, batch size): the
    FusedStep's weights, gradients and buffers for `rows` rows, referenced, not copied."""
    dec, none = step.dec, torch.empty(0)
    bufs = dec._buffers(rows)
    return (*_mlp_args(step.enc, rows), *_mlp_args(dec.phi, rows),
            [L[0] for L in dec.layers], [L[1] for L in dec.layers], [L[2] for L in dec.layers],
            [L[3] for L in dec.layers], dec.outer_forward, dec.go_route,
            [none if hp is None else hp for hp in dec.hperm],
            [b["out"] for b in bufs], [b["gz"] for b in bufs], [b["gpre"] for b in bufs],
            [b["pzf"] if "pzf" in b else b["y"] for b in bufs],
            [b["go"] if "go" in b else b["pgphi"] for b in bufs],
            [b.get("pgz", none) for b in bufs], *dec._gphi[rows], diff, step.loss_sum)
