"""Every command in the README's ```bash blocks is run by the test suite, or listed here as
covered by a named test or not runnable here, with the reason.

A command the README gains without an entry below fails `test_every_readme_command_is_accounted_for`;
an entry whose command left the README fails it too. The commands marked RUN run here verbatim,
from a scratch folder that sits beside a link to ../shared (so `../shared/...` resolves as from
the repository root), with the short settings the README itself offers.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from shared_data import shared_robotasks9

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
RUN = "run here"


def covered(test: str) -> tuple[str, str]:
    return ("covered", test)


def not_runnable(reason: str) -> tuple[str, str]:
    return ("not runnable", reason)


CLI = "test_ros2_cli_drives_the_arm.py::"
ROS_PATH = covered(CLI + "test_ros2_run_topic_pub_service_call_and_params")  # the same steps, in a temp dir
# The same processes and CLI call in a test, the nodes started as `python -m` (ros2 run's entry points)
TWO_ARMS = covered("test_two_namespaces.py::test_a_stick_on_left_joy_moves_only_the_left_arm")
TWO_TELEOPS = covered("test_two_namespaces.py::test_two_teleops_run_side_by_side")  # --duration 6
HOW: dict[str, tuple[str, str]] = {
    # Quick start
    "make demo": covered("test_teleop_main_job.py::test_the_main_job_does_the_task"),
    "make test": not_runnable("it runs this suite (.ci/run runs it on a fresh clone)"),
    ".venv/bin/teleop --map scn --user sim":
        covered("test_teleop_main_job.py::test_the_simulated_user_drives_live"),
    ".venv/bin/teleop --map mode_switching --user sim --seed 3 --duration 60":
        covered("test_teleop_main_job.py::test_the_simulated_user_drives_live"),
    # Watching a run
    ".venv/bin/teleop --map scn --video out/teleop_scn.mp4":
        covered("test_teleop_video.py::test_teleop_video_records_and_renders"),
    ".venv/bin/render out/teleop_scn_bag -o out/again.mp4 --fps 30 --size 1280x720":
        covered("test_render_video.py::test_a_bag_renders_to_an_mp4_and_a_strip"),
    ".venv/bin/render out/teleop_scn_bag --no-video --strip docs/teleop_scn_strip.png --strip-frames 6":
        covered("test_render_video.py::test_a_bag_renders_to_an_mp4_and_a_strip"),
    ".venv/bin/study_sim --trials 1 --interfaces scn --out out/sim --video":
        covered("test_study_sim_video.py::test_each_trial_gets_its_video"),
    ".venv/bin/teleop --map scn --viewer":
        covered("test_viewer_xvfb.py::test_the_viewer_shows_the_arm_under_xvfb"),
    # The ROS-native path, ROS from the wheels
    "make .venv/.installed": not_runnable("the set-up step; .ci/run's `make test` runs it before this suite"),
    "export AMENT_PREFIX_PATH=$PWD/.venv PATH=$PWD/.venv/bin:$PATH": ROS_PATH,
    "mkdir -p ~/ws/src && git clone . ~/ws/src/actionmap_teleop && cd ~/ws": ROS_PATH,
    "colcon build --packages-select actionmap_teleop": ROS_PATH,
    "source install/setup.bash": ROS_PATH,
    "ros2 run actionmap_teleop sim_robot": ROS_PATH,
    "ros2 run actionmap_teleop joy_input": ROS_PATH,
    "ros2 run actionmap_teleop mapper": ROS_PATH,
    "ros2 run actionmap_teleop joy_player": not_runnable(
        "the same `ros2 run` as the three above (tested there); the player itself: test_joy_processes.py"),
    # Two arms side by side
    "ros2 run actionmap_teleop sim_robot --ros-args -r __ns:=/left": TWO_ARMS,
    "ros2 run actionmap_teleop joy_input --ros-args -r __ns:=/left": TWO_ARMS,
    "ros2 run actionmap_teleop mapper --ros-args -r __ns:=/left": TWO_ARMS,
    "ros2 run actionmap_teleop sim_robot --ros-args -r __ns:=/right": TWO_ARMS,
    "ros2 topic pub -w 1 -r 20 -t 60 /left/joy sensor_msgs/msg/Joy "
    '"{header: {stamp: now}, axes: [0.0, 0.8]}"': TWO_ARMS,
    ".venv/bin/teleop --namespace /left --map scn --user sim": TWO_TELEOPS,
    ".venv/bin/teleop --namespace /right --map mode_switching --user sim": TWO_TELEOPS,
    # ... and from /opt/ros/jazzy
    "source /opt/ros/jazzy/setup.bash": not_runnable("no /opt/ros/jazzy here: ROS comes from the wheels"),
    "python3 -m venv --system-site-packages ~/ws/venv": not_runnable("the /opt/ros path (no ROS here)"),
    "~/ws/venv/bin/pip install torch==2.13.0 mujoco pin example-robot-data rosbags numpy pyyaml matplotlib "
    "scipy tqdm colcon-common-extensions": not_runnable("the /opt/ros path (no ROS install here)"),
    "mkdir -p ~/ws/src && cd ~/ws/src && git clone <this repository> actionmap_teleop && cd ~/ws":
        not_runnable("the /opt/ros path; `<this repository>` is the reader's URL"),
    "~/ws/venv/bin/colcon build --packages-select actionmap_teleop": not_runnable("the /opt/ros path"),
    # On a real arm
    "P=$(ros2 pkg prefix actionmap_teleop)/share/actionmap_teleop/config/profiles/real_panda.yaml":
        not_runnable("needs a robot behind it; the file's install path: test_colcon_layout.py"),
    "ros2 run actionmap_teleop cmd_guard --ros-args --params-file $P":
        covered("test_real_panda_profile.py::test_every_node_takes_its_section"),
    "ros2 run actionmap_teleop joy_input --ros-args --params-file $P":
        covered("test_real_panda_profile.py::test_every_node_takes_its_section"),
    "ros2 run actionmap_teleop mapper --ros-args --params-file $P -p model:=my_panda_map.pt "
    "-p model_allow_list:=my_maps.txt":
        covered("test_real_panda_profile.py::test_the_mapper_keeps_the_profiles_limits_at_1_khz"),
    # Training a map
    ".venv/bin/train --data robotasks9:../shared/datasets/robotasks9/pouring --map scn --epochs 3 "
    "--out my_scn.pt": (RUN, "the training block, in order"),
    "sha256sum my_scn.pt >> my_maps.txt": (RUN, "the training block, in order"),
    ".venv/bin/teleop --map scn --model my_scn.pt --allow-list my_maps.txt --duration 5":
        (RUN, "the training block, in order"),
    # User study
    ".venv/bin/study --participant 1 --study-dir study --joy sim_user --trial-seconds 20 --training-trials 1 "
    "--testing-trials 1": covered("test_study_pty_session.py::test_two_participants_on_a_terminal"),
    ".venv/bin/study --participant 1 --study-dir study --clips":
        covered("test_study_clips.py::test_clips_show_each_map_under_its_blind_label"),
    ".venv/bin/analyze --demo-data demo_study": (RUN, "the analysis block, in order"),
    ".venv/bin/analyze demo_study --out demo_study/report": (RUN, "the analysis block, in order"),
    ".venv/bin/study_sim --trials 3 --interfaces mode_switching,scn,scn_loss,scl,ae,ae_loss "
    "--out out/study_sim --seed 0":
        covered("test_study_sim_outputs.py::test_study_sim_writes_bags_table_and_chart"),
    # Experiments
    ".venv/bin/evaluate all --quick --out out/eval_quick":
        covered("test_eval_all_quick_shared.py::test_evaluate_all_quick_on_robotasks9"),
    # ... on Ray
    ".venv/bin/evaluate regression --quick --ray --jobs 2 --threads 1 --out out/eval_ray":
        covered("test_eval_ray_determinism.py::test_ray_with_two_local_workers_matches_the_serial_run"),
    ".venv/bin/ray start --head --num-cpus 8": not_runnable(
        "starts a cluster's daemons that outlive the test; tried by hand on the loopback address with "
        "evaluate --ray auto and ray://127.0.0.1:10001"),
    ".venv/bin/ray start --address=HEAD:6379 --num-cpus 8": not_runnable("needs a second machine (HEAD)"),
    ".venv/bin/evaluate all --ray auto --threads 1 --out out/eval_all": not_runnable(
        "needs a running cluster and the hours of a full run; --ray's scheduling is the local test's"),
    ".venv/bin/evaluate all --ray ray://HEAD:10001 --threads 1 --out out/eval_all": not_runnable(
        "needs a cluster at HEAD and the hours of a full run"),
    # Your own arm
    ".venv/bin/teleop --robot ur5 --map scn":
        covered("test_teleop_arm_demo.py::test_teleop_does_the_cup_task_on_the_arm"),
    # Layout: where RoboTasks9 comes from
    "git clone --depth 1 https://github.com/sayantanauddy/clfd-snode.git": not_runnable(
        "needs the network; the tests read the shared copy"),
    "export ROBOTASKS9_DIR=$PWD/clfd-snode/datasets/robottasks/pos_ori":
        covered("test_robotasks9_dir.py::test_the_environment_variable_names_the_folder"),
}


def readme_blocks() -> list[list[str]]:
    """The command lines of each of the README's ```bash blocks: comments stripped, continuations joined."""
    text = (ROOT / "README.md").read_text()
    blocks = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        commands = []
        for line in block.replace("\\\n", " ").splitlines():
            command = re.sub(r"\s+#.*$", "", line).strip()
            if command and not command.startswith("#"):
                commands.append(re.sub(r"\s+", " ", command))
        blocks.append(commands)
    return blocks


