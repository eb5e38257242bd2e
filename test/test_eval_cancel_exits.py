"""A run cancelled while a job waits for a busy worker still exits: with both workers training
and a large job half-written into the pipe to them, `close(cancel=True)` (what Ctrl-C and
`kill` do to `evaluate --jobs N`) kills the workers and the process ends at once. On Python
3.11.2 the pool's clean-up at exit used to wait forever for that half-written job."""

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = textwrap.dedent("""
    import time
    from actionmap_teleop.jobs.scheduler import Job, LocalProcesses
    from jobs_for_tests import sleep_then_size

    if __name__ == "__main__":
        backend = LocalProcesses(2)
        for i in range(4):  # two run, the third waits in the pipe (20 MB: far over its buffer)
            backend.submit(Job(f"job {i}", sleep_then_size, (b"x" * (20 << 20), 60.0)))
        time.sleep(6.0)
        backend.close(cancel=True)
        print("closed", flush=True)
""")


JOBS = """import time


def sleep_then_size(data, seconds):
    time.sleep(seconds)
    return len(data)
"""


def test_a_cancelled_pool_lets_the_process_exit(tmp_path: Path) -> None:
    (tmp_path / "jobs_for_tests.py").write_text(JOBS)
    (tmp_path / "run.py").write_text(SCRIPT)
    env = {"PYTHONPATH": f"{ROOT}:{tmp_path}", "PATH": "/usr/bin:/bin"}
    done = subprocess.run([sys.executable, str(tmp_path / "run.py")], cwd=tmp_path, capture_output=True,
                          text=True, timeout=50, env=env)  # hung: TimeoutExpired
    assert done.returncode == 0 and "closed" in done.stdout, done.stderr
