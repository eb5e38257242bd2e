"""`mapper` drives the robot of its `robot` parameter and refuses a map trained for another.

A real UR5 map (an SCN decoder of the UR5's 6-joint state, randomly initialised, saved
through model_file with the UR5's robot record) run by the default (Panda) mapper as its own
process: exit 1, one FATAL line naming ur5 and panda, no traceback, no motion on the command
topic. The same map with `-p robot:=ur5` drives the UR5's 6 joints. A bundled map (saved
before robot profiles) is still a Panda map.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from fault_support import CommandLog, Feeder, mapper_overrides, process_env, spawn
from ros_graph import RosGraph, next_domain_id, stop_process

from actionmap_teleop.maps.model_file import MapMetadata, export_map, robot_record
from actionmap_teleop.maps.models import MapConfig, build_map
from actionmap_teleop.nodes.mapper import MapperNode
from actionmap_teleop.resources import model_file
from actionmap_teleop.robot.profile import load_profile
from actionmap_teleop.safety.model_check import sha256_file

torch.set_num_threads(1)
STARTUP_S = 90.0  # a busy 2-core machine: torch, pinocchio and the DDS discovery


@pytest.fixture(scope="module")
def ur5_map(tmp_path_factory) -> tuple[Path, Path]:
    """(a UR5 SCN map file, an allow list holding its SHA-256)."""
    folder = tmp_path_factory.mktemp("ur5")
    ur5 = load_profile("ur5")
    torch.manual_seed(0)
    _, decoder = build_map("scn", MapConfig(state_dim=ur5.n_joints))
    meta = MapMetadata(
        kind="scn", joint_names=list(ur5.arm_joints), state_mean=list(ur5.home), state_std=[0.3] * 6,
        velocity_scale=0.015, action_dim=2, max_action_norm=1.0, action_scale=0.8, sample_period=0.01,
        stride=3, lipschitz_target=None, lipschitz_bound=3.0, data_fingerprint="sha256:random-ur5",
        robot=robot_record(ur5),
    )
    path = export_map(decoder, meta, folder / "ur5_scn.pt")
    allow = folder / "allow.txt"
    allow.write_text(f"{sha256_file(path)}  ur5_scn.pt\n")
    return path, allow


def _mapper_args(model: Path, allow: Path, *more: str) -> list[str]:
    return ["-m", "actionmap_teleop.nodes.mapper", "--ros-args", "-p", f"model:={model}",
            "-p", f"model_allow_list:={allow}", *more]


def test_the_panda_mapper_refuses_a_ur5_map(ur5_map, tmp_path) -> None:
    model, allow = ur5_map
    domain = next_domain_id()
    with RosGraph(domain_id=domain) as g:
        node = g.node("refusal_test")
        Feeder(node)  # a Panda's state and a pushed stick: what would move it if it started
        cmds = CommandLog(node)
        log_path = tmp_path / "mapper.log"
        proc = spawn(_mapper_args(model, allow), domain, log_path)
        try:
            assert g.spin_until(lambda: proc.poll() is not None, STARTUP_S), log_path.read_text()
            g.spin_for(0.5)  # anything it published on the way out
        finally:
            stop_process(proc)
    log = log_path.read_text(encoding="utf-8")
    assert proc.returncode != 0, log
    assert "Traceback" not in log, log
    errors = [line for line in log.splitlines() if "FATAL" in line or "ERROR" in line]
    assert len(errors) == 1, log
    line = errors[0]
    assert "cannot start: map ur5_scn.pt was trained for ur5 (6 joints:" in line, line
    assert "this mapper drives panda (7 joints:" in line and line.endswith("refusing it"), line
    assert all(not np.any(c) for _, c in cmds.commands), cmds.commands


def test_the_ur5_mapper_drives_the_ur5_map(ur5_map, tmp_path) -> None:
    model, allow = ur5_map
    ur5 = load_profile("ur5")
    domain = next_domain_id()
    with RosGraph(domain_id=domain) as g:
        node = g.node("ur5_test")
        feeder = Feeder(node)
        feeder.names, feeder.position = list(ur5.arm_joints), list(ur5.home)
        cmds = CommandLog(node)
        log_path = tmp_path / "mapper.log"
        proc = spawn(_mapper_args(model, allow, "-p", "robot:=ur5"), domain, log_path)
        try:
            moving = g.spin_until(lambda: cmds.moving() or proc.poll() is not None, STARTUP_S)
            assert moving and proc.poll() is None, log_path.read_text()
            g.spin_for(0.2)
        finally:
            stop_process(proc)
    log = log_path.read_text(encoding="utf-8")
    assert "for robot ur5: trained for ur5" in log and "matches" in log, log
    sent = [c for _, c in cmds.commands if np.any(c)]
    assert sent and all(c.shape == (6,) and np.all(np.isfinite(c)) for c in sent), cmds.commands[-3:]
    assert "Traceback" not in log, log


def test_a_bundled_map_is_a_panda_map(tmp_path) -> None:
    with RosGraph() as g:
        mapper = g.add(MapperNode(context=g.context, overrides=mapper_overrides(tmp_path)))
        assert mapper.robot.name == "panda" and mapper.map.metadata.robot is None
        assert "no robot record (saved before robot profiles): taken as a panda map" in mapper.map.robot_info
        node = g.node("bundled_test")
        Feeder(node)
        cmds = CommandLog(node)
        assert g.spin_until(cmds.moving, 10.0)
    assert cmds.commands[-1][1].shape == (7,)


def test_a_bundled_map_is_refused_by_a_ur5_mapper() -> None:
    env = process_env(next_domain_id())
    result = subprocess.run(
        [sys.executable, "-m", "actionmap_teleop.nodes.mapper", "--ros-args", "-p", "robot:=ur5",
         "-p", f"model:={model_file('scn.pt')}"],  # the Panda's (robot:=ur5 alone loads models/ur5/scn.pt)
        capture_output=True, text=True, encoding="utf-8", timeout=120, env=env,
    )
    log = result.stdout + result.stderr
    assert result.returncode != 0, log
    legacy = "map scn.pt was trained for panda (7 joints: panda_joint1…panda_joint7; no robot record"
    assert legacy in log, log
    assert "this mapper drives ur5 (6 joints:" in log and "Traceback" not in log, log


@pytest.mark.parametrize("robot", ["ur5", "ur10", "xarm7"])
def test_a_mapper_on_another_arm_loads_that_arms_bundled_map(robot) -> None:
    with RosGraph() as g:  # the default model: models/<robot>/scn.pt, trusted by models/MANIFEST.json
        mapper = g.add(MapperNode(context=g.context, overrides={"robot": robot}))
        assert mapper.map.path.parent.name == robot and mapper.map.path.name == "scn.pt", mapper.map.path
        assert mapper.map.metadata.robot["name"] == robot
        assert mapper.map.metadata.robot["chain_hash"] == load_profile(robot).chain_hash()
