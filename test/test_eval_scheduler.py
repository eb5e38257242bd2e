"""jobs.scheduler: a job that fails is tried once more, then reported while the others go on;
`evaluate` then caches what trained, skips the experiments that need the failed map, exits 1 with
a summary, and a rerun trains only what is missing."""

import json
from pathlib import Path

import pytest
import torch

from actionmap_teleop.cli.evaluate import main
from actionmap_teleop.eval.experiments import suite
from actionmap_teleop.jobs import scheduler
from actionmap_teleop.jobs.scheduler import InProcess, Job, make_backend, run_jobs

torch.set_num_threads(1)
ARGS = ["regression", "--quick", "--data", "none", "--generated", "planar", "--maps", "scn", "ae",
        "--threads", "1", "--no-progress"]


def flaky(counter: str, fails: int, value: int) -> int:
    """Raises the first `fails` times it is called (counted in a file), then returns value."""
    path = Path(counter)
    calls = int(path.read_text()) if path.exists() else 0
    path.write_text(str(calls + 1))
    if calls < fails:
        raise RuntimeError(f"attempt {calls + 1} fails")
    return value


def threads_seen() -> int:
    return torch.get_num_threads()


def test_a_failed_job_is_retried_once_then_reported(tmp_path, capsys):
    jobs = [Job("once", flaky, (str(tmp_path / "a"), 1, 1)),
            Job("always", flaky, (str(tmp_path / "b"), 9, 2)),
            Job("fine", flaky, (str(tmp_path / "c"), 0, 3))]
    done = {}
    failures = run_jobs(jobs, InProcess(), lambda job, value: done.update({job.key: value}), progress=False)
    assert done == {"once": 1, "fine": 3}
    assert [(f.key, f.attempts) for f in failures] == [("always", 2)]
    assert failures[0].error == "RuntimeError: attempt 2 fails"
    assert (tmp_path / "b").read_text() == "2"  # tried twice, not more
    assert "always failed 2 times" in capsys.readouterr().err


def test_every_backend_runs_a_job_on_its_threads():
    backend = make_backend(jobs=1, threads=1)
    seen = {}
    assert run_jobs([Job("t", threads_seen, threads=3)], backend, lambda j, v: seen.update(t=v),
                    progress=False) == []
    assert seen == {"t": 3} and torch.get_num_threads() == 1  # restored after


def test_interrupt_is_never_retried(tmp_path):
    def on_done(job, value):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_jobs([Job("x", flaky, (str(tmp_path / "x"), 0, 1))], InProcess(), on_done, progress=False)


def test_evaluate_reports_a_failed_map_caches_the_rest_and_resumes(tmp_path, monkeypatch, capsys):
    real = suite.train_run

    def broken_ae(spec, data, progress=None):
        if spec.variant == "ae":
            raise RuntimeError("injected failure")
        return real(spec, data, progress)

    monkeypatch.setattr(suite, "train_run", broken_ae)
    assert main([*ARGS, "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "1 map(s) failed" in err and "injected failure" in err and "Skipped: regression" in err
    assert not (tmp_path / "regression.csv").exists()
    assert [p.name for p in (tmp_path / "runs" / "planar").glob("*.json")] == [
        "scn-lamnone-s0-e2-n512-ema0.2.json"]
    rec = json.loads((tmp_path / "settings.json").read_text())
    assert rec["invocation"]["status"] == "failed" and rec["invocation"]["maps_trained"] == 1
    assert rec["invocation"]["failed"][0]["attempts"] == 2

    monkeypatch.setattr(suite, "train_run", real)
    assert main([*ARGS, "--out", str(tmp_path)]) == 0
    rec = json.loads((tmp_path / "settings.json").read_text())
    assert [r["status"] for r in rec["invocations"]] == ["failed", "finished"]
    assert rec["invocation"]["maps_trained"] == 1 and rec["invocation"]["maps_cached"] == 1
    assert (tmp_path / "regression.csv").is_file()


def test_ray_without_ray_installed_is_a_usage_error(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(scheduler, "ray_missing", lambda: scheduler.RAY_MISSING)
    assert main([*ARGS, "--ray", "--out", str(tmp_path)]) == 2
    assert "pip install '.[ray]'" in capsys.readouterr().err and not tmp_path.joinpath("runs").exists()
