"""The experiments of the paper, reproduced (docs/METHOD.md §5–7): the `evaluate` executable's core.

metrics.py   metric functions on any map f(x, a): linearisation error, reversibility gap and
             bounds, the greedy simulated user
datasets.py  the data sets by name (pose:<task>, joint:<task>, cup, planar), split as METHOD §2
runs.py      what to train (variants SCL, AE, AE (Loss), SCN, SCN (Loss)), the training job and
             the run cache (jobs.scheduler runs the jobs: here, in processes or on Ray)
suite.py     Settings and the experiments: regression, linearization, teleop-sim,
             reversibility, lipschitz; run_experiments(settings, names)
record.py    the run record (settings.json): every invocation's command, commit, CPU, wall time
report.py    CSV / Markdown tables and PNG figures
"""

from .suite import EXPERIMENTS, Settings, run_experiments

__all__ = ["EXPERIMENTS", "Settings", "run_experiments"]