def readme_commands() -> list[str]:
    return [command for block in readme_blocks() for command in block]


def test_every_readme_command_is_accounted_for() -> None:
    commands = readme_commands()
    missing = [c for c in commands if c not in HOW]
    stale = [c for c in HOW if c not in commands]
    assert not missing, "README commands neither run nor listed in test_readme_commands.HOW:\n" + "\n".join(
        missing)
    assert not stale, "HOW lists commands the README no longer has:\n" + "\n".join(stale)
    for command, (how, detail) in HOW.items():
        if how == "covered":
            path, _, name = detail.partition("::")
            source = (ROOT / "test" / path).read_text()
            assert f"def {name.split('[')[0]}(" in source, f"{command!r}: {detail} does not exist"
        else:
            assert how in (RUN, "not runnable") and detail, command


def scratch(tmp_path: Path) -> Path:
    """A folder to run README commands from as from the repository root: .venv and ../shared resolve."""
    work = tmp_path / "work"
    work.mkdir()
    (work / ".venv").symlink_to(VENV_BIN.parent)
    shared = ROOT.parent / "shared"
    if shared.is_dir():
        (tmp_path / "shared").symlink_to(shared)
    return work


def runnable_blocks() -> list[list[str]]:
    return [[c for c in block if HOW.get(c, ("",))[0] == RUN] for block in readme_blocks()
            if any(HOW.get(c, ("",))[0] == RUN for c in block)]


@pytest.mark.parametrize("block", runnable_blocks(), ids=lambda block: block[0].split()[0].rsplit("/")[-1])
def test_readme_block_runs_verbatim(block: list[str], tmp_path: Path) -> None:
    if any("../shared/" in c for c in block) and shared_robotasks9() is None:
        pytest.skip("needs ../shared/datasets/robotasks9, which this checkout does not have beside it")
    work = scratch(tmp_path)
    env = dict(os.environ, PATH=f"{VENV_BIN}:{os.environ.get('PATH', '')}")
    for command in block:  # in the README's order, in one folder: each may use what the last wrote
        done = subprocess.run(["bash", "-c", command], cwd=work, env=env, capture_output=True, text=True,
                              timeout=600)
        assert done.returncode == 0, f"$ {command}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
