"""export_map -> load_map gives the same map: outputs, metadata, units, hashes."""

import dataclasses

import numpy as np
import pytest
import torch

from actionmap_teleop import __version__
from actionmap_teleop.maps.model_file import DeployedMap, MapMetadata, export_map, load_map, weights_sha256
from actionmap_teleop.maps.models import build_map, parameter_count
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE

torch.set_num_threads(1)


def metadata(kind: str) -> MapMetadata:
    return MapMetadata(
        kind=kind,
        joint_names=list(ARM_JOINTS),
        state_mean=list(READY_POSE),
        state_std=[0.2, 0.3, 0.2, 0.25, 0.2, 0.3, 0.4],
        velocity_scale=0.015,
        action_dim=2,
        max_action_norm=1.0,
        action_scale=0.8,
        sample_period=0.01,
        stride=3,
        lipschitz_target=2.0,
        lipschitz_bound=7.5,
        data_fingerprint="sha256:abc",
        training={"epochs": 1, "seed": 3},
    )


@pytest.mark.parametrize("kind", ["scn", "scl", "ae"])
def test_round_trip(kind, tmp_path):
    torch.manual_seed(0)
    _, dec = build_map(kind)
    meta = metadata(kind)
    path = export_map(dec, meta, tmp_path / f"{kind}.pt")
    amap = load_map(path)

    assert amap.metadata == dataclasses.replace(
        meta,
        library_version=__version__,
        parameter_count=parameter_count(dec),
        weights_sha256=weights_sha256(amap.module),
    )
    assert amap.parameter_count == parameter_count(dec) and amap.kind == kind
    eager = DeployedMap(
        dec,
        torch.tensor(meta.state_mean),
        torch.tensor(meta.state_std),
        meta.velocity_scale,
        meta.action_scale,
    ).eval()
    rng = np.random.default_rng(0)
    q = READY_POSE + 0.5 * rng.standard_normal((64, 7))
    a = rng.uniform(-0.7, 0.7, (64, 2))
    with torch.no_grad():
        want = eager(torch.tensor(q, dtype=torch.float32), torch.tensor(a, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(amap.batch(q, a), want, rtol=1e-6, atol=1e-9)
    for i in range(8):
        out = amap(q[i], a[i])
        assert out.shape == (7,) and out.dtype == np.float64
        with torch.no_grad():  # one sample: the same single-row computation in eager mode
            one = eager(
                torch.tensor(q[i], dtype=torch.float32), torch.tensor(a[i], dtype=torch.float32)
            ).numpy()
        np.testing.assert_allclose(out, one, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(out, want[i], rtol=1e-4, atol=1e-8)
        np.testing.assert_allclose(amap.joint_velocity(q[i], a[i]), out / (3 * 0.01), rtol=1e-12)
    # Loading twice gives the very same map.
    np.testing.assert_array_equal(load_map(path).batch(q, a), amap.batch(q, a))
    # Joystick actions beyond the max norm are clipped, keeping the direction.
    np.testing.assert_allclose(amap(q[0], np.array([3.0, 4.0])), amap(q[0], np.array([0.6, 0.8])), atol=1e-9)
    with pytest.raises(ValueError):
        amap(q[0][:6], a[0])
    with pytest.raises(ValueError):
        amap(q[0], np.array([np.nan, 0.0]))


def test_export_refuses_a_kind_mismatch(tmp_path):
    _, dec = build_map("ae")
    with pytest.raises(ValueError, match="kind"):
        export_map(dec, metadata("scn"), tmp_path / "x.pt")
    assert not (tmp_path / "x.pt").exists()
