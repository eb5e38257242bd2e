"""mode_switch stops when its input goes stale: three zero commands, then silence.

With the real sim: the joystick stops publishing (the joy driver died), and later the
sim stops publishing joint states (it is taken off the executor).
"""

from __future__ import annotations

import numpy as np
from mode_switch_support import settle, sim_teleop

QUIET_S = 0.6  # well beyond input_timeout (0.2 s): nothing may follow the zeros
ZERO_REPEATS = 3  # config/mode_switch.yaml: zeros sent on each transition to halted


def moving(g, rec) -> bool:
    return g.spin_until(lambda: bool(rec.commands) and any(rec.commands[-1][1]), timeout=5.0)


def one_zero_then_silence(g, rec, t0: float) -> None:
    g.spin_until(lambda: bool(rec.commands) and not any(rec.commands[-1][1]), timeout=2.0)
    g.spin_for(QUIET_S)
    after = [c for (t, c) in rec.commands if t > t0]
    assert after, "no command at all after the input went stale"
    nonzero = [c for c in after if any(c)]
    zeros = [c for c in after if not any(c)]
    # Commands already in flight when the input stopped may be non-zero; then exactly
    # ZERO_REPEATS zeros (config/mode_switch.yaml), last.
    assert len(zeros) == ZERO_REPEATS and not any(any(c) for c in after[-ZERO_REPEATS:]), \
        f"{len(zeros)} zeros, {len(nonzero)} moving commands"
    assert len(nonzero) <= 40, f"{len(nonzero)} moving commands after the input stopped"


def test_stale_joystick_gives_one_zero() -> None:
    with sim_teleop() as (g, node, joy, rec):
        joy.stick(0.0, 1.0)
        assert moving(g, rec)
        joy.active = False  # the driver goes quiet with the stick deflected
        t0 = rec.commands[-1][0]
        one_zero_then_silence(g, rec, t0)
        assert settle(g, rec), "the sim kept moving after the zero command"
        q = rec.arm_q().copy()
        g.spin_for(0.3)
        assert np.allclose(rec.arm_q(), q, atol=1e-6)

        joy.active = True  # fresh input moves again
        assert moving(g, rec)


def test_stale_joint_state_gives_one_zero() -> None:
    with sim_teleop() as (g, node, joy, rec):
        joy.stick(1.0, 0.0)
        assert moving(g, rec)
        sim = next(n for n in g.nodes if n.get_name() not in ("mode_switch", "mode_switch_test"))
        g.executor.remove_node(sim)  # joint states stop
        t0 = rec.commands[-1][0]
        one_zero_then_silence(g, rec, t0)
