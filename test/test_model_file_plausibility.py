"""A map that cannot be what it claims is refused at load, allow-listed or not; a folder or an
oversized file is refused from its stat, unread; turning a check off says what it lets through."""

from __future__ import annotations

import dataclasses
import hashlib
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch
from fault_support import process_env
from ros_graph import next_domain_id
from torch import Tensor, nn

from actionmap_teleop.maps.model_file import (
    VELOCITY_LIMIT_MULTIPLE,
    ModelFileError,
    export_map,
    load_map,
    load_node_map,
    load_trusted_map,
)
from actionmap_teleop.maps.models import MapConfig
from actionmap_teleop.maps.models import SCNDecoder as RealSCN
from actionmap_teleop.resources import model_file
from actionmap_teleop.robot.profile import load_profile

torch.set_num_threads(1)
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")
BUNDLED = ("scn", "scn_loss", "scl", "ae", "ae_loss")


class SCNDecoder(nn.Module):
    """Named as the real one, so only what it computes betrays it: a bias on the output."""

    kind = "scn"

    def __init__(self) -> None:
        super().__init__()
        self.inner = RealSCN(MapConfig())
        self.bias = nn.Parameter(torch.full((7,), 0.5))

    def forward(self, x: Tensor, a: Tensor) -> Tensor:
        return self.inner(x, a) + self.bias

    def deploy(self, x: Tensor, a: Tensor) -> Tensor:
        return self.forward(x, a)


class Log:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def error(self, text: str) -> None:
        self.lines.append(("error", text))

    def info(self, text: str) -> None:
        self.lines.append(("info", text))

    def text(self) -> str:
        return "\n".join(t for _, t in self.lines)


def _allow(path: Path, tmp_path: Path) -> Path:
    allow = tmp_path / "allow.txt"
    allow.write_text(f"{hashlib.sha256(path.read_bytes()).hexdigest()}  {path.name}\n")
    return allow


def _scn_meta(**changes):
    return dataclasses.replace(load_map(model_file("scn.pt")).metadata, **changes)


@pytest.fixture
def huge_scale(tmp_path: Path) -> Path:
    torch.manual_seed(0)
    return export_map(RealSCN(MapConfig()), _scn_meta(velocity_scale=9e27), tmp_path / "huge.pt")


@pytest.fixture
def biased_scn(tmp_path: Path) -> Path:
    torch.manual_seed(0)
    return export_map(SCNDecoder(), _scn_meta(), tmp_path / "biased.pt")  # its digest made anew


def test_huge_velocity_scale_refused_even_when_allow_listed(huge_scale: Path, tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match=r"velocity_scale / \(stride · sample_period\).*outside"):
        load_trusted_map(huge_scale, None, allow_list=_allow(huge_scale, tmp_path),
                         robot=load_profile("panda"))


def test_scn_not_zero_at_rest_refused(biased_scn: Path, tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match=r"f\(x, 0\) is not 0") as err:
        load_trusted_map(biased_scn, None, allow_list=_allow(biased_scn, tmp_path))
    print(err.value)


def test_directory_refused_as_a_directory(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match="is a directory"):
        load_trusted_map(tmp_path, None)
    with pytest.raises(ModelFileError, match="is a directory"):
        load_map(tmp_path)


def test_oversized_file_refused_unread(tmp_path: Path, record_property) -> None:
    big = tmp_path / "big.pt"
    subprocess.run(["truncate", "-s", "3G", str(big)], check=True)  # sparse: no disk used
    script = textwrap.dedent(f"""
        import resource, time
        from actionmap_teleop.maps.model_file import ModelFileError, load_trusted_map
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t = time.monotonic()
        try:
            load_trusted_map({str(big)!r}, None)
        except ModelFileError as err:
            print("REFUSED", str(err).splitlines()[-1])
        print("SECONDS", time.monotonic() - t)
        print("GROWTH_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                         check=True).stdout
    print(out)
    values = dict(line.split(" ", 1) for line in out.splitlines() if line)
    assert "over the limit of 67108864" in values["REFUSED"], out
    assert int(values["GROWTH_KB"]) < 20_000, out  # unread: not the 3 GB, nor 64 MB of it
    assert float(values["SECONDS"]) < 1.0, out
    record_property("observed", f"3 GB model file refused unread in {float(values['SECONDS']) * 1e3:.1f} ms, "
                                f"RSS +{int(values['GROWTH_KB']) / 1024:.1f} MB (was: 14 s, 3.3 GB)")


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_maps_pass(name: str) -> None:
    trusted = load_trusted_map(model_file(f"{name}.pt"), None, robot=load_profile("panda"))
    print(f"{name}: largest velocity / limit over the probe {trusted.limit_ratio:.3f}")
    assert trusted.limit_ratio is not None and trusted.limit_ratio <= VELOCITY_LIMIT_MULTIPLE


def _params(**changes) -> dict:
    params = {"verify_model": True, "model_manifest": "", "model_allow_list": "",
              "model_max_bytes": 64 << 20, "map_plausibility_check": True}
    return {**params, **changes}


def test_check_off_says_loading_runs_the_files_code() -> None:
    log = Log()
    load_node_map(str(model_file("scn.pt")), _params(verify_model=False), log)
    assert any(level == "error" and "runs the file's code" in text for level, text in log.lines), log.text()


def test_plausibility_off_loads_loudly(huge_scale: Path, tmp_path: Path) -> None:
    log = Log()
    params = _params(model_allow_list=str(_allow(huge_scale, tmp_path)), map_plausibility_check=False)
    amap = load_node_map(str(huge_scale), params, log)
    assert amap.metadata.velocity_scale == 9e27
    assert any(level == "error" and "PLAUSIBILITY CHECK OFF" in text for level, text in log.lines), log.text()


def test_mapper_refuses_implausible_map_in_one_fatal_line(huge_scale: Path, tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "actionmap_teleop.nodes.mapper", "--ros-args", "-p", f"model:={huge_scale}",
         "-p", f"model_allow_list:={_allow(huge_scale, tmp_path)}"],
        capture_output=True, text=True, timeout=120, env=process_env(next_domain_id()),
    )
    log = result.stdout + result.stderr
    assert result.returncode != 0, log
    assert "cannot start" in log and "implausible metadata" in log and "huge.pt" in log, log
    assert "Traceback" not in log, log
