"""Training picks its path for the CPU (train.autotune's rule): the native step for SCN where
it has vector kernels, processes on the cores of an x86-64 CPU, one process for a short run;
explicit settings win, the choice is logged and recorded. The chooser's tests inject the CPU
(fake feature sets), so they do not depend on this machine's CPU."""

from __future__ import annotations

import json

import pytest
import torch
from train_support import smooth_demos, write_npz

from actionmap_teleop.cli.train import main
from actionmap_teleop.train import autotune
from actionmap_teleop.train.autotune import CpuInfo, TrainPath, baseline, choose_path, read_cpu
from actionmap_teleop.train.settings import TrainSettings

torch.set_num_threads(1)
AVX2 = CpuInfo("AMD EPYC 7B13", frozenset({"sse4_2", "avx", "avx2", "fma"}), cores=2)
AVX512 = CpuInfo("Intel Xeon Platinum 8481C", frozenset({"avx2", "fma", "avx512f", "avx512bw"}),
                 cores=2)
SSE = CpuInfo("Intel Xeon E5-2670", frozenset({"sse4_2", "avx"}), cores=2)  # no AVX2: portable loops only
ARM = CpuInfo("Neoverse-N1", frozenset({"fp", "asimd"}), cores=4, machine="aarch64")
LONG = 4_000  # steps: past MIN_FAST_PATH_STEPS


def test_cpu_features_are_read_from_cpuinfo_text():
    text = ("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\n"
            "flags\t\t: fpu sse4_2 avx fma avx2\n\nprocessor\t: 1\nmodel name\t: AMD EPYC 7B13\n")
    cpu = read_cpu(text, cores=2)
    assert cpu.model == "AMD EPYC 7B13" and {"avx2", "fma"} <= cpu.flags and cpu.cores == 2
    assert cpu.native_kernels and AVX512.native_kernels and not SSE.native_kernels and not ARM.native_kernels
    assert not CpuInfo("x", frozenset({"avx2"}), 1).native_kernels  # the AVX2 kernels need FMA too
    assert "avx2 fma; no avx512f amx_tile amx_bf16 avx512_bf16" in cpu.describe()


@pytest.mark.parametrize("cpu", [AVX2, AVX512], ids=["avx2", "avx512"])
def test_a_long_scn_run_takes_the_native_step_on_every_core(cpu):
    choice = choose_path("scn", cpu, 2, LONG)
    assert choice.path == TrainPath(2, True, 1), choice.reason
    assert choice.log_line.startswith(f"path: native fp32, 2 processes: {cpu.model} (")
    assert "native: SCN, with the CPU's vector kernels; 2 processes: 2 cores" in choice.reason


@pytest.mark.parametrize("kind", ["scl", "ae"])
def test_other_maps_take_the_fused_step_on_every_core(kind):
    choice = choose_path(kind, AVX2, 2, LONG)
    assert choice.path == TrainPath(2, False, 1) and "native off: it covers SCN maps only" in choice.reason


def test_no_native_step_without_its_kernels_or_its_build():
    choice = choose_path("scn", SSE, 2, LONG)
    assert choice.path == TrainPath(2, False, 1) and "no avx512f or avx2 + fma kernels" in choice.reason
    unbuilt = choose_path("scn", AVX2, 2, LONG, native_ok="not built yet")
    assert not unbuilt.path.native and "native off: not built yet" in unbuilt.reason


def test_one_thread_or_a_short_run_stays_on_one_process():
    one = choose_path("scn", AVX2, 1, LONG)
    assert one.path == TrainPath(1, True, 1) and "1 process: 1 thread for this run" in one.reason
    short = choose_path("scn", AVX2, 2, autotune.MIN_FAST_PATH_STEPS - 1)
    assert short.path == baseline(2) and "steps: one process, no native step" in short.reason


def test_pinned_fields_are_kept_and_other_cpus_limit_the_processes():
    choice = choose_path("scn", AVX2, 2, LONG, pinned={"processes": 1, "native": False})
    assert choice.path == baseline(2) and "only path" in choice.reason
    # A pinned value auto would not choose is still what runs (TrainSettings checks it).
    assert choose_path("scn", AVX2, 2, LONG, pinned={"processes": 3}).path == TrainPath(3, True, 1)
    assert choose_path("ae", AVX2, 2, 10, pinned={"native": True}).path == TrainPath(1, True, 2)
    arm = choose_path("scn", ARM, 4, LONG, native_ok="no g++")
    assert arm.path == baseline(4) and "needs x86-64" in arm.reason


def test_auto_settings_fill_in_the_chosen_path_and_keep_the_pinned_ones(monkeypatch):
    monkeypatch.setattr(autotune, "native_status", lambda *a, **k: None)
    s, choice = autotune.auto_settings(TrainSettings("scn"), threads=2, n_train=1000, cpu=AVX2)
    assert (s.processes, s.native, s.precision) == (2, True, "fp32") and choice.path.threads == 1
    assert s.path_choice == choice.log_line and "native fp32, 2 processes" in s.path_choice
    s, _ = autotune.auto_settings(TrainSettings("scn", native=True), {"native": True, "processes": 1},
                                  threads=2, n_train=1000, cpu=AVX2)
    assert (s.processes, s.native) == (1, True)
    ref, choice = autotune.auto_settings(TrainSettings("scn", loop="reference"), threads=2, n_train=1000,
                                         cpu=AVX2)
    assert ref == TrainSettings("scn", loop="reference") and "reference loop" in choice.reason


def test_native_is_not_built_for_a_short_run(monkeypatch):
    monkeypatch.setattr(autotune.native_step, "is_built", lambda: False)
    monkeypatch.setattr(autotune.native_step, "load", lambda: pytest.fail("must not build"))
    assert "not built yet" in autotune.native_status("scn", total_steps=100)
    assert autotune.native_status("ae", total_steps=10**6) == "it covers SCN maps only"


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
    assert t["matmul_precision"] == "fp32" and (t["processes"], t["native"]) == (1, False)  # a short run


def test_explicit_flags_override_the_choice(tmp_path, capsys):
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    common = ["--data", data, "--map", "scn", "--epochs", "2", "--no-progress"]
    out = tmp_path / "pinned.pt"
    assert main([*common, "--processes", "1", "--no-native", "--threads", "1", "--out", str(out)]) == 0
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


def test_train_runs_and_records_the_path_the_rule_picks(tmp_path, monkeypatch, capsys):
    """The CLI end to end on an injected CPU, the short-run limit lifted: 2 processes."""
    monkeypatch.setattr(autotune, "MIN_FAST_PATH_STEPS", 0)
    monkeypatch.setattr(autotune, "read_cpu", lambda: AVX2)
    monkeypatch.setattr(autotune, "native_status", lambda *a, **k: "not built yet")
    data = write_npz(tmp_path / "demos.npz", smooth_demos(n_demos=4, samples=200))
    torch.set_num_threads(2)
    try:
        assert main(["--data", data, "--map", "scn", "--epochs", "2", "--no-progress",
                     "--out", str(tmp_path / "dp.pt")]) == 0
    finally:
        torch.set_num_threads(1)
    err = capsys.readouterr().err
    assert "2 processes of 1 thread; path: fast fp32, 2 processes: AMD EPYC 7B13 (avx2 fma; no avx512f" in err
    assert "native off: not built yet; 2 processes: 2 cores" in err
    t = json.loads((tmp_path / "dp.report.json").read_text())["training"]
    assert (t["processes"], t["native"], t["matmul_precision"]) == (2, False, "fp32")
    assert t["path_choice"].startswith("path: fast fp32, 2 processes")
