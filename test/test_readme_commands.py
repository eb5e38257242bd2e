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


HOW: dict[str, tuple[str, str]] = {}


def readme_commands() -> list[str]:
    """The command lines of the README's ```bash blocks: comments stripped, continuations joined."""
    text = (ROOT / "README.md").read_text()
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            command = re.sub(r"\s+#.*$", "", line).strip()
            if command and not command.startswith("#"):
                commands.append(re.sub(r"\s+", " ", command))
    return commands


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


def run_verbatim(command: str, tmp_path: Path, timeout: float) -> subprocess.CompletedProcess:
    """`command` in bash, from tmp_path/work with tmp_path/shared -> ../shared, the venv on PATH."""
    work = tmp_path / "work"
    work.mkdir()
    shared = ROOT.parent / "shared"
    if shared.is_dir():
        (tmp_path / "shared").symlink_to(shared)
    env = dict(os.environ, PATH=f"{VENV_BIN}:{os.environ.get('PATH', '')}")
    return subprocess.run(["bash", "-c", command], cwd=work, env=env, capture_output=True, text=True,
                          timeout=timeout)


RUN_COMMANDS = [c for c, (how, _) in HOW.items() if how == RUN]


@pytest.mark.parametrize("command", RUN_COMMANDS)
def test_readme_command_runs(command: str, tmp_path: Path) -> None:
    if "../shared/" in command and shared_robotasks9() is None:
        pytest.skip("needs ../shared/datasets/robotasks9, which this checkout does not have beside it")
    done = run_verbatim(command, tmp_path, timeout=600)
    assert done.returncode == 0, f"$ {command}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
