"""Safety checks of the live loop that need no ROS: limits, halting, model trust.

- `limits`: joint-limit-aware scaling of a whole joint-velocity command.
- `halt`: the zero-on-halt latch (zero repeated N times on each halt, then nothing).
- `model_check`: SHA-256 of a model file against the bundled manifest or an allow list;
  `load_trusted_map` checks and loads the same bytes (one read).
- `arbiter`: one commander at a time (sim_robot: the first keeps the arm until silent).
- `command_guard`: cmd_guard's rules (forward, refuse with a zero, stop a silent stream).
"""
