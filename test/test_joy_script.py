"""Scripted Joy: the script API, and joy_script publishing the segments over real DDS."""

import json

import numpy as np
import pytest
from ros_graph import RosGraph
from sensor_msgs.msg import Joy

from actionmap_teleop.joy.msgs import JOY_QOS
from actionmap_teleop.joy.script import ScriptedJoy, Segment, load_script_file, parse_script
from actionmap_teleop.nodes.joy_script import JoyScriptNode

SCRIPT = [[0.3, [0.0, 1.0], []], [0.2, [0.5, 0.0], [1]], [0.3, [-1.0, -0.5], [0, 1]]]


def test_parse_lists_mappings_and_strings():
    segs = parse_script(json.dumps(SCRIPT))
    assert segs[1] == Segment(0.2, (0.5, 0.0), (1,))
    assert parse_script([{"duration": 1, "axes": [1], "buttons": [0, 1]}]) == [Segment(1.0, (1.0,), (0, 1))]
    for bad in (
        "",
        "[]",
        "[[0.0, [1.0], []]]",
        "[[1.0, [nan], []]]",
        "[[1.0, 'x', []]]",
        "{a: 1}",
        "[{duration: 1, stick: [1]}]",
    ):
        with pytest.raises(ValueError):
            parse_script(bad)


def test_state_pads_and_ends():
    s = ScriptedJoy(parse_script(SCRIPT))
    assert (s.n_axes, s.n_buttons, s.duration_s) == (2, 2, pytest.approx(0.8))
    assert s.state(0.0) == ([0.0, 1.0], [0, 0])
    assert s.state(0.35) == ([0.5, 0.0], [1, 0])
    assert s.state(0.79) == ([-1.0, -0.5], [0, 1])
    assert s.state(0.8) is None and s.state(-0.1) is None
    samples = list(s.samples(50.0))
    assert len(samples) == 40 and samples[15][1:] == ([0.5, 0.0], [1, 0])


def test_load_script_file(tmp_path):
    (tmp_path / "s.yaml").write_text("script:\n  - [0.5, [0.0, 1.0], []]\n")
    assert load_script_file(tmp_path / "s.yaml") == [Segment(0.5, (0.0, 1.0), ())]
    (tmp_path / "s.json").write_text(json.dumps(SCRIPT))
    assert len(load_script_file(tmp_path / "s.json")) == 3


def _run(overrides):
    received: list[Joy] = []
    with RosGraph() as g:
        g.node("listener").create_subscription(Joy, "/joy", received.append, JOY_QOS)
        node = g.add(JoyScriptNode(context=g.context, overrides=overrides))
        assert g.spin_until(lambda: node.finished, timeout=10.0)
        g.spin_for(0.2)
    return received, node


@pytest.mark.parametrize("source", ["param", "file"])
def test_node_publishes_the_segments_in_order(tmp_path, source):
    if source == "param":
        overrides = {"script": json.dumps(SCRIPT)}
    else:
        (tmp_path / "s.json").write_text(json.dumps(SCRIPT))
        overrides = {"script_file": str(tmp_path / "s.json")}
    received, node = _run({**overrides, "rate_hz": 50.0})
    assert node.done.done()
    states = [(tuple(m.axes), tuple(m.buttons)) for m in received]
    assert states[-1] == ((0.0, 0.0), (0, 0))  # the final zero
    body = states[:-1]
    runs = [st for k, st in enumerate(body) if k == 0 or st != body[k - 1]]
    assert runs == [((0.0, 1.0), (0, 0)), ((0.5, 0.0), (1, 0)), ((-1.0, -0.5), (0, 1))]
    # Each message shows the segment of its own time (its stamp, from the first message on):
    # exact, however late a tick ran on a loaded machine.
    script = ScriptedJoy(parse_script(SCRIPT))
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in received[:-1]])
    for st, t_ns in zip(body, stamps - stamps[0], strict=True):
        axes, buttons = script.state(t_ns * 1e-9)
        assert st == (tuple(np.float32(axes).tolist()), tuple(buttons))
    assert 0.5 < (stamps[-1] - stamps[0]) * 1e-9 < 0.8
    assert len(body) >= 20  # 40 at 50 Hz; fewer only if ticks were very late


def test_bad_script_refuses_to_start():
    with RosGraph() as g, pytest.raises(ValueError):
        JoyScriptNode(context=g.context, overrides={"script": "[[1.0, [nan], []]]"})
