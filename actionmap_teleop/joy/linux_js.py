"""The Linux joystick interface (/dev/input/js*): event records, scaling, device lookup.

Each read gives 8-byte records `struct js_event {u32 time_ms; s16 value; u8 type; u8 number;}`
in native byte order; type 0x01 is a button, 0x02 an axis, or'ed with 0x80 for the
synthetic events the kernel sends on open to report the initial state.

Axis scaling follows ROS's joy_linux driver (joy_linux_node.cpp): the dead zone is cut out
of the raw value and the rest rescaled, and the sign is flipped,
`axis = -(v ∓ 32767 dz) / (32767 (1 - dz))`, because the kernel reports left and up as
negative while ROS Joy convention is left = +1 on X and up = +1 on Y. Values are also
clamped to [-1, 1] (the kernel's -32768 would give slightly more than 1).
"""

from __future__ import annotations

import fcntl
import os
import stat
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

JS_EVENT_BUTTON = 0x01
JS_EVENT_AXIS = 0x02
JS_EVENT_INIT = 0x80
EVENT_FORMAT = "=IhBB"  # native order, no padding: what read() on the device gives
EVENT_SIZE = struct.calcsize(EVENT_FORMAT)  # 8
AXIS_MAX = 32767


def _ioc_read(nr: int, size: int) -> int:
    """_IOR('j', nr, size) from <linux/ioctl.h> (read direction = 2)."""
    return (2 << 30) | (size << 16) | (ord("j") << 8) | nr


JSIOCGAXES = _ioc_read(0x11, 1)
JSIOCGBUTTONS = _ioc_read(0x12, 1)
NAME_LEN = 128


def JSIOCGNAME(length: int) -> int:  # noqa: N802 - the kernel's macro name
    return _ioc_read(0x13, length)


class JsEvent(NamedTuple):
    time_ms: int
    value: int
    type: int
    number: int

    @property
    def is_init(self) -> bool:
        return bool(self.type & JS_EVENT_INIT)

    @property
    def kind(self) -> int:
        """JS_EVENT_BUTTON, JS_EVENT_AXIS or something unknown, init flag removed."""
        return self.type & ~JS_EVENT_INIT


def pack_event(time_ms: int, value: int, type_: int, number: int) -> bytes:
    """One record as the kernel writes it (for recordings and tests)."""
    return struct.pack(EVENT_FORMAT, time_ms & 0xFFFFFFFF, value, type_, number)


def unpack_events(buf: bytes) -> tuple[list[JsEvent], bytes]:
    """Whole records in `buf`, and the trailing partial record (a pipe may split one)."""
    whole = len(buf) - len(buf) % EVENT_SIZE
    events = [JsEvent(*struct.unpack_from(EVENT_FORMAT, buf, off)) for off in range(0, whole, EVENT_SIZE)]
    return events, buf[whole:]


def scale_axis(value: int, deadzone: float) -> float:
    """Raw kernel axis value -> ROS Joy axis in [-1, 1] (joy_linux's sign and dead zone)."""
    unscaled_dz = AXIS_MAX * deadzone
    if value > unscaled_dz:
        v = value - unscaled_dz
    elif value < -unscaled_dz:
        v = value + unscaled_dz
    else:
        return 0.0
    return max(-1.0, min(1.0, -v / ((1.0 - deadzone) * AXIS_MAX)))


@dataclass
class JoyState:
    """Current axes and buttons, grown as events name new indices (sizes may be unknown)."""

    deadzone: float = 0.05
    axes: list[float] = field(default_factory=list)
    buttons: list[int] = field(default_factory=list)

    @classmethod
    def sized(cls, deadzone: float, n_axes: int | None, n_buttons: int | None) -> JoyState:
        return cls(deadzone, [0.0] * (n_axes or 0), [0] * (n_buttons or 0))

    def apply(self, event: JsEvent) -> str:
        """Update from one event; returns 'button' (publish now), 'axis' (publish soon) or 'unknown'.

        Initial-state events count as 'axis' so that the burst on open is coalesced into one
        message, as joy_linux does.
        """
        if event.kind == JS_EVENT_BUTTON:
            _grow(self.buttons, event.number, 0)
            self.buttons[event.number] = 1 if event.value else 0
            return "axis" if event.is_init else "button"
        if event.kind == JS_EVENT_AXIS:
            _grow(self.axes, event.number, 0.0)
            self.axes[event.number] = scale_axis(event.value, self.deadzone)
            return "axis"
        return "unknown"


def _grow(values: list, index: int, fill) -> None:
    if index >= len(values):
        values.extend([fill] * (index + 1 - len(values)))


class JsDevice:
    """A joystick device (or a FIFO / regular file of recorded records) read without blocking.

    A FIFO is opened read-write: holding a write end ourselves, it never reads as ended
    while no writer is connected (select() would otherwise report it readable forever).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        mode = os.stat(self.path).st_mode
        if stat.S_ISFIFO(mode):
            self.fd = os.open(self.path, os.O_RDWR | os.O_NONBLOCK)
        else:
            if stat.S_ISCHR(mode):
                # joy_linux's workaround: the first open may report the state at the last close.
                os.close(os.open(self.path, os.O_RDONLY | os.O_NONBLOCK))
            self.fd = os.open(self.path, os.O_RDONLY | os.O_NONBLOCK)
        self.at_end = False  # the last read hit the end of a file: nothing more will come
        self._rest = b""
        self.name = _ioctl_name(self.fd)
        self.n_axes = _ioctl_u8(self.fd, JSIOCGAXES)
        self.n_buttons = _ioctl_u8(self.fd, JSIOCGBUTTONS)

    def fileno(self) -> int:
        return self.fd

    def read_events(self) -> list[JsEvent]:
        """Every whole record available now; a real error (device unplugged) raises OSError."""
        chunks = []
        self.at_end = False
        while True:
            try:
                chunk = os.read(self.fd, 64 * EVENT_SIZE)
            except BlockingIOError:
                break
            except InterruptedError:
                continue
            if not chunk:
                self.at_end = True
                break
            chunks.append(chunk)
        if not chunks:
            return []
        events, self._rest = unpack_events(self._rest + b"".join(chunks))
        return events

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def _ioctl_name(fd: int) -> str | None:
    buf = bytearray(NAME_LEN)
    try:
        fcntl.ioctl(fd, JSIOCGNAME(NAME_LEN), buf, True)
    except OSError:  # not a joystick (FIFO, file): no name
        return None
    return bytes(buf).split(b"\0", 1)[0].decode(errors="replace")


def _ioctl_u8(fd: int, request: int) -> int | None:
    buf = bytearray(1)
    try:
        fcntl.ioctl(fd, request, buf, True)
    except OSError:
        return None
    return buf[0]


def device_name(path: str | Path) -> str | None:
    """The joystick's name (JSIOCGNAME), or None if `path` cannot be opened or is not one."""
    try:
        fd = os.open(str(path), os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        return _ioctl_name(fd)
    finally:
        os.close(fd)


def find_device_by_name(name: str, candidates: Iterable[str | Path] | None = None) -> str | None:
    """First /dev/input/js* whose name contains `name` (joy_linux's `dev_name` rule)."""
    if candidates is None:
        candidates = sorted(Path("/dev/input").glob("js*"))
    for path in candidates:
        found = device_name(path)
        if found is not None and name in found:
            return str(path)
    return None
