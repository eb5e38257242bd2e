"""One commander at a time: the first to send keeps the arm until it falls silent (sim_robot's rule)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class CommandArbiter:
    """The first commander keeps the arm until silent for `timeout_ns`; any other is refused.

    Commanders are publisher GIDs (bytes); times are monotonic ns. A timeout of 0 turns
    arbitration off (every command admitted), as does a command whose sender is unknown.
    """

    timeout_ns: int
    owner: bytes | None = None
    owner_heard_ns: int = 0
    refused: dict[bytes, int] = field(default_factory=dict)  # GID -> when it was last refused

    def admit(self, gid: bytes | None, now_ns: int) -> bool:
        if self.timeout_ns <= 0 or gid is None:
            return True
        if gid != self.owner and (self.owner is None or now_ns - self.owner_heard_ns > self.timeout_ns):
            self.owner = gid  # the first, or the owner has been silent that long: this one takes over
            self.refused.pop(gid, None)
        if gid == self.owner:
            self.owner_heard_ns = now_ns
            return True
        self.refused[gid] = now_ns
        return False

    def ignored(self, now_ns: int) -> tuple[bytes, ...]:
        """The refused commanders heard within the timeout (the others have given up)."""
        self.refused = {g: t for g, t in self.refused.items() if now_ns - t <= self.timeout_ns}
        return tuple(sorted(self.refused))
