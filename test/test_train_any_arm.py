"""`train --robot R` (issue 25): the demos are made for that arm, and the exported map records
it, so a loader for that arm accepts it and a Panda loader refuses it."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from actionmap_teleop.cli.train import ALL_KINDS, all_kinds_args, build_parser, main, write_manifest
from actionmap_teleop.maps.model_file import RobotMismatchError, load_map, load_trusted_map
from actionmap_teleop.robot.profile import load_profile
from actionmap_teleop.train.pipeline import report_paths
from actionmap_teleop.train.sources import DataError, load_source

# The shortest run `train` offers: two demos (the fewest that fill a mini-batch and hold out
# validation tuples), two epochs, one thread.
SHORT = ["--data", "scripted-cup:2:0", "--map", "scn", "--epochs", "2", "--threads", "1", "--no-progress"]


@pytest.fixture(scope="module")
def ur5_map(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ur5") / "ur5_scn.pt"
    proc = subprocess.run([sys.executable, "-m", "actionmap_teleop.cli.train", "--robot", "ur5", *SHORT,
                           "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return out


def test_the_map_records_ur5_and_a_ur5_loader_accepts_it(ur5_map):
    ur5 = load_profile("ur5")
    amap = load_map(ur5_map, robot=ur5)
    assert amap.metadata.robot == {"name": "ur5", "chain_hash": ur5.chain_hash()}
    assert tuple(amap.metadata.joint_names) == ur5.arm_joints
    assert np.isfinite(amap.joint_velocity(ur5.home_pose(), np.array([0.0, 1.0]))).all()
    report = json.loads(report_paths(ur5_map)[0].read_text())
    assert report["data"]["robot"] == "ur5"


def test_a_panda_loader_refuses_it(ur5_map):
    with pytest.raises(RobotMismatchError, match="ur5.*panda"):
        load_map(ur5_map, robot=load_profile("panda"))


def test_panda_data_are_refused_for_another_arm(tmp_path):
    npz = tmp_path / "panda.npz"
    np.savez(npz, demo0=np.zeros((400, 7)), sample_period=0.01)
    with pytest.raises(DataError, match="6 .*shoulder_pan_joint"):
        load_source(f"npz:{npz}", robot="ur5")
    with pytest.raises(DataError, match="pose space is the Panda's"):
        load_source("robotasks9-pose:/nowhere/pouring", robot="ur10")


def test_an_unknown_robot_is_bad_input(tmp_path, capsys):
    assert main(["--robot", "no_such_arm", *SHORT, "--out", str(tmp_path / "x.pt")]) == 2
    assert "no_such_arm" in capsys.readouterr().err
    assert not (tmp_path / "x.pt").exists()


def test_all_kinds_runs_one_train_per_bundled_map(tmp_path, capsys):
    argv = ["--robot", "xarm7", "--data", "scripted-cup:20:0", "--all-kinds", "--epochs", "200",
            "--out", "models/xarm7", "--threads", "1"]
    runs = [all_kinds_args(argv, name, Path("models/xarm7")) for name in ALL_KINDS]
    parsed = [build_parser().parse_args(args) for args in runs]
    assert [(a.map, a.odd_loss, a.out.name) for a in parsed] == [
        (kind, odd, name) for name, (kind, odd) in ALL_KINDS.items()]
    assert all(not a.all_kinds and a.robot == "xarm7" and a.epochs == 200 and a.threads == 1 for a in parsed)
    # --all-kinds is one request for all five: no --map, no --odd-loss, a folder
    for extra in (["--map", "scn"], ["--odd-loss"]):
        assert main([*argv, *extra]) == 2
    assert main([*argv[:-4], "--out", str(tmp_path / "maps.pt")]) == 2
    assert main(["--data", "scripted-cup", "--out", str(tmp_path)]) == 2
    assert "one of --map or --all-kinds" in capsys.readouterr().err


def test_the_all_kinds_manifest_is_the_mappers_allow_list(ur5_map, tmp_path):
    """What --all-kinds writes beside its maps is what `mapper model_allow_list:=` reads."""
    for part in (ur5_map, *report_paths(ur5_map)):
        shutil.copy(part, tmp_path / part.name.replace("ur5_scn", "scn"))
    manifest = write_manifest(tmp_path, {"scn.pt": ("train --robot ur5 ...", 1.0)}, "scripted-cup:2:0", "ur5")
    doc = json.loads(manifest.read_text())
    assert doc["robot"] == "ur5" and doc["files"]["scn.pt"]["kind"] == "scn"
    trusted = load_trusted_map(tmp_path / "scn.pt", None, allow_list=manifest, robot=load_profile("ur5"))
    assert trusted.trusted_by.startswith(str(manifest.resolve()))


def test_record_demo_records_the_robots_joints():
    """record_demo -p robot:=ur5 records the columns `train --robot ur5 --data bags:` reads."""
    from actionmap_teleop.nodes.record_demo import recorded_joints
    from actionmap_teleop.robot.panda import ARM_JOINTS

    assert recorded_joints("panda", ARM_JOINTS) == tuple(ARM_JOINTS)
    assert recorded_joints("ur5", ARM_JOINTS) == load_profile("ur5").arm_joints  # the default, replaced
    assert recorded_joints("ur5", ["a", "b"]) == ("a", "b")  # given: kept
