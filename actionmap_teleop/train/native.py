"""The native step: native_scn.cpp, SCN's training step and Adam in C++ over raw buffers.

Why: at 128-256 rows a fused step is ~60 small GEMMs and ~100 elementwise passes, and
through ATen each one costs a dispatch and a pass of its own. The C++ step calls the BLAS
torch links directly and does everything between two GEMMs in one loop (module comment
of native_scn.cpp); Adam, and the data-parallel gradient sum, is one loop too. The maths
is FusedStep's, both objectives of SCN (train.loop's docstring: the reference loop is the
definition, the fused step is tested against it); only rounding differs (test_train_native.py).
The vector kernels (tanh, the ∂z contraction) come in an AVX-512 and an AVX2 + FMA version,
chosen by what -march=native has (tanh: Sleef's with AVX-512; with AVX2 a rational
approximation within 2.2 eps); elsewhere portable loops (std::tanh) take their place, so it
builds and passes test_train_native.py on any x86-64, but only the two vector versions were
measured faster than the fused step, so train.autotune picks it only on those CPUs (the
figures: README, "Which path trains").

Built on first use with torch.utils.cpp_extension (g++ and ninja; about 30 s) for this
CPU (-march=native) into ~/.cache/actionmap_teleop/native/torch-<version>-<hash of source
and CPU>, then loaded from there. `load()` raises NativeUnavailableError with the reason
when it cannot be built, so callers can say so.
"""

from __future__ import annotations

import hashlib
import platform
from pathlib import Path
from types import ModuleType

import torch

SOURCE = Path(__file__).with_name("native_scn.cpp")
# For this CPU; sqrt without errno and `omp simd` reductions, so that those loops vectorise.
CFLAGS = ["-O3", "-march=native", "-mprefer-vector-width=512", "-fno-math-errno", "-fopenmp-simd"]
_module: ModuleType | None = None


class NativeUnavailableError(RuntimeError):
    """The native step cannot be built or loaded here."""


def covers(kind: str) -> bool:
    """Whether the native step implements this map's objectives: SCN (plain or odd loss)."""
    return kind == "scn"


def _cpu_flags() -> bytes:
    """What -march=native depends on: the machine and its CPU's feature flags."""
    flags = b""
    try:
        for line in Path("/proc/cpuinfo").read_bytes().splitlines():
            if line.startswith((b"flags", b"Features")):
                flags = line
                break
    except OSError:
        pass
    return platform.machine().encode() + b"\n" + flags


def build_dir() -> Path:
    """Where this source, these flags and this CPU's build lives, one per torch install.

    The install's path is in the tag: ninja's build commands name torch's include folder, so
    two virtual environments sharing one folder rebuilt it (~30 s) each time the other had
    used it, even in a 2-epoch run that is_built() had promised would not compile.
    """
    code = SOURCE.read_bytes()
    torch_dir = str(Path(torch.__file__).resolve().parent).encode()
    parts = [code, " ".join(CFLAGS).encode(), _cpu_flags(), torch_dir]
    tag = hashlib.sha256(b"\0".join(parts)).hexdigest()[:12]
    return Path.home() / ".cache" / "actionmap_teleop" / "native" / f"torch-{torch.__version__}-{tag}"


def is_built() -> bool:
    """Whether load() finds a finished build (and so costs no compile), or has loaded it."""
    return _module is not None or any(build_dir().glob("actionmap_native_scn*.so"))


def load() -> ModuleType:
    """The compiled extension (built once per source, CPU and torch version)."""
    global _module
    if _module is None:
        from torch.utils.cpp_extension import load as build

        code = SOURCE.read_bytes()
        where = build_dir()
        try:
            where.mkdir(parents=True, exist_ok=True)
            # Built from a copy in the cache, so that every checkout of the same source
            # shares one build (ninja rebuilds when a source's path changes).
            source = where / SOURCE.name
            if not source.exists() or source.read_bytes() != code:
                source.write_bytes(code)
            module = build("actionmap_native_scn", [str(source)], extra_cflags=CFLAGS,
                           build_directory=str(where))
        except Exception as err:  # compiler, ninja or headers missing, or a failed build
            last = (str(err).strip().splitlines() or [""])[-1]
            raise NativeUnavailableError(
                f"cannot build the native step ({type(err).__name__}: {last})") from err
        why = module.find_blas()
        if why:
            raise NativeUnavailableError(f"cannot use the native step: {why}")
        _module = module
    return _module


def _dense(mlp) -> tuple[list, list[bool]]:
    """A train.fused._MLP's weights and gradients, flattened as SCNStep takes them."""
    return [t for W, b, gW, gb, _ in mlp.layers for t in (W, b, gW, gb)], [L[4] for L in mlp.layers]


def scn_step(step):
    """The native SCNStep of a FusedStep of an SCN map: it reads the step's weights and
    writes its gradients in place (the flat buffers, referenced, not copied)."""
    enc, enc_tanh = _dense(step.enc)
    phi, phi_tanh = _dense(step.dec.phi)
    layers = [t for layer in step.dec.layers for t in layer]  # H, B, ∂H, ∂B per tensor layer
    return load().SCNStep(enc, enc_tanh, phi, phi_tanh, layers, step.odd)


def adam(*args) -> None:
    """native_scn's Adam: (param, grad, m, v, others, start, stop, t, lr, beta1, beta2, eps)."""
    load().SCNStep.adam(*args)
