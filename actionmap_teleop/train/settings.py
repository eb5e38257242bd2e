"""One training run's settings: `TrainSettings`, checked once, when it is made.

The `train` CLI (cli/train.py) builds one from its arguments, train.pipeline.train_to_file
reads the data / out / command / jacobian_steps fields, train.loop.train_map the rest
(and ignores those four); the Python API and the experiments (eval.experiments.runs) make
one with `data` and `out` left empty. Every check of every field is in `__post_init__`,
so an object that exists is a run that can start (dataclasses.replace checks again).
Defaults: METHOD.md §3.

LOOPS is the one spelling of the allowed loops (the CLI's choices come from here).
`precision` is fp32 only: a bf16 option was removed (README, "Which path trains"); the field
stays because reports and evaluate's cached run records carry it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..data.preprocess import MIN_STATE_STD
from ..maps.models import KINDS
from .data_parallel import check_processes
from .native import covers as native_covers

LOOPS = ("fast", "reference")  # train.loop: train.fused's step, or autograd + torch.optim.Adam
PRECISIONS = ("fp32",)  # GEMM operand precisions (records of older runs name theirs)
# The fields a report's "request" records (train.pipeline), in this order.
REQUEST_FIELDS = ("data", "kind", "out", "odd_loss", "lipschitz", "epochs", "seed", "batch_size", "lr",
                  "loop", "precision", "processes", "native", "jacobian_steps", "command")


@dataclass(frozen=True)
class TrainSettings:
    """One training run (defaults: METHOD §3); ValueError on construction if it cannot run."""

    kind: str  # scn | scl | ae
    data: str = ""  # a train.sources --data string (train.pipeline; "" when training on arrays)
    out: Path | None = None  # model file; the report and plot go beside it (train.pipeline)
    odd_loss: bool = False  # the "(Loss)" variants' regulariser
    lipschitz: float | None = None  # λ: project the decoder after every step
    epochs: int = 1000
    seed: int = 0  # network initialisation, batch order and the data split
    batch_size: int = 256
    lr: float = 1e-3
    loop: str = "fast"  # one of LOOPS
    precision: str = "fp32"  # one of PRECISIONS
    processes: int = 1  # > 1: the fast loop splits each mini-batch over this many processes, 1 thread each
    native: bool = False  # SCN, fp32: the fast loop's step and Adam in C++ (train.native)
    jacobian_steps: int = 50  # gradient-ascent steps for the report's ‖∂f/∂x‖ estimate (train.pipeline)
    command: str = ""  # recorded in the report
    # M for SCN's tensor-layer projection; None: √n, the most the encoder's tanh output can reach.
    projection_action_norm: float | None = None
    min_state_std: float = MIN_STATE_STD  # a joint that barely moves in the data is not blown up
    # Why processes/native/precision are what they are when train.autotune chose them (the report's
    # training.path_choice); "" when the caller set them. Not read by the loop.
    path_choice: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown map kind {self.kind!r}; expected one of {', '.join(KINDS)}")
        if self.loop not in LOOPS:
            raise ValueError(f"unknown training loop {self.loop!r}; expected one of {', '.join(LOOPS)}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"unknown matmul precision {self.precision!r}; expected one of "
                             f"{', '.join(PRECISIONS)}")
        check_processes(self.processes)
        if (self.processes != 1 or self.native) and self.loop != "fast":
            raise ValueError("processes > 1 and the native step need the fast loop")
        if self.native and not native_covers(self.kind):
            raise ValueError("--native covers SCN maps, in fp32")
        if self.epochs < 1 or self.batch_size < 1:
            raise ValueError("epochs and batch size must be at least 1")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"learning rate must be a positive number, got {self.lr}")
        if self.lipschitz is not None and not (math.isfinite(self.lipschitz) and self.lipschitz > 0):
            raise ValueError(f"--lipschitz must be a positive number, got {self.lipschitz}")

    @property
    def label(self) -> str:
        """The map's name in tables and plots: "scn", "scn (Loss)", ..."""
        return self.kind + (" (Loss)" if self.odd_loss else "")

    def request(self) -> dict[str, Any]:
        """The report's "request": REQUEST_FIELDS, paths as text."""
        values = {k: getattr(self, k) for k in REQUEST_FIELDS}
        return {k: (str(v) if isinstance(v, Path) else v) for k, v in values.items()}


__all__ = ["LOOPS", "PRECISIONS", "REQUEST_FIELDS", "TrainSettings"]
