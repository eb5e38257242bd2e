"""`evaluate` started the way a long sweep is left running (`nohup … &` from a script: SIGINT
ignored, the shell's rule for background jobs) stops cleanly on `kill PID` (SIGTERM): exit 130
with the interrupted line, its two training workers stopped, the finished maps kept and the run
record marked interrupted, and the same command then trains only what is missing."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from test_eval_resume_after_kill import ARGS, MAPS, ROOT, alive, cached_records, children, wait_for


def ignore_sigint() -> None:  # what `cmd &` in a non-interactive shell does to its children
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def test_sigterm_stops_a_background_run_like_ctrl_c(tmp_path: Path) -> None:
    cache = tmp_path / "runs" / "planar"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    entry = "import sys; from actionmap_teleop.cli.evaluate import main; sys.exit(main())"
    command = [sys.executable, "-c", entry, *ARGS, "--jobs", "2", "--out", str(tmp_path)]
    driver = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                              preexec_fn=ignore_sigint)
    try:
        # SIGTERM the moment the first map's JSON lands, while the driver may still be reading
        # the map back: a map whose files are complete counts as trained (CI once caught it not)
        wait_for(lambda: bool(cached_records(cache)) or driver.poll() is not None, 120,
                 "the first cached map", every=0.002)
        assert driver.poll() is None, driver.stderr.read()
        workers = children(driver.pid)
        driver.send_signal(signal.SIGINT)  # ignored, as in the background
        driver.send_signal(signal.SIGTERM)
        driver.wait(60)
    finally:
        if driver.poll() is None:
            driver.kill()
    err = driver.stderr.read()
    assert driver.returncode == 130, err
    assert "evaluate: interrupted after" in err and "run the same command again" in err, err
    assert not any(alive(p) for p in workers), f"workers {workers} outlived the run"
    kept = cached_records(cache)
    assert 1 <= len(kept) < MAPS
    record = json.loads((tmp_path / "settings.json").read_text())["invocation"]
    assert record["status"] == "interrupted" and record["maps_trained"] == len(kept), record

    again = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    runs = json.loads((tmp_path / "settings.json").read_text())
    assert [r["status"] for r in runs["invocations"]] == ["interrupted", "finished"]
    assert runs["invocation"]["maps_trained"] == MAPS - len(kept)
