"""A map of one's own that no list trusts stops `mapper --ros-args -p model:=my_map.pt` with one
FATAL line naming the way out (`sha256sum ... >> my_maps.txt`, `model_allow_list`,
`verify_model`), and that way out, followed as the line says, starts the mapper with it."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

from fault_support import process_env
from ros2_cli import wait_for_log
from ros_graph import next_domain_id, stop_process

from actionmap_teleop.resources import model_file

STARTUP_S = 90.0  # torch + the model on a busy 2-core machine


def mapper(folder: Path, domain: int, log: Path, *params: str) -> subprocess.Popen:
    """`mapper --ros-args -p ...` started in `folder`, as a user in the folder of their map."""
    cmd = [sys.executable, "-m", "actionmap_teleop.nodes.mapper", "--ros-args"]
    for param in params:
        cmd += ["-p", param]
    with log.open("w") as out:
        return subprocess.Popen(cmd, cwd=folder, env=process_env(domain), stdout=out,
                                stderr=subprocess.STDOUT)


def test_an_untrusted_map_names_the_allow_list_and_the_hint_works(tmp_path: Path) -> None:
    shutil.copy(model_file("scn.pt"), tmp_path / "my_map.pt")  # as `train --out my_map.pt` leaves it
    empty = tmp_path / "MANIFEST.json"  # trust nothing bundled: the map is the user's own
    empty.write_text(json.dumps({"format": 1, "files": {}}))
    domain, params = next_domain_id(), ("model:=my_map.pt", f"model_manifest:={empty}")
    log = tmp_path / "refused.log"
    refused = mapper(tmp_path, domain, log, *params)
    try:
        assert refused.wait(timeout=STARTUP_S) == 1, log.read_text()
    finally:
        stop_process(refused)
    output = log.read_text()
    fatal = [line for line in output.splitlines() if "[FATAL]" in line]
    assert len(fatal) == 1 and "Traceback" not in output, output
    assert "is in none of" in fatal[0] and "model_allow_list" in fatal[0] and "verify_model" in fatal[0]

    # The way out, as the line gives it: its sha256sum command, then the allow-list parameter.
    command = re.search(r"`(sha256sum [^`]+)`", fatal[0]).group(1)
    allow = re.search(r"`-p (model_allow_list:=[^`]+)`", fatal[0]).group(1)
    subprocess.run(["bash", "-c", command], cwd=tmp_path, check=True)
    log = tmp_path / "trusted.log"
    trusted = mapper(tmp_path, domain, log, *params, allow)
    try:
        assert wait_for_log(log, "loaded SCN map", STARTUP_S, trusted), log.read_text()
        assert "my_maps.txt" in log.read_text(), log.read_text()
    finally:
        stop_process(trusted)
