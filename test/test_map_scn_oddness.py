"""SCN is odd in the action by construction: f(x, −a) = −f(x, a), f(x, 0) = 0 — always."""

import numpy as np
import torch

from actionmap_teleop.maps.model_file import export_map, load_map
from actionmap_teleop.maps.models import build_map
from actionmap_teleop.robot.panda import READY_POSE
from actionmap_teleop.train.loop import train_map
from actionmap_teleop.train.settings import TrainSettings

torch.set_num_threads(1)
SAMPLE_PERIOD, STRIDE = 0.01, 3


def toy_tuples(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """State-dependent velocities linear in a hidden 2-D action (learnable, not odd-biased)."""
    rng = np.random.default_rng(seed)
    x = READY_POSE + 0.3 * rng.standard_normal((n, 7))
    a = rng.uniform(-1, 1, (n, 2))
    m1, m2 = np.random.default_rng(100).standard_normal((2, 7, 7))
    return x, 0.01 * (np.tanh(x @ m1) * a[:, :1] + np.cos(x @ m2) * a[:, 1:])


def oddness(decoder, x: torch.Tensor, a: torch.Tensor) -> tuple[float, float]:
    with torch.no_grad():
        return float((decoder(x, a) + decoder(x, -a)).abs().max()), float(decoder(x, 0 * a).abs().max())


def test_scn_is_odd_before_and_after_training_and_through_the_file(tmp_path):
    g = torch.Generator().manual_seed(1)
    x = 3 * torch.randn(512, 7, generator=g)
    a = 2 * torch.randn(512, 2, generator=g)
    _, fresh = build_map("scn")
    odd, zero = oddness(fresh, x, a)
    assert odd <= 1e-6 and zero == 0.0
    with torch.no_grad():
        assert float(fresh(x, a).abs().max()) > 1e-2  # not trivially zero

    xs, xd = toy_tuples(600, 0)
    result = train_map(TrainSettings("scn", epochs=3, seed=0), xs[:500], xd[:500], xs[500:], xd[500:])
    odd, zero = oddness(result.decoder, x, a)
    assert odd <= 1e-6 and zero == 0.0

    fp = "sha256:test"
    amap = load_map(
        export_map(result.decoder, result.metadata(SAMPLE_PERIOD, STRIDE, fp), tmp_path / "scn.pt")
    )
    q = torch.as_tensor(READY_POSE, dtype=torch.float32) + 0.5 * torch.randn(256, 7, generator=g)
    aj = torch.randn(256, 2, generator=g)
    with torch.no_grad():
        out = amap.module(q, aj)
        assert float((out + amap.module(q, -aj)).abs().max()) <= 1e-6
        assert float(amap.module(q, 0 * aj).abs().max()) == 0.0
    assert float(out.abs().max()) > 1e-5
    for qi in q[:10].numpy():
        np.testing.assert_array_equal(amap(qi, np.zeros(2)), np.zeros(7))
        np.testing.assert_allclose(
            amap(qi, np.array([0.3, -0.6])), -amap(qi, np.array([-0.3, 0.6])), atol=1e-7
        )
