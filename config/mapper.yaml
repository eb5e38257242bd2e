# Parameters of the `mapper` node (descriptions and ranges: actionmap_teleop/nodes/mapper.py).
mapper:
  ros__parameters:
    model: ""                 # a TorchScript map file; empty = default_model from models/
    default_model: scn.pt
    rate_hz: 100.0
    input_timeout: 0.2        # s, by header stamp, on the node's clock
    speed_scale: 1.0
    zero_offset: true         # AE only: subtract f(x, 0) so a released stick is zero
    action_topic: /action
    joint_state_topic: /joint_states
    command_topic: /forward_velocity_controller/commands
