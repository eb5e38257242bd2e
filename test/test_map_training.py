"""The training loop: lowers validation loss, keeps the best checkpoint, repeats for a seed, obeys options."""

import numpy as np
import torch

from actionmap_teleop.maps.lipschitz import dense_layers
from actionmap_teleop.maps.losses import map_loss
from actionmap_teleop.maps.model_file import export_map, load_map
from actionmap_teleop.maps.models import MapConfig, build_map
from actionmap_teleop.robot.panda import READY_POSE
from actionmap_teleop.train.loop import train_map
from actionmap_teleop.train.settings import TrainSettings

torch.set_num_threads(1)
SMALL = MapConfig(encoder_hidden=64, ae_hidden=64, scl_hidden=64, scn_phi=16, scn_hidden=(16,))


def toy_tuples(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = READY_POSE + 0.3 * rng.standard_normal((n, 7))
    a = rng.uniform(-1, 1, (n, 2))
    m1, m2 = np.random.default_rng(100).standard_normal((2, 7, 7))
    return x, 0.01 * (np.tanh(x @ m1) * a[:, :1] + np.cos(x @ m2) * a[:, 1:])


def normalised(result, x, xdot):
    n = result.normalisation
    xs = torch.tensor((x - n.state_mean) / n.state_std, dtype=torch.float32)
    return xs, torch.tensor(xdot / n.velocity_scale, dtype=torch.float32)


X, XD = toy_tuples(1200, 0)
TRAIN, VAL = np.arange(1080), np.arange(1080, 1200)


def run(kind, **kw):
    settings = TrainSettings(kind, **{"epochs": 8, "seed": 0, **kw})
    return train_map(settings, X[TRAIN], XD[TRAIN], X[VAL], XD[VAL], SMALL)


def test_training_lowers_validation_loss_and_keeps_the_best_weights():
    for kind in ("scn", "scl", "ae"):
        result = run(kind)
        torch.manual_seed(0)
        enc0, dec0 = build_map(kind, SMALL)  # the same initial weights as the run
        xv, xdv = normalised(result, X[VAL], XD[VAL])
        with torch.no_grad():
            initial = float(map_loss(enc0, dec0, xv, xdv).total)
            kept = float(map_loss(result.encoder, result.decoder, xv, xdv).total)
        assert result.best_val_loss < 0.5 * initial, (kind, initial, result.best_val_loss)
        assert abs(kept - result.best_val_loss) < 1e-6  # the returned weights are the best epoch's
        assert result.best_val_loss == min(h.val_loss for h in result.history)
        assert 0 < result.encoder_action_norm <= np.sqrt(2) and result.action_scale > 0


def test_same_seed_same_result_other_seed_differs():
    a, b, c = run("scn", epochs=2), run("scn", epochs=2), run("scn", epochs=2, seed=1)
    assert [h.val_loss for h in a.history] == [h.val_loss for h in b.history]
    for pa, pb in zip(a.decoder.parameters(), b.decoder.parameters(), strict=True):
        assert torch.equal(pa, pb)
    assert a.history[-1].val_loss != c.history[-1].val_loss


def test_callback_every_epoch_and_early_stop():
    seen = []
    settings = TrainSettings("ae", epochs=10, seed=0)
    result = train_map(
        settings,
        X[TRAIN],
        XD[TRAIN],
        X[VAL],
        XD[VAL],
        SMALL,
        on_epoch=lambda s: seen.append(s.epoch) or s.epoch < 3,
    )
    assert seen == [1, 2, 3] and len(result.history) == 3


def test_odd_regulariser_and_lipschitz_options():
    plain, odd = run("ae", epochs=6), run("ae", epochs=6, odd_loss=True)
    xv, xdv = normalised(plain, X[VAL], XD[VAL])
    with torch.no_grad():
        reg_plain = float(map_loss(plain.encoder, plain.decoder, xv, xdv, odd=True).regulariser)
        reg_odd = float(map_loss(odd.encoder, odd.decoder, xv, xdv, odd=True).regulariser)
    assert reg_odd < reg_plain  # the regulariser is what (Loss) training minimises
    capped = run("ae", epochs=2, lipschitz=0.8)
    for layer in dense_layers(capped.decoder):
        assert float(torch.linalg.matrix_norm(layer.weight.detach(), ord=2)) <= 0.8 + 1e-3


def test_loss_terms_match_the_formula():
    enc, dec = build_map("ae", SMALL)
    g = torch.Generator().manual_seed(0)
    x, xd = torch.randn(32, 7, generator=g), torch.randn(32, 7, generator=g)
    terms = map_loss(enc, dec, x, xd, odd=True)
    a = enc(x, xd)
    rec = 0.5 * ((xd - dec(x, a)) ** 2).sum(1).mean()
    reg = (
        ((-xd - dec(x, -a)) ** 2).sum(1) + (dec(x, 0 * a) ** 2).sum(1) + (enc(x, 0 * xd) ** 2).sum(1)
    ).mean()
    torch.testing.assert_close(terms.reconstruction, rec)
    torch.testing.assert_close(terms.regulariser, reg)
    torch.testing.assert_close(terms.total, rec + reg)


def test_the_exported_map_reproduces_the_trained_reconstruction(tmp_path):
    """Joystick actions from the encoder, through the file, give the trained decoder's ẋ (SCL too)."""
    for kind in ("scn", "scl", "ae"):
        result = run(kind, epochs=3)
        amap = load_map(export_map(result.decoder, result.metadata(0.01, 3, "sha256:toy"), tmp_path / kind))
        a_joy = result.joystick_actions(X[VAL], XD[VAL])
        assert np.linalg.norm(a_joy, axis=1).max() <= 1.2  # the training range fills the joystick's
        xv, xdv = normalised(result, X[VAL], XD[VAL])
        with torch.no_grad():
            trained = (
                result.decoder(xv, result.encoder(xv, xdv)).numpy() * result.normalisation.velocity_scale
            )
        np.testing.assert_allclose(amap.batch(X[VAL], a_joy), trained, rtol=1e-3, atol=1e-6)
