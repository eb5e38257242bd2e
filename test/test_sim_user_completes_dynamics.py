"""The simulated users complete the cup task with the sim in dynamic mode (`dynamics: true`).

The same lockstep trials as test_sim_user_completes_scn.py (the greedy user through the
bundled SCN map, seed 1) and test_sim_user_completes_mode_switching.py (the mode-switching
user, seed 0), with the sim's arm following the commands through its joint velocity servos
(actionmap_teleop.sim.arm_dynamics: URDF inertias, gravity compensated, effort-limited, 1 kHz)
instead of integrating them exactly. The largest tracking error of each run (|command -
achieved velocity| at the end of a tick, rad/s) is read from the sim's status values in the
trial's bag (`tracking_error_max`, since the trial's reset) and from the node itself, and
printed (`pytest -s`) and recorded in the test's report (`record_property`).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from ros_graph import next_domain_id

from actionmap_teleop.nodes import sim_robot
from actionmap_teleop.ros.bag import iter_messages
from actionmap_teleop.sim.run_log import ROBOT_STATUS
from actionmap_teleop.study.simulated import TrialSpec, run_trial

torch.set_num_threads(1)

DYNAMIC = {"dynamics": True}


@pytest.fixture
def sim_nodes(monkeypatch) -> list:
    """The sim_robot nodes the trial builds, kept after the graph destroys them."""
    made: list = []
    init = sim_robot.SimRobotNode.__init__

    def tracked(self, *args, **kwargs) -> None:
        init(self, *args, **kwargs)
        made.append(self)

    monkeypatch.setattr(sim_robot.SimRobotNode, "__init__", tracked)
    return made


def status_tracking_max(bag: str) -> float:
    """The largest `tracking_error_max` in the sim's status messages of a trial's bag."""
    found = []
    for m in iter_messages(bag, [ROBOT_STATUS]):
        values = {kv.key: kv.value for kv in m.msg.values}
        assert "tracking_error" in values, values  # dynamic mode: every status carries them
        found.append(float(values["tracking_error_max"]))
    assert found, f"no {ROBOT_STATUS} in {bag}"
    return max(found)


def check_dynamic_run(record, nodes: list, label: str, record_property) -> None:
    assert len(nodes) == 1 and nodes[0].sim.dynamics
    node_max = nodes[0].tracking_error_max
    bag_max = status_tracking_max(record.bag)
    print(f"\n{label}: largest tracking error {node_max:.4f} rad/s (status values: {bag_max:.4f}), "
          f"{record.elapsed_s:.1f} s of wall time")
    record_property(f"{label}_tracking_error_max", round(node_max, 4))
    assert 0.0 < bag_max <= node_max + 1e-4  # the status lags the node by at most its period
    assert node_max < 1.0, f"tracking error {node_max:.3f} rad/s: the servos do not keep up"


def test_greedy_user_does_the_whole_task_with_scn_in_dynamic_mode(tmp_path: Path, sim_nodes,
                                                                   record_property) -> None:
    spec = TrialSpec("scn", seed=1, time_limit=40.0, domain_id=next_domain_id(), lockstep=True, sim=DYNAMIC)
    record = run_trial(spec, tmp_path / "scn")
    assert record.outcome is not None, f"no outcome; user log {record.progress.get('log')}"
    assert record.outcome["outcome"] == "full", (record.outcome, record.progress.get("log"))
    assert record.ended_by == "task"
    check_dynamic_run(record, sim_nodes, "scn", record_property)


def test_mode_switching_user_does_the_whole_task_in_dynamic_mode(tmp_path: Path, sim_nodes,
                                                                  record_property) -> None:
    spec = TrialSpec("mode_switching", seed=0, time_limit=60.0, domain_id=next_domain_id(), lockstep=True,
                     sim=DYNAMIC)
    record = run_trial(spec, tmp_path / "mode_switching")
    assert record.outcome is not None, f"no outcome; user log {record.progress.get('log')}"
    assert record.outcome["outcome"] == "full", (record.outcome, record.progress.get("log"))
    assert record.outcome["mode_switches"] >= 4
    check_dynamic_run(record, sim_nodes, "mode_switching", record_property)
