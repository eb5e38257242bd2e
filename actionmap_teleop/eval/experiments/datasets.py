"""The data sets the experiments train on, by name, each split the METHOD.md §2 way.

    pose:<task>    RoboTasks9 poses, positions z-scored over the task, quaternion as is
    joint:<task>   RoboTasks9 in Panda joint space (IK, cached by data.robotasks9)
    cup            the scripted cup task in our scene (data.scripted_demos), Panda joints
    planar         straight-line reaches of the planar 5-DOF arm (data.planar_arm)

Every set is split into tuples 90/5/5 with one fixed seed (SPLIT_SEED), whatever the
training seed. The generated sets also have *held-out* demonstrations, drawn with another
generator seed, for the simulated user (its goals must come from demos no map saw).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...data.demos import Demonstrations
from ...data.preprocess import TupleSplit, ema, split_tuples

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
    heldout: list[np.ndarray] = field(default_factory=list)  # EMA-smoothed held-out demos

    @property
    def dim(self) -> int:
        return int(self.split.train.x.shape[1])


def robotasks_dir(explicit: str | None, start: Path | None = None) -> Path | None:
    """The RoboTasks9 folder: `explicit` ("none" for no folder), else ../shared/datasets/robotasks9
    above the working directory or this package (the project's shared data), else None."""
    if explicit is not None:
        return None if explicit.lower() == "none" else Path(explicit).expanduser()
    here = Path(__file__).resolve()
    for base in [start or Path.cwd(), *here.parents]:
        candidate = base.parent / "shared" / "datasets" / "robotasks9"
        if candidate.is_dir():
            return candidate
    return None


def _smoothed(demos: Demonstrations) -> list[np.ndarray]:
    return [ema(t) for t in demos.trajectories]


def load_dataset(name: str, robotasks: Path | None, sizes: DataSizes = DataSizes()) -> Dataset:
    """Build the named data set (see the module docstring); raises ValueError for unknown names."""
    if name.startswith(("pose:", "joint:")):
        space, task = name.split(":", 1)
        if robotasks is None:
            raise ValueError(f"data set {name!r} needs the RoboTasks9 folder (--data)")
        from ...data.robotasks9 import load_joints, load_poses, zscore_poses

        if space == "pose":
            demos, _ = zscore_poses(load_poses(robotasks, task))
            units = "z-scored position, quaternion"
        else:
            demos = load_joints(robotasks, task).demonstrations
            units = "rad"
        return Dataset(name, space, split_tuples(demos, seed=SPLIT_SEED), units)
    if name == "cup":
        from ...data.scripted_demos import scripted_cup_demos

        demos = scripted_cup_demos(sizes.cup_demos, seed=0)
        held = scripted_cup_demos(sizes.cup_heldout, seed=HELDOUT_SEED)
        return Dataset(name, "generated", split_tuples(demos, seed=SPLIT_SEED), "rad", _smoothed(held))
    if name == "planar":
        from ...data.planar_arm import planar_reaching_demos

        demos = planar_reaching_demos(sizes.planar_demos, seed=0)
        held = planar_reaching_demos(sizes.planar_heldout, seed=HELDOUT_SEED)
        return Dataset(name, "generated", split_tuples(demos, seed=SPLIT_SEED), "rad", _smoothed(held))
    raise ValueError(f"unknown data set {name!r}; expected pose:<task>, joint:<task>, cup or planar")


class DatasetCache:
    """Load each data set once per process."""

    def __init__(self, robotasks: Path | None, sizes: DataSizes) -> None:
        self.robotasks, self.sizes = robotasks, sizes
        self._sets: dict[str, Dataset] = {}

    def __call__(self, name: str) -> Dataset:
        if name not in self._sets:
            self._sets[name] = load_dataset(name, self.robotasks, self.sizes)
        return self._sets[name]
