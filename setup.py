from glob import glob
from os.path import basename, isdir, isfile

from setuptools import find_packages, setup

PACKAGE = "actionmap_teleop"

EXECUTABLES = {
    "sim_robot": "actionmap_teleop.nodes.sim_robot:main",
    "mode_switch": "actionmap_teleop.nodes.mode_switch:main",
    "joy_input": "actionmap_teleop.nodes.joy_input:main",
    "mapper": "actionmap_teleop.nodes.mapper:main",
    "joy_player": "actionmap_teleop.nodes.joy_player:main",
    "joy_script": "actionmap_teleop.nodes.joy_script:main",
    "joystick": "actionmap_teleop.nodes.joystick:main",
    "teleop": "actionmap_teleop.cli.teleop:main",
    "record_demo": "actionmap_teleop.nodes.record_demo:main",
    "task_monitor": "actionmap_teleop.nodes.task_monitor:main",
    "gripper_button": "actionmap_teleop.nodes.gripper_button:main",
    "train": "actionmap_teleop.cli.train:main",
    "study": "actionmap_teleop.cli.study:main",
    "analyze": "actionmap_teleop.cli.analyze:main",
    "evaluate": "actionmap_teleop.cli.evaluate:main",
    "sim_user": "actionmap_teleop.nodes.sim_user:main",
    "study_sim": "actionmap_teleop.cli.study_sim:main",
    "render": "actionmap_teleop.cli.render:main",
    "cmd_guard": "actionmap_teleop.nodes.cmd_guard:main",
    "participant_view": "actionmap_teleop.nodes.participant_view:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["train/*.cpp"]},  # compiled on first use (train --native)
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/profiles", glob("config/profiles/*.yaml")),
        (f"share/{PACKAGE}/config/robots", glob("config/robots/*.yaml")),
        (f"share/{PACKAGE}/models", [p for p in glob("models/*") if isfile(p) and not p.endswith(".md")]),
        # another arm's maps: models/<robot>/ (resources.bundled_map_file)
        *[(f"share/{PACKAGE}/models/{basename(d)}", [p for p in glob(f"{d}/*") if not p.endswith(".md")])
          for d in sorted(glob("models/*")) if isdir(d)],
        # the joystick recordings: bags/demo_joy (the Panda's), bags/demo_joy_<robot>
        *[(f"share/{PACKAGE}/bags/{basename(d)}", glob(f"{d}/*"))
          for d in sorted(glob("bags/*")) if isdir(d)],
    ],
    install_requires=["setuptools"],
    # evaluate --ray (optional: the package and its tests run without it); requirements-ray.txt pins it
    extras_require={"ray": ["ray[client]>=2.61"]},
    zip_safe=False,
    maintainer="actionmap_teleop developers",
    maintainer_email="actionmap-teleop@example.org",
    description="Joystick teleoperation of a 7-DOF arm through learned action maps.",
    license="MIT",
    entry_points={"console_scripts": [f"{name} = {target}" for name, target in EXECUTABLES.items()]},
)
