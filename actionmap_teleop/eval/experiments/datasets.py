"""The data sets the experiments train on, by name, each split the docs/METHOD.md §2 way.

    pose:<task>    RoboTasks9 poses, positions z-scored over the task, quaternion as is
    joint:<task>   RoboTasks9 in Panda joint space (IK, cached by data.robotasks9)
    joint@<robot>:<task>  its demos that another arm reaches, retargeted by IK
                   (data.robotasks9_retarget; `evaluate --robot`)
    cup            the scripted cup task in our scene (data.scripted_demos), Panda joints
    planar         straight-line reaches of the planar 5-DOF arm (data.planar_arm)

Every set is split into tuples 90/5/5 with one fixed seed (SPLIT_SEED), whatever the
training seed, after the EMA its source calls for (data.preprocess.SOURCE_EMA: none for
RoboTasks9, γ = 0.2 for the generated sets, METHOD §2) or the one asked for (`ema`). The
generated sets also have *held-out* demonstrations, drawn with another generator seed, for
the simulated user (its goals must come from demos no map saw).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...data.demos import Demonstrations
from ...data.preprocess import EMA_AUTO, TupleSplit, default_ema, parse_ema, smooth, split_tuples

SPLIT_SEED = 0
HELDOUT_SEED = 1000  # generator seed of held-out demos (the training demos use seed 0)


@dataclass(frozen=True)
class DataSizes:
    """How many generated demonstrations to make (the quick run makes few)."""

    cup_demos: int = 10
    cup_heldout: int = 5
    planar_demos: int = 40
    planar_heldout: int = 10


@dataclass
class Dataset:
    name: str
    space: str  # "pose" | "joint" | "generated"
    split: TupleSplit
    units: str  # of x and ẋ (what the MSE is measured in)
    heldout: list[np.ndarray] = field(default_factory=list)  # held-out demos, smoothed as the split

    @property
    def ema(self) -> float | None:
        """The EMA γ of its preprocessing (None: none)."""
        return self.split.gamma

    @property
    def dim(self) -> int:
        return int(self.split.train.x.shape[1])


def robotasks_dir(explicit: str | None, start: Path | None = None) -> Path | None:
    """The RoboTasks9 folder: `explicit` ("none" for no folder), else $ROBOTASKS9_DIR, else
    ../shared/datasets/robotasks9 above the working directory or this package (the project's
    shared data), else None."""
    explicit = explicit if explicit is not None else os.environ.get("ROBOTASKS9_DIR") or None
    if explicit is not None:
        return None if explicit.lower() == "none" else Path(explicit).expanduser()
    here = Path(__file__).resolve()
    for base in [start or Path.cwd(), *here.parents]:
        candidate = base.parent / "shared" / "datasets" / "robotasks9"
        if candidate.is_dir():
            return candidate
    return None


_GENERATED_SOURCES = {"cup": "scripted-cup", "planar": "planar"}


def source_of(name: str) -> str:
    """The data.preprocess.SOURCE_EMA source of a data set name."""
    if name.startswith(("pose:", "joint:", "joint@")):
        return "robotasks9"
    if name in _GENERATED_SOURCES:
        return _GENERATED_SOURCES[name]
    raise ValueError(f"unknown data set {name!r}; expected pose:<task>, joint:<task>, cup or planar")


def ema_of(name: str, ema: str = EMA_AUTO) -> float | None:
    """The EMA γ data set `name` is preprocessed with: its source's default for "auto", else
    `ema` ("none" or a γ) as given."""
    return default_ema(source_of(name)) if ema == EMA_AUTO else parse_ema(ema)


def _smoothed(demos: Demonstrations, gamma: float | None) -> list[np.ndarray]:
    return [smooth(t, gamma) for t in demos.trajectories]


def load_dataset(name: str, robotasks: Path | None, sizes: DataSizes = DataSizes(),
                 ema: str = EMA_AUTO) -> Dataset:
    """Build the named data set (see the module docstring), preprocessed with ema_of(name, ema);
    raises ValueError for unknown names."""
    gamma = ema_of(name, ema)
    if name.startswith(("pose:", "joint:", "joint@")):
        space, task = name.split(":", 1)
        space, _, robot = space.partition("@")
        if robotasks is None:
            raise ValueError(f"data set {name!r} needs the RoboTasks9 folder (--data)")
        from ...data.robotasks9 import load_joints, load_poses, zscore_poses

        if robot:
            from ...data.robotasks9_retarget import reachable_demonstrations
            from ...robot.profile import load_profile

            demos = reachable_demonstrations(robotasks, task, load_profile(robot))
            units = "rad"
        elif space == "pose":
            demos, _ = zscore_poses(load_poses(robotasks, task))
            units = "z-scored position, quaternion"
        else:
            demos = load_joints(robotasks, task).demonstrations
            units = "rad"
        return Dataset(name, space, split_tuples(demos, gamma=gamma, seed=SPLIT_SEED), units)
    if name == "cup":
        from ...data.scripted_demos import scripted_cup_demos

        demos = scripted_cup_demos(sizes.cup_demos, seed=0)
        held = scripted_cup_demos(sizes.cup_heldout, seed=HELDOUT_SEED)
        return Dataset(name, "generated", split_tuples(demos, gamma=gamma, seed=SPLIT_SEED), "rad",
                       _smoothed(held, gamma))
    if name == "planar":
        from ...data.planar_arm import planar_reaching_demos

        demos = planar_reaching_demos(sizes.planar_demos, seed=0)
        held = planar_reaching_demos(sizes.planar_heldout, seed=HELDOUT_SEED)
        return Dataset(name, "generated", split_tuples(demos, gamma=gamma, seed=SPLIT_SEED), "rad",
                       _smoothed(held, gamma))
    raise ValueError(f"unknown data set {name!r}; expected pose:<task>, joint:<task>, cup or planar")


class DatasetCache:
    """Load each data set once per process, preprocessed with the run's `ema` setting."""

    def __init__(self, robotasks: Path | None, sizes: DataSizes, ema: str = EMA_AUTO) -> None:
        self.robotasks, self.sizes, self.ema = robotasks, sizes, ema
        self._sets: dict[str, Dataset] = {}

    def __call__(self, name: str) -> Dataset:
        if name not in self._sets:
            self._sets[name] = load_dataset(name, self.robotasks, self.sizes, self.ema)
        return self._sets[name]
