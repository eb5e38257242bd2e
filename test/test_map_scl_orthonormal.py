"""SCL's deployed matrix h(x) has orthonormal columns (Gram–Schmidt), in the model and in the file."""

import numpy as np
import torch

from actionmap_teleop.maps.model_file import MapMetadata, export_map, load_map
from actionmap_teleop.maps.models import MapConfig, build_map, gram_schmidt
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE

torch.set_num_threads(1)


def test_deployed_matrix_columns_are_orthonormal_and_span_the_trained_ones():
    _, dec = build_map("scl")
    x = 2 * torch.randn(256, 7, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        h = dec.matrix(x)
        q = dec.deployed_matrix(x)
    gram = q.transpose(1, 2) @ q
    assert float((gram - torch.eye(2)).abs().max()) < 1e-5
    # Gram–Schmidt keeps the first column's direction and the span of both columns.
    cos = (q[:, :, 0] * h[:, :, 0]).sum(1) / h[:, :, 0].norm(dim=1)
    assert float((cos - 1).abs().max()) < 1e-5
    residual = h - q @ (q.transpose(1, 2) @ h)
    assert float(residual.abs().max()) < 1e-5
    # With n = 3 too (not hard-wired to two columns).
    m = torch.randn(8, 7, 3, generator=torch.Generator().manual_seed(1))
    g3 = gram_schmidt(m)
    assert float((g3.transpose(1, 2) @ g3 - torch.eye(3)).abs().max()) < 1e-5
    _, dec3 = build_map("scl", MapConfig(action_dim=3))
    assert dec3.deployed_matrix(x).shape == (256, 7, 3)


def test_exported_scl_columns_are_orthonormal(tmp_path):
    _, dec = build_map("scl")
    meta = MapMetadata(
        kind="scl",
        joint_names=list(ARM_JOINTS),
        state_mean=list(READY_POSE),
        state_std=[0.3] * 7,
        velocity_scale=0.02,
        action_dim=2,
        max_action_norm=1.0,
        action_scale=0.7,
        sample_period=0.01,
        stride=3,
        lipschitz_target=None,
        lipschitz_bound=1.0,
        data_fingerprint="none",
    )
    amap = load_map(export_map(dec, meta, tmp_path / "scl.pt"))
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = READY_POSE + 0.4 * rng.standard_normal(7)
        cols = np.stack([amap(q, np.array([1.0, 0.0])), amap(q, np.array([0.0, 1.0]))], axis=1)
        cols /= 0.7 * 0.02  # action_scale · velocity_scale
        np.testing.assert_allclose(cols.T @ cols, np.eye(2), atol=1e-5)
        a = rng.uniform(-0.7, 0.7, 2)
        np.testing.assert_allclose(amap(q, a), cols @ a * 0.7 * 0.02, atol=1e-7)  # linear in a
