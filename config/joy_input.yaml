# Joy -> 2-D action (actionmap_teleop.nodes.joy_input), teleop_twist_joy-style parameters.
# The action has as many components as `axes` lists (2 for the learned maps).
joy_input:
  ros__parameters:
    joy_topic: joy
    action_topic: action
    realtime_priority: 0      # SCHED_FIFO priority (1-99) of the process; 0 = normal scheduling
    axes: [0, 1]              # Joy axis of each action component (-1: component is 0)
    scale: [1.0, 1.0]         # per component, after the dead zone
    invert: [false, false]    # per component: flip the sign
    deadzone: 0.05            # |v| <= deadzone -> 0, the rest rescaled to reach ±1
    enable_button: -1         # deadman button that must be held; -1: none
    max_action_norm: 1.0      # the action vector's norm is clipped to this
