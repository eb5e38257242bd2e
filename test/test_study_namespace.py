"""`study --namespace /left` and `study_sim --namespace /right` side by side on one ROS domain: each
in-process trial graph lives under its namespace (a DDS probe sees their topics as /left/... and
/right/..., no publisher of theirs at the root), neither sim warns of a second commander,
both finish their trial, and the study's bag keeps the root names `render` and `analyze` read."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

from fault_support import process_env
from ros_graph import RosGraph, next_domain_id, stop_process
from sensor_msgs.msg import JointState

from actionmap_teleop.ros import topics
from actionmap_teleop.ros.bag import bag_topics
from actionmap_teleop.study.layout import participant_dir

BIN = Path(sys.executable).parent
TRIAL_S = "12"  # long enough for `ros2 topic list` to find both graphs while their trials run
ANSWERS = {"default": {
    "tlx": dict.fromkeys(("mental", "physical", "temporal", "performance", "effort", "frustration"), 50),
    "likert": dict.fromkeys(("intuitive", "precise", "smooth", "undo", "control"), 4)}}
COMMANDER_WARNINGS = ("publishers on", "fight", "conflicting commander")
GRAPH_TOPICS = ("joy", "joint_states", "forward_velocity_controller/commands", "task/outcome")


def _start(tmp_path: Path, domain: int) -> dict[str, subprocess.Popen]:
    answers = tmp_path / "answers.json"
    answers.write_text(json.dumps(ANSWERS))
    commands = {
        "/left": [str(BIN / "study"), "--namespace", "/left", "--participant", "1", "--study-dir",
                  str(tmp_path / "study"), "--participant-input", str(answers), "--no-view", "--maps", "scn",
                  "--no-baseline", "--training-trials", "1", "--testing-trials", "0", "--trial-seconds",
                  TRIAL_S, "--joy", "sim_user", "--domain-id", str(domain)],
        "/right": [str(BIN / "study_sim"), "--namespace", "/right", "--interfaces", "mode_switching",
                   "--trials", "1", "--time-limit", TRIAL_S, "--no-strips", "--out", str(tmp_path / "sim"),
                   "--domain-id", str(domain)],
    }
    procs = {}
    for ns, cmd in commands.items():
        with (tmp_path / f"{ns.strip('/')}.log").open("w") as out:
            procs[ns] = subprocess.Popen(cmd, env=process_env(domain), stdout=out, stderr=subprocess.STDOUT)
    return procs


def test_study_and_study_sim_run_side_by_side_in_their_namespaces(tmp_path: Path) -> None:
    domain = next_domain_id()
    procs = _start(tmp_path, domain)
    seen: dict[str, int] = {"/left": 0, "/right": 0}
    at_root: dict[str, int] = {}
    try:
        with RosGraph(domain_id=domain) as g:
            probe = g.node("namespace_probe")
            for ns in seen:
                def count(_msg: JointState, ns: str = ns) -> None:
                    seen[ns] += 1
                probe.create_subscription(JointState, f"{ns}/{topics.JOINT_STATES}", count,
                                          topics.CONTROL_QOS)
            both = g.spin_until(lambda: seen["/left"] and seen["/right"], 240.0)
            names: set[str] = set()
            wanted = {f"{ns}/{t}" for ns in ("/left", "/right") for t in GRAPH_TOPICS}

            def discovered() -> bool:  # the graph as DDS shows it, while both trials run
                names.update(name for name, _ in probe.get_topic_names_and_types())
                return wanted <= names

            g.spin_until(discovered, 10.0 if both else 0.0)
            at_root = {f"/{t}": len(probe.get_publishers_info_by_topic(f"/{t}")) for t in GRAPH_TOPICS}
            g.spin_until(lambda: all(p.poll() is not None for p in procs.values()), 240.0)
        codes = {ns: proc.wait(timeout=60) for ns, proc in procs.items()}
    finally:
        for proc in procs.values():
            stop_process(proc)
    logs = {ns: (tmp_path / f"{ns.strip('/')}.log").read_text() for ns in procs}
    root = participant_dir(tmp_path / "study", 1).root
    logs["/left"] += (root / "ros.log").read_text() if (root / "ros.log").exists() else ""
    for ns, code in codes.items():
        assert code == 0, f"{ns}:\n{logs[ns][-3000:]}"
        warned = [line for line in logs[ns].splitlines() if any(w in line for w in COMMANDER_WARNINGS)]
        assert not warned, f"{ns}: {warned}"
    assert both, f"joint states seen {seen}\n{logs}"
    assert not any(at_root.values()), f"publishers at the root: {at_root} (a graph left its namespace)"
    assert wanted <= names, f"DDS discovery lacks {sorted(wanted - names)}: {sorted(names)}"
    assert not [f"/{t}" for t in GRAPH_TOPICS if f"/{t}" in names], sorted(names)
    (row,) = list(csv.DictReader((root / "outcomes.csv").open()))
    recorded = bag_topics(root / row["bag"])
    assert {"/joy", "/joint_states", "/run_info"} <= set(recorded), recorded
    assert not any(t.startswith("/left") for t in recorded), recorded
    assert (tmp_path / "sim" / "results.csv").is_file()
