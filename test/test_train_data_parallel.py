"""Data-parallel training (train.data_parallel): a mini-batch split over processes is the same step."""

from __future__ import annotations

import copy
import multiprocessing

import numpy as np
import pytest
import torch

from actionmap_teleop.maps.models import MapConfig, build_map
from actionmap_teleop.train.data_parallel import DataParallelStep, parameter_parts, split_rows
from actionmap_teleop.train.fused import FusedStep
from actionmap_teleop.train.loop import train_map
from actionmap_teleop.train.settings import TrainSettings

torch.set_num_threads(1)
SMALL = MapConfig(encoder_hidden=64, ae_hidden=64, scl_hidden=64, scn_phi=16, scn_hidden=(16,))


def data(n: int = 700, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, 7))
    return x, 0.01 * np.tanh(x @ rng.standard_normal((7, 7)))


def test_split_rows_covers_the_batch_in_order():
    assert split_rows(0, 139, 2) == [(0, 70), (70, 139)]
    assert split_rows(256, 512, 2) == [(256, 384), (384, 512)]
    assert split_rows(10, 11, 3) == [(10, 11), (11, 11), (11, 11)]  # a 1-row batch: the others idle
    assert parameter_parts(10, 3) == [slice(0, 4), slice(4, 7), slice(7, 10)]


@pytest.mark.parametrize("kind", ["scn", "scl", "ae"])
@pytest.mark.parametrize("odd", [False, True], ids=["plain", "odd-loss"])
def test_gradients_of_the_parts_sum_to_the_batch_gradient(kind, odd):
    torch.manual_seed(0)
    enc, dec = build_map(kind)
    step = FusedStep(enc, dec, lr=1e-3, odd=odd)
    g = torch.Generator().manual_seed(0)
    u = torch.cat([torch.randn(139, 7, generator=g), 0.5 * torch.randn(139, 7, generator=g)], dim=1)
    step.gradients(u, u[:, :7], u[:, 7:], 139)
    whole, whole_loss = step.flat.param.grad.clone(), step.take_loss_sum()
    parts = torch.zeros_like(whole)
    for s, e in split_rows(0, 139, 2):
        step.gradients(u[s:e], u[s:e, :7], u[s:e, 7:], 139)
        parts += step.flat.param.grad
    assert step.take_loss_sum() == pytest.approx(whole_loss, rel=1e-6)
    torch.testing.assert_close(parts, whole, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("kind", ["scn", "ae"])
def test_two_processes_train_the_same_weights_as_one(kind):
    x, xd = data()
    runs = {}
    for processes in (1, 2):
        settings = TrainSettings(kind, epochs=3, seed=0, odd_loss=True, lipschitz=1.5, processes=processes)
        runs[processes] = train_map(settings, x[:600], xd[:600], x[600:], xd[600:], SMALL)
    one, two = runs[1], runs[2]
    assert [h.train_loss for h in two.history] == pytest.approx([h.train_loss for h in one.history], rel=1e-4)
    assert two.best_epoch == one.best_epoch
    for p, q in zip([*one.encoder.parameters(), *one.decoder.parameters()],
                    [*two.encoder.parameters(), *two.decoder.parameters()], strict=True):
        torch.testing.assert_close(q, p, rtol=0, atol=1e-5)  # rounding of a split sum only
    assert multiprocessing.active_children() == []  # the worker ended with training


def test_three_processes_and_batches_shorter_than_the_process_count_step_like_one():
    torch.manual_seed(0)
    enc, dec = build_map("scn", SMALL)
    single = FusedStep(copy.deepcopy(enc), copy.deepcopy(dec), lr=1e-3, odd=True)
    enc_p, dec_p = copy.deepcopy(enc), copy.deepcopy(dec)
    parallel = FusedStep(enc_p, dec_p, lr=1e-3, odd=True)
    rows = torch.randn(300, 14)
    dp = DataParallelStep(parallel, enc_p, dec_p, rows, processes=3)  # three parts of the weights too
    try:
        for start, stop in [(0, 256), (256, 257), (257, 259), (259, 300)]:  # 1 and 2 rows: idle workers
            u = rows[start:stop]
            single.step(u, u[:, :7], u[:, 7:])
            dp.step_rows(start, stop)
            assert dp.take_loss_sum() == pytest.approx(single.take_loss_sum(), rel=1e-5)
        torch.testing.assert_close(parallel.flat.param.data, single.flat.param.data, rtol=0, atol=1e-5)
    finally:
        dp.close()


def test_interrupted_parallel_training_keeps_the_best_weights_and_ends_its_worker():
    x, xd = data()

    def stop_after_two(stats):
        if stats.epoch == 2:
            raise KeyboardInterrupt

    result = train_map(TrainSettings("scn", epochs=10, processes=2), x[:600], xd[:600], x[600:], xd[600:],
                       SMALL, on_epoch=stop_after_two)
    assert result.interrupted and len(result.history) == 2
    assert multiprocessing.active_children() == []


def test_a_worker_that_dies_fails_the_step_instead_of_hanging():
    torch.manual_seed(0)
    enc, dec = build_map("scn", SMALL)
    step = FusedStep(enc, dec, lr=1e-3, odd=False)
    rows = torch.randn(256, 14)
    dp = DataParallelStep(step, copy.deepcopy(enc), copy.deepcopy(dec), rows, processes=2)
    try:
        before = step.flat.param.data.clone()
        dp.step_rows(0, 256)
        assert not torch.equal(step.flat.param.data, before)  # a real step ran
        dp.procs[0].kill()
        dp.procs[0].join()
        with pytest.raises(RuntimeError, match="training worker 1 failed"):
            dp.step_rows(0, 256)
    finally:
        dp.close()
    assert multiprocessing.active_children() == []


@pytest.mark.parametrize("processes", [0, -1, 1.5])
def test_bad_process_counts_are_refused_before_training(processes):
    x, xd = data(100)
    with pytest.raises(ValueError, match="processes"):
        train_map(TrainSettings("scn", epochs=1, processes=processes), x[:80], xd[:80], x[80:], xd[80:],
                  SMALL)


def test_processes_need_the_fast_loop():
    x, xd = data(100)
    with pytest.raises(ValueError, match="fast loop"):
        train_map(TrainSettings("scn", epochs=1, processes=2, loop="reference"),
                  x[:80], xd[:80], x[80:], xd[80:], SMALL)
