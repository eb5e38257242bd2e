"""Training picks its path for the CPU (train.autotune): no bf16 without bf16 hardware, never a
path slower than the fast fp32 loop on one process per the calibration, explicit settings
win, the choice is logged and recorded. The chooser's tests inject the CPU (fake feature
sets) and the timings, so they do not depend on this machine's CPU."""

from __future__ import annotations

import itertools
import json
import random

import pytest
import torch
from train_support import smooth_demos, write_npz

from actionmap_teleop.cli.train import main
from actionmap_teleop.maps.models import MapConfig
from actionmap_teleop.train import autotune
from actionmap_teleop.train.autotune import CpuInfo, TrainPath, baseline, candidates, choose_path, read_cpu
from actionmap_teleop.train.settings import TrainSettings

torch.set_num_threads(1)
AVX2 = CpuInfo("AMD EPYC 7B13", frozenset({"sse4_2", "avx", "avx2", "fma"}), cores=2)
AVX512 = CpuInfo("Intel Xeon Platinum 8481C", frozenset({"avx2", "fma", "avx512f", "avx512bw"}),
                 cores=2)
AMX = CpuInfo("Intel Xeon Platinum 8481C", AVX512.flags | {"amx_tile", "amx_bf16", "avx512_bf16"}, cores=2)
ARM = CpuInfo("Neoverse-N1", frozenset({"fp", "asimd"}), cores=4, machine="aarch64")
SMALL = MapConfig(encoder_hidden=32, scn_phi=8, scn_hidden=(8,), ae_hidden=32, scl_hidden=32)


def timings_for(paths, seed=0):
    rng = random.Random(seed)
    return {p.name: rng.uniform(1e-3, 5e-3) for p in paths}


def test_cpu_features_are_read_from_cpuinfo_text():
    text = ("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\n"
            "flags\t\t: fpu sse4_2 avx fma avx2\n\nprocessor\t: 1\nmodel name\t: AMD EPYC 7B13\n")
    cpu = read_cpu(text, cores=2)
    assert cpu.model == "AMD EPYC 7B13" and {"avx2", "fma"} <= cpu.flags and cpu.cores == 2
    assert not cpu.bf16 and AMX.bf16 and not AVX512.bf16
    assert CpuInfo("x", frozenset({"avx512_bf16"}), 1).bf16  # AVX512-BF16 without AMX counts too
    assert "avx2 fma; no avx512f amx_tile amx_bf16 avx512_bf16" in cpu.describe()


@pytest.mark.parametrize("cpu", [AVX2, AVX512, ARM], ids=["avx2", "avx512", "arm"])
@pytest.mark.parametrize("kind", ["scn", "scl", "ae"])
def test_no_bf16_without_bf16_hardware_even_when_it_would_time_fastest(cpu, kind):
    paths, why = candidates(kind, False, cpu, threads=2)
    assert all(p.precision == "fp32" for p in paths) and "bf16 off: no amx_bf16 or avx512_bf16" in why
    every = [TrainPath(n, False, prec, 2 if n == 1 else 1) for n in (1, 2) for prec in ("fp32", "bf16")]
    fake = {p.name: (1e-4 if p.precision == "bf16" else 3e-3) for p in every}
    choice = choose_path(kind, False, cpu, 2, fake)
    assert choice.path.precision == "fp32" and "no amx_bf16" in choice.reason


def test_bf16_is_a_candidate_with_amx_and_chosen_only_when_it_times_faster():
    paths, _ = candidates("ae", False, AMX, threads=2)
    assert {p.precision for p in paths} == {"fp32", "bf16"}
    fast_bf16 = {p.name: (1e-3 if p.precision == "bf16" else 3e-3) for p in paths}
    assert choose_path("ae", False, AMX, 2, fast_bf16).path.precision == "bf16"
    slow_bf16 = {p.name: (9e-3 if p.precision == "bf16" else 3e-3) for p in paths}
    assert choose_path("ae", False, AMX, 2, slow_bf16).path.precision == "fp32"


@pytest.mark.parametrize(("cpu", "kind", "odd"), list(itertools.product([AVX2, AVX512, AMX], ["scn", "ae"],
                                                                        [False, True])))
def test_the_choice_is_never_slower_than_fast_fp32_on_one_process(cpu, kind, odd):
    paths, _ = candidates(kind, odd, cpu, threads=2)
    base = baseline(2)
    assert paths[0] == base
    for seed in range(30):
        timings = timings_for(paths, seed)
        choice = choose_path(kind, odd, cpu, 2, timings)
        assert timings[choice.path.name] <= timings[base.name]
        if choice.path != base:  # another path only when clearly (MARGIN) faster
            assert timings[choice.path.name] * (1 + autotune.MARGIN) <= timings[base.name]
        assert choice.path.name in choice.reason and cpu.model in choice.reason


