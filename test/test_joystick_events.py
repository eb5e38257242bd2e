"""Linux joystick event records: parsing, joy_linux's scaling and sign, state updates."""

import os
import struct

import pytest

from actionmap_teleop.joy import linux_js as js


def test_record_layout_matches_struct_js_event():
    assert js.EVENT_SIZE == 8
    raw = struct.pack("=IhBB", 123456, -32767, js.JS_EVENT_AXIS, 1)
    assert js.pack_event(123456, -32767, js.JS_EVENT_AXIS, 1) == raw
    events, rest = js.unpack_events(raw + raw[:5])
    assert events == [js.JsEvent(123456, -32767, 2, 1)] and rest == raw[:5]
    init = js.JsEvent(0, 1, js.JS_EVENT_BUTTON | js.JS_EVENT_INIT, 3)
    assert init.is_init and init.kind == js.JS_EVENT_BUTTON


def test_scaling_follows_joy_linux_sign_and_deadzone():
    # Kernel: left and up are negative; ROS Joy: left and up are +1.
    assert js.scale_axis(-32767, 0.05) == pytest.approx(1.0)
    assert js.scale_axis(32767, 0.05) == pytest.approx(-1.0)
    assert js.scale_axis(-32768, 0.05) == 1.0  # clamped
    dz = 0.05 * 32767
    assert js.scale_axis(int(dz) - 1, 0.05) == 0.0 and js.scale_axis(-int(dz) + 1, 0.05) == 0.0
    # Rescaled, continuous at the dead-zone edge: halfway between edge and end -> 0.5.
    assert js.scale_axis(-round(dz + (32767 - dz) / 2), 0.05) == pytest.approx(0.5, abs=1e-4)
    assert js.scale_axis(-16384, 0.0) == pytest.approx(0.5, abs=1e-4)


def test_state_grows_and_classifies_events():
    st = js.JoyState(deadzone=0.0)
    assert st.apply(js.JsEvent(0, 0, js.JS_EVENT_AXIS | js.JS_EVENT_INIT, 1)) == "axis"
    assert st.apply(js.JsEvent(0, 1, js.JS_EVENT_BUTTON | js.JS_EVENT_INIT, 2)) == "axis"  # init: coalesced
    assert st.apply(js.JsEvent(5, 1, js.JS_EVENT_BUTTON, 0)) == "button"
    assert st.apply(js.JsEvent(6, -32767, js.JS_EVENT_AXIS, 0)) == "axis"
    assert st.apply(js.JsEvent(7, 0, 0x10, 0)) == "unknown"
    assert st.axes == [pytest.approx(1.0), 0.0] and st.buttons == [1, 0, 1]


def test_device_reads_a_pipe_with_split_records(tmp_path):
    fifo = tmp_path / "js"
    os.mkfifo(fifo)
    dev = js.JsDevice(fifo)
    try:
        assert dev.name is None and dev.n_axes is None  # not a joystick: no ioctl answers
        w = os.open(fifo, os.O_WRONLY)
        rec = js.pack_event(1, 100, js.JS_EVENT_AXIS, 0) + js.pack_event(2, 1, js.JS_EVENT_BUTTON, 4)
        os.write(w, rec[:11])
        assert dev.read_events() == [js.JsEvent(1, 100, 2, 0)]
        os.write(w, rec[11:])
        assert dev.read_events() == [js.JsEvent(2, 1, 1, 4)]
        os.close(w)
        assert dev.read_events() == [] and not dev.at_end  # we hold a write end: never "ended"
    finally:
        dev.close()


def test_find_device_by_name_skips_non_joysticks(tmp_path):
    (tmp_path / "js0").write_bytes(b"")
    assert js.device_name(tmp_path / "js0") is None
    assert js.find_device_by_name("Logitech", [tmp_path / "js0", tmp_path / "missing"]) is None
