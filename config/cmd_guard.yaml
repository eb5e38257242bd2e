# Parameters of the `cmd_guard` node (descriptions and ranges: actionmap_teleop/nodes/cmd_guard.py).
# The commander's command_topic is remapped to input_topic; output_topic is the controller's.
cmd_guard:
  ros__parameters:
    input_topic: "~/commands"   # /cmd_guard/commands (follows the node's name and namespace)
    output_topic: forward_velocity_controller/commands
    timeout: 0.1                # s without a valid command -> zeros; older commands (DDS source stamp) refused
    check_rate_hz: 200.0        # watchdog checks: the arm stops within timeout + one check period
    zero_repeats: 3             # zeros sent when the stream stops, one per check period, then nothing
    joint_count: 7              # values per command; other lengths (and NaN/Inf) are refused
    realtime_priority: 0        # SCHED_FIFO priority (1-99) of the process; 0 = normal scheduling