def test_native_only_where_it_times_faster_and_only_for_what_it_covers():
    paths, _ = candidates("scn", False, AVX2, threads=2)
    assert {(p.native, p.processes) for p in paths} == {(False, 1), (True, 1), (False, 2), (True, 2)}
    # As measured on the AVX2 EPYC: native on one process loses to the Python fast loop.
    measured = {TrainPath(1, False, "fp32", 2).name: 231, TrainPath(1, True, "fp32", 2).name: 288,
                TrainPath(2, False, "fp32", 1).name: 200, TrainPath(2, True, "fp32", 1).name: 221}
    choice = choose_path("scn", False, AVX2, 2, measured)
    assert choice.path == TrainPath(2, False, "fp32", 1), choice.reason
    one_core = {TrainPath(1, False, "fp32", 1).name: 231, TrainPath(1, True, "fp32", 1).name: 288}
    assert choose_path("scn", False, AVX2, 1, one_core).path == baseline(1)
    faster = {TrainPath(1, False, "fp32", 1).name: 300, TrainPath(1, True, "fp32", 1).name: 200}
    assert choose_path("scn", True, AVX512, 1, faster).path == TrainPath(1, True, "fp32", 1)
    ae, why = candidates("ae", False, AVX512, threads=1)
    assert not any(p.native for p in ae) and "native off: it covers SCN maps only" in why
    unbuilt, why = candidates("scn", False, AVX2, threads=1, native_ok="not built yet")
    assert not any(p.native for p in unbuilt) and "native off: not built yet" in why


def test_pinned_fields_are_kept_and_other_cpus_limit_the_processes():
    paths, _ = candidates("scn", False, AVX2, threads=2, pinned={"processes": 1, "native": False})
    assert paths == [baseline(2)]
    choice = choose_path("scn", False, AVX2, 2, {}, pinned={"processes": 1, "native": False})
    assert choice.path == baseline(2) and "only path" in choice.reason
    # A pinned value auto would not choose is still what runs (TrainSettings checks it).
    only, _ = candidates("scn", False, AVX2, threads=2, pinned={"processes": 3})
    assert only == [TrainPath(3, False, "fp32", 1)]
    arm, why = candidates("scn", False, ARM, threads=4, native_ok="no g++")
    assert arm == [baseline(4)] and any("needs x86-64" in w for w in why)


def test_calibration_times_every_path_briefly_and_is_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("ACTIONMAP_TELEOP_AUTOTUNE_CACHE", str(tmp_path / "at.json"))
    paths = [baseline(1), TrainPath(2, False, "fp32", 1)]
    calls = []
    real = autotune.calibrate
    monkeypatch.setattr(autotune, "calibrate",
                        lambda *a, **k: calls.append(1) or real(*a, **{**k, "budget_s": 0.2}))
    timings, how = autotune.cached_calibration(AVX2, "scn", False, paths, state_dim=7, batch_size=64,
                                               map_config=SMALL)
    assert how == "calibrated now" and set(timings) == {p.name for p in paths}
    assert all(0 < t < 1 for t in timings.values())
    again, how = autotune.cached_calibration(AVX2, "scn", False, paths, state_dim=7, batch_size=64,
                                             map_config=SMALL)
    assert how == "cached" and again == timings and len(calls) == 1
    autotune.cached_calibration(AVX512, "scn", False, paths, state_dim=7, batch_size=64, map_config=SMALL)
    assert len(calls) == 2  # another CPU is timed again
    entries = json.loads((tmp_path / "at.json").read_text())
    assert len(entries) == 2 and {e["cpu"] for e in entries.values()} == {AVX2.model, AVX512.model}
    # Changed code (the native step's source, say) is timed again, not judged by old figures.
    monkeypatch.setattr(autotune, "_timed_code", lambda: "another source")
    autotune.cached_calibration(AVX2, "scn", False, paths, state_dim=7, batch_size=64, map_config=SMALL)
    assert len(calls) == 3


def test_auto_settings_fill_in_the_chosen_path_and_keep_the_pinned_ones(monkeypatch):
    fake = {TrainPath(1, False, "fp32", 2).name: 3e-3, TrainPath(2, False, "fp32", 1).name: 1e-3,
            TrainPath(1, True, "fp32", 2).name: 4e-3, TrainPath(2, True, "fp32", 1).name: 2e-3}
    monkeypatch.setattr(autotune, "cached_calibration", lambda *a, **k: (fake, "cached"))
    monkeypatch.setattr(autotune, "native_status", lambda *a, **k: None)
    s, choice = autotune.auto_settings(TrainSettings("scn", epochs=3), threads=2, n_train=1000, cpu=AVX2)
    assert (s.processes, s.native, s.precision) == (2, False, "fp32") and choice.path.threads == 1
    assert s.path_choice == choice.log_line and "fast fp32, 2 processes" in s.path_choice
    assert "AMD EPYC" in s.path_choice and "3.00x" in s.path_choice
    s, _ = autotune.auto_settings(TrainSettings("scn", native=True), {"native": True, "processes": 1},
                                  threads=2, n_train=1000, cpu=AVX2)
    assert (s.processes, s.native) == (1, True)
    ref, choice = autotune.auto_settings(TrainSettings("scn", loop="reference"), threads=2, n_train=1000,
                                         cpu=AVX2)
    assert ref == TrainSettings("scn", loop="reference") and "reference loop" in choice.reason


