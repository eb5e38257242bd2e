#!/usr/bin/env python3
"""Write the bundled joystick recording, bags/demo_joy (rosbag2, sqlite3, topic /joy).

    python scripts/make_demo_joy_bag.py [--out bags/demo_joy] [--force]

A plausible 26 s session on a 2-axis stick at 50 Hz, as the joy driver would publish it
(axis 0 = left/right with left +1, axis 1 = up/down with up +1; 4 buttons). Deflections
rise and fall smoothly (raised-cosine ramps, ~0.35 s), a hand holding a stick wobbles a
little (small smooth noise while deflected) and a centred stick reads a few hundredths off
zero (below joy_input's 0.05 dead zone). Deterministic (fixed seed and start time), so
re-running gives the same content.

Timeline (s)      stick                          buttons (held ~0.15 s)
 0.0 -  1.5       centred
 1.5 -  4.0       up 0.8
 4.0 -  5.0       centred                        4.5: button 0 (gripper toggle / free)
 5.0 -  7.5       left 0.7
 7.5 -  8.5       centred
 8.5 - 11.5       diagonal up-left (0.6, 0.6)
11.5 - 12.5       centred
12.5 - 14.5       back (down) 0.7
14.5 - 15.5       centred                        15.0: button 1 (mode_switch: next mode)
15.5 - 17.5       up 0.8
17.5 - 18.0       centred
18.0 - 20.0       right 0.7 (axis 0 = -0.7)
20.0 - 21.0       centred                        20.5: button 1 (next mode again)
21.0 - 23.0       up-right (-0.5, 0.6)
23.0 - 24.0       centred                        23.5: button 2 (mode_switch: previous mode)
24.0 - 25.5       left 0.6
25.5 - 26.0       centred                        25.7: button 3 (free)
So mode_switch (next = 1, previous = 2) goes xy -> xz -> yz -> xz, with stick motion in
each mode. No press of the reset button (mode_switch's 6): the bag has buttons 0-3 only.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from actionmap_teleop.joy.bag import read_joy_bag, write_joy_bag  # noqa: E402

RATE_HZ = 50.0
START_NS = 1_767_225_600 * 1_000_000_000  # 2026-01-01T00:00:00Z: fixed, for a reproducible bag
N_BUTTONS = 4
RAMP_S = 0.35

# (start_s, end_s, axis0, axis1): stick holds; outside them it is centred.
HOLDS = [
    (1.5, 4.0, 0.0, 0.8),
    (5.0, 7.5, 0.7, 0.0),
    (8.5, 11.5, 0.6, 0.6),
    (12.5, 14.5, 0.0, -0.7),
    (15.5, 17.5, 0.0, 0.8),
    (18.0, 20.0, -0.7, 0.0),
    (21.0, 23.0, -0.5, 0.6),
    (24.0, 25.5, 0.6, 0.0),
]
PRESSES = [(4.5, 0), (15.0, 1), (20.5, 1), (23.5, 2), (25.7, 3)]  # (time_s, button)
PRESS_S = 0.15
DURATION_S = 26.0


def _envelope(t: float, start: float, end: float) -> float:
    """0 -> 1 -> 0 with raised-cosine ramps of RAMP_S inside [start, end]."""
    if t <= start or t >= end:
        return 0.0
    rise = min(1.0, (t - start) / RAMP_S)
    fall = min(1.0, (end - t) / RAMP_S)
    return 0.5 - 0.5 * math.cos(math.pi * min(rise, fall))


def _smooth_noise(rng: np.random.Generator, n: int, sigma: float, alpha: float = 0.1) -> np.ndarray:
    """Low-pass filtered Gaussian noise (first-order), std ~sigma: a hand's slow wobble."""
    white = rng.normal(0.0, sigma / math.sqrt(alpha / (2 - alpha)), size=(n, 2))
    out = np.zeros_like(white)
    for i in range(1, n):
        out[i] = (1 - alpha) * out[i - 1] + alpha * white[i]
    return out


def demo_samples() -> list[tuple[int, list[float], list[int]]]:
    rng = np.random.default_rng(20260101)
    n = int(DURATION_S * RATE_HZ) + 1
    wobble = _smooth_noise(rng, n, 0.02)
    rest_noise = _smooth_noise(rng, n, 0.008, alpha=0.3)
    samples = []
    for i in range(n):
        t = i / RATE_HZ
        stick = np.zeros(2)
        deflected = 0.0
        for start, end, a0, a1 in HOLDS:
            e = _envelope(t, start, end)
            stick += e * np.array([a0, a1])
            deflected = max(deflected, e)
        stick += deflected * wobble[i] + (1.0 - deflected) * rest_noise[i]
        stick = np.clip(np.round(stick, 4), -1.0, 1.0)
        buttons = [0] * N_BUTTONS
        for t_press, b in PRESSES:
            if t_press <= t < t_press + PRESS_S:
                buttons[b] = 1
        # A real driver's stamps jitter a little around the nominal period.
        jitter_ns = int(rng.normal(0.0, 0.7e6)) if 0 < i < n - 1 else 0
        samples.append((START_NS + int(round(t * 1e9)) + jitter_ns, stick.tolist(), buttons))
    return samples


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "bags" / "demo_joy")
    parser.add_argument("--force", action="store_true", help="replace an existing bag")
    args = parser.parse_args(argv)
    samples = demo_samples()
    count = write_joy_bag(args.out, samples, "/joy", overwrite=args.force)
    back = read_joy_bag(args.out)
    assert len(back) == count
    axes = np.array([s.axes for s in back])
    buttons = np.array([s.buttons for s in back])
    presses = int(np.sum(np.diff(buttons, axis=0) > 0))
    print(
        f"wrote {args.out}: {count} Joy messages on /joy, {(back[-1].t_ns - back[0].t_ns) * 1e-9:.2f} s, "
        f"axes range [{axes.min():.2f}, {axes.max():.2f}], {presses} button presses"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
