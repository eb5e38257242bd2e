# Parameters of the `mapper` node (descriptions and ranges: actionmap_teleop/nodes/mapper.py).
mapper:
  ros__parameters:
    robot: panda              # the arm's profile (config/robots/); the map must be trained for it
    model: ""                 # a TorchScript map file; empty = default_model from models/
    default_model: scn.pt
    verify_model: true        # load only files whose SHA-256 is trusted; false = development only
    model_manifest: ""        # empty = the bundled models/MANIFEST.json
    model_allow_list: ""      # a file of extra trusted digests (manifest JSON or sha256sum lines)
    model_max_bytes: 67108864 # 64 MB: a larger model file is refused from its stat, unread
    map_plausibility_check: true  # refuse implausible maps (scales, probed velocities); false = development only
    rate_hz: 100.0
    realtime_priority: 0      # SCHED_FIFO priority (1-99) of the process; 0 = normal scheduling
    lockstep: false           # true: one command per action, no timer (with sim_robot lockstep)
    step_on_input: true       # step at once on a fresh action (latency), and every period anyway; not with the shaper on
    input_timeout: 0.2        # s, by header stamp, on the node's clock
    zero_repeats: 3           # zeros sent on each transition to halted (one per period), then nothing
    joint_limit_margin: 0.1   # rad: within this of a position limit the whole command slows
    speed_scale: 1.0
    zero_offset: true         # AE only: subtract f(x, 0) so a released stick is zero
    shaper: true              # bound each command's change by the arm's acceleration/jerk limits; a halt decelerates
    shaper_limit_scale: 1.0   # fraction of those limits (and of the velocity limits) the shaper allows
    action_topic: action
    joint_state_topic: joint_states
    command_topic: forward_velocity_controller/commands
    robot_status_topic: sim_robot/status
