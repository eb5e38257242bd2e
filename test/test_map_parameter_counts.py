"""Parameter counts follow the configuration (formulas written out here), and SCN ≤ AE ≈ SCL ≈ 70 k."""

import pytest

from actionmap_teleop.maps.models import MapConfig, build_map, parameter_count


def dense(sizes: list[int]) -> int:
    return sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:], strict=True))


def expected(kind: str, c: MapConfig) -> tuple[int, int]:
    d, n = c.state_dim, c.action_dim
    enc = dense([2 * d, c.encoder_hidden, c.encoder_hidden, n])
    if kind == "ae":
        return enc, dense([d + n, c.ae_hidden, c.ae_hidden, d])
    if kind == "scl":
        return enc, dense([d, c.scl_hidden, c.scl_hidden, d * n])
    w = c.scn_phi
    widths = [n, *c.scn_hidden, d]
    tensor = sum(h * w * m + h * m for m, h in zip(widths[:-1], widths[1:], strict=True))  # H and B, no bias
    return enc, dense([d] + [w] * c.scn_phi_layers) + tensor


CONFIGS = [
    MapConfig(),
    MapConfig(
        state_dim=6,
        action_dim=3,
        encoder_hidden=64,
        ae_hidden=100,
        scl_hidden=90,
        scn_phi=20,
        scn_phi_layers=3,
        scn_hidden=(16,),
    ),
]


@pytest.mark.parametrize("cfg", CONFIGS)
@pytest.mark.parametrize("kind", ["scn", "scl", "ae"])
def test_counts_match_the_formula(kind, cfg):
    enc, dec = build_map(kind, cfg)
    assert (parameter_count(enc), parameter_count(dec)) == expected(kind, cfg)


def test_default_budget_is_the_papers():
    counts = {k: parameter_count(build_map(k)[1]) for k in ("scn", "scl", "ae")}
    print(counts)
    assert counts["scn"] <= min(counts["ae"], counts["scl"])
    assert counts["scn"] >= 60_000 and all(65_000 <= counts[k] <= 75_000 for k in ("ae", "scl"))
