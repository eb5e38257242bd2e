"""`joy_script -p script:=[[...]]` (a bare YAML list, which rcl flattens before the node sees
it) is refused with one FATAL line giving the form that works, and that form, typed as the
line gives it, runs the script to its end."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys

from fault_support import process_env
from ros_graph import next_domain_id

NODE = f"{shlex.quote(sys.executable)} -m actionmap_teleop.nodes.joy_script --ros-args"


def run(args: str, domain: int) -> subprocess.CompletedProcess:
    """The node with `args` after --ros-args, through bash: quoted as a user types them."""
    return subprocess.run(["bash", "-c", f"{NODE} {args}"], env=process_env(domain), capture_output=True,
                          text=True, timeout=120)


def test_a_bare_list_is_refused_with_the_form_that_works() -> None:
    domain = next_domain_id()
    refused = run("-p 'script:=[[0.2, [0.0, 1.0], []], [0.2, [0.0, 0.0], [1]]]'", domain)
    output = refused.stdout + refused.stderr
    fatal = [line for line in output.splitlines() if "[FATAL]" in line]
    assert refused.returncode == 1 and len(fatal) == 1 and "Traceback" not in output, output
    assert "script_file" in fatal[0], fatal[0]

    example = re.search(r"(-p script:=\"'\[.*?\]'\")", fatal[0]).group(1)
    done = run(f"{example} -p wait_for_subscribers:=0", domain)
    output = done.stdout + done.stderr
    assert done.returncode == 0 and "2 segments" in output and "finished" in output, output
