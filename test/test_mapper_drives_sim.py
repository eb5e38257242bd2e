"""joy_input -> mapper -> sim_robot over real DDS: the joints move as f predicts, and back."""

from __future__ import annotations

import math

import numpy as np
import pytest
from mode_switch_support import Joystick
from ros_graph import RosGraph
from sim_probe import SimProbe

from actionmap_teleop.graph import LEARNED_MAPS, Interface
from actionmap_teleop.maps.model_file import load_map
from actionmap_teleop.resources import model_file
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE, joint_limits

PUSH_S = 0.5


def push(graph: RosGraph, probe: SimProbe, joy: Joystick, h: float, v: float, seconds: float) -> None:
    """Hold the stick until the sim has taken `seconds` worth of moving steps, release it, and
    wait for a joint state, taken after the release, that says the arm stopped.

    Counting the sim's steps (one fixed-dt Euler step per joint state), not wall time, makes the
    push and its reverse the same length when the machine is busy: a starved sim timer or a
    stale-command halt would otherwise shorten one of them (CI once measured gap 0.62 so). And
    the state after the release, not the last one before it, is the pose the push ended at (a
    CI run once measured a reverse push as no motion at all, gap 1.02)."""
    joy.stick(h, v)
    before = len(probe.states)
    steps = round(seconds / probe.robot.dt)

    def moving_steps() -> int:
        return sum(1 for m in probe.states[before:] if np.any(np.abs(probe.velocities(m)[:7]) > 1e-9))

    assert graph.spin_until(lambda: moving_steps() >= steps, timeout=10 * seconds + 5.0), (
        f"{moving_steps()} of {steps} moving steps in {len(probe.states) - before} joint states")
    joy.stick(0.0, 0.0)
    released = len(probe.states)
    assert graph.spin_until(lambda: len(probe.states) > released + 2
                            and np.allclose(probe.velocities()[:7], 0.0), timeout=5.0), (
        f"{len(probe.states) - released} joint states after the release, the arm still moving")


KINDS = list(LEARNED_MAPS)
TIMING_SLACK = 0.2  # two unsynchronised 100 Hz timers and DDS: a few periods of 50


def offline_return_ratio(action_map, zero_offset: bool, period: float = 0.01) -> float:
    """Return gap / excursion of the same push-and-reverse, Euler-integrated off-line.

    Odd maps (SCN, SCL) come back to within the Euler error, except where the push ran a joint
    into its position limit (SCL's does); AE's oddness residual E leaves a gap of its own
    (METHOD §5), which the live loop cannot beat.
    """
    limits = joint_limits()  # the sim stops a joint at its limit: SCL's push reaches two
    q = READY_POSE.copy()
    excursion = 0.0
    for sign in (1.0, -1.0):
        for _ in range(round(PUSH_S / period)):
            qdot = action_map.joint_velocity(q, np.array([0.0, sign]))
            if zero_offset:
                qdot -= action_map.joint_velocity(q, np.zeros(2))
            q = limits.clamp_position(q + period * limits.scale_velocity(qdot)[0])
        excursion = excursion or float(np.linalg.norm(q - READY_POSE))
    return float(np.linalg.norm(q - READY_POSE)) / excursion


@pytest.mark.parametrize("kind", KINDS)
def test_push_moves_as_predicted_and_reverse_returns(kind: str) -> None:
    with RosGraph() as g:
        probe = SimProbe(g)
        for spec in Interface(kind).nodes():  # joy_input + mapper with the bundled map
            g.add(spec)
        joy = Joystick(g.node("stick"))
        g.spin_for(0.3)
        start = probe.positions()[:7].copy()
        np.testing.assert_allclose(start, READY_POSE, atol=1e-6)

        push(g, probe, joy, 0.0, 1.0, PUSH_S)  # stick up
        moved = probe.positions()[:7].copy()
        action_map = load_map(model_file(f"{kind}.pt"), ARM_JOINTS)
        predicted = action_map.joint_velocity(start, np.array([0.0, 1.0]))
        if kind.startswith("ae"):
            predicted -= action_map.joint_velocity(start, np.zeros(2))
        predicted, _ = joint_limits().scale_velocity(predicted)
        displacement = moved - start
        cosine = displacement @ predicted / (np.linalg.norm(displacement) * np.linalg.norm(predicted))
        assert np.linalg.norm(displacement) > 0.01, "the stick did not move the arm"
        assert cosine > 0.9, f"joints moved at {math.degrees(math.acos(cosine)):.0f} deg from f's direction"

        push(g, probe, joy, 0.0, -1.0, PUSH_S)  # the opposite, for the same time
        back = probe.positions()[:7]
        gap = np.linalg.norm(back - start) / np.linalg.norm(displacement)
        # Soft reversibility (METHOD §5): the live loop comes back as close as the map's
        # own Euler rollout does, up to timing. (The closed-form e^{TLν} bound with the
        # trained L is vacuous here: L is in the thousands.)
        expected = offline_return_ratio(action_map, zero_offset=kind.startswith("ae"))
        assert gap < expected + TIMING_SLACK, f"gap {gap:.2f} of the excursion, map alone {expected:.2f}"