def test_native_is_not_built_for_a_short_run(monkeypatch):
    monkeypatch.setattr(autotune.native_step, "is_built", lambda: False)
    monkeypatch.setattr(autotune.native_step, "load", lambda: pytest.fail("must not build"))
    assert "not built yet" in autotune.native_status("scn", False, total_steps=100)
    assert autotune.native_status("ae", False, total_steps=10**6) == "it covers SCN maps only"


def test_train_with_the_defaults_logs_and_records_its_choice(tmp_path, capsys):
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    out = tmp_path / "auto.pt"
    assert main(["--data", data, "--map", "scn", "--epochs", "2", "--no-progress", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    line = next(x for x in err.splitlines() if "tuples (train/val/test)" in x)  # one line: data, path, why
    t = json.loads((tmp_path / "auto.report.json").read_text())["training"]
    assert line.endswith(f"; {t['path_choice']}")
    line = "train: " + t["path_choice"]
    assert any(f in line for f in ("avx2", "avx512f", "no SIMD flags read"))  # the CPU's features named
    step = "native" if t["native"] else "fast"
    where = f"{t['processes']} processes" if t["processes"] > 1 else f"1 process, {t['torch_threads']} thread"
    assert line.startswith(f"train: path: {step} {t['matmul_precision']}, {where}")
    if not read_cpu().bf16:
        assert t["matmul_precision"] == "fp32"


def test_explicit_flags_override_the_choice(tmp_path, capsys):
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    common = ["--data", data, "--map", "scn", "--epochs", "2", "--no-progress"]
    out = tmp_path / "pinned.pt"
    assert main([*common, "--processes", "1", "--no-native", "--precision", "fp32", "--threads", "1",
                 "--out", str(out)]) == 0
    assert "only path the pinned settings leave" in capsys.readouterr().err
    t = json.loads((tmp_path / "pinned.report.json").read_text())["training"]
    assert (t["processes"], t["native"], t["matmul_precision"], t["torch_threads"]) == (1, False, "fp32", 1)
    assert main([*common, "--processes", "auto", "--threads", "1", "--no-native",
                 "--out", str(tmp_path / "t.pt")]) == 0  # --threads pins one process
    t = json.loads((tmp_path / "t.report.json").read_text())["training"]
    assert t["processes"] == 1 and t["torch_threads"] == 1 and not t["native"]
    with pytest.raises(SystemExit):
        main([*common, "--processes", "many", "--out", str(tmp_path / "x.pt")])
    assert "expected 'auto' or a process count" in capsys.readouterr().err


def test_a_short_run_without_cached_timings_takes_the_baseline(tmp_path, monkeypatch):
    monkeypatch.setenv("ACTIONMAP_TELEOP_AUTOTUNE_CACHE", str(tmp_path / "at.json"))
    monkeypatch.setattr(autotune, "calibrate", lambda *a, **k: pytest.fail("calibrated a short run"))
    monkeypatch.setattr(autotune, "native_status", lambda *a, **k: None)
    _, choice = autotune.auto_settings(TrainSettings("scn", epochs=2), threads=2, n_train=1000, cpu=AVX2)
    assert choice.path == baseline(2) and "too short a run" in choice.reason


def test_train_runs_and_records_the_path_the_calibration_picks(tmp_path, monkeypatch, capsys):
    """The CLI end to end with injected timings (a 2-process path fastest) and CPU."""
    monkeypatch.setenv("ACTIONMAP_TELEOP_AUTOTUNE_CACHE", str(tmp_path / "at.json"))
    monkeypatch.setattr(autotune, "MIN_CALIBRATE_STEPS", 0)
    monkeypatch.setattr(autotune, "read_cpu", lambda: AVX2)
    monkeypatch.setattr(autotune, "native_status", lambda *a, **k: "not built yet")
    fake = {TrainPath(1, False, "fp32", 2).name: 3e-3, TrainPath(2, False, "fp32", 1).name: 1e-3}
    monkeypatch.setattr(autotune, "calibrate", lambda *a, **k: dict(fake))
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    torch.set_num_threads(2)
    try:
        assert main(["--data", data, "--map", "scn", "--epochs", "2", "--no-progress",
                     "--out", str(tmp_path / "dp.pt")]) == 0
    finally:
        torch.set_num_threads(1)
    err = capsys.readouterr().err
    assert "2 processes of 1 thread; path: fast fp32, 2 processes: AMD EPYC 7B13 (avx2 fma; no avx512f" in err
    assert "3.00x fast fp32, 1 process, 2 threads" in err and "(calibrated now)" in err
    t = json.loads((tmp_path / "dp.report.json").read_text())["training"]
    assert (t["processes"], t["native"], t["matmul_precision"]) == (2, False, "fp32")
    assert t["path_choice"].startswith("path: fast fp32, 2 processes")
