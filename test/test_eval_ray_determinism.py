"""`evaluate regression --quick --ray` on a local Ray with two workers gives bit-identical results to
the serial run: the same table, the same model files byte for byte, the same cache records (but
for who trained them and how long it took). Skipped where Ray is not installed (pip install .[ray])."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from actionmap_teleop.cli.evaluate import main

pytest.importorskip("ray", reason="Ray is optional: pip install .[ray] (or -r requirements-ray.txt)")

torch.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]
ARGS = ["regression", "--quick", "--threads", "1", "--no-progress"]
WHO = ("seconds", "trained_on")  # of a cache record (and "seconds" of each epoch): where and how fast


def table(out: Path) -> list[dict]:  # every column but the training wall time
    with (out / "regression.csv").open() as f:
        return [{k: v for k, v in row.items() if k != "train_seconds"} for row in csv.DictReader(f)]


def cache(out: Path) -> dict[str, bytes | dict]:
    files = {}
    for path in sorted((out / "runs").rglob("*")):
        key = str(path.relative_to(out))
        if path.suffix == ".pt":
            files[key] = path.read_bytes()
        elif path.suffix == ".json":
            rec = {k: v for k, v in json.loads(path.read_text()).items() if k not in WHO}
            if "history" in rec:  # a map's record (not figures/*.json, computed from it)
                rec["history"] = [{k: v for k, v in e.items() if k != "seconds"} for e in rec["history"]]
            files[key] = rec
    return files


def test_ray_with_two_local_workers_matches_the_serial_run(tmp_path):
    serial, ray = tmp_path / "serial", tmp_path / "ray"
    assert main([*ARGS, "--out", str(serial)]) == 0
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run(  # its own process: a Ray driver leaves threads and handlers behind
        [sys.executable, "-c", "import sys; from actionmap_teleop.cli.evaluate import main; sys.exit(main())",
         *ARGS, "--ray", "--jobs", "2", "--out", str(ray)], env=env, capture_output=True, text=True,
        timeout=180)
    assert done.returncode == 0, done.stderr[-3000:]
    info = json.loads((ray / "settings.json").read_text())["invocation"]
    assert info["scheduler"]["backend"] == "ray" and info["scheduler"]["workers"] == 2
    assert info["maps_trained"] == len(table(serial)) and info["status"] == "finished"
    assert table(ray) == table(serial) and len(table(serial)) >= 10
    assert cache(ray) == cache(serial)


def test_an_address_where_no_ray_listens_fails_at_once(tmp_path, capsys):
    assert main([*ARGS, "--data", "none", "--generated", "planar", "--maps", "scn", "--ray", "127.0.0.1:1",
                 "--out", str(tmp_path)]) == 1
    assert "cannot connect to Ray at 127.0.0.1:1" in capsys.readouterr().err
    record = json.loads((tmp_path / "settings.json").read_text())["invocation"]
    assert record["status"].startswith("error: BackendError") and record["maps_trained"] == 0
