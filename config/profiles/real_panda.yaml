# A real Franka Panda behind ros2_control's JointGroupVelocityController (franka_ros2).
# One params file for every node of the loop: `--ros-args --params-file real_panda.yaml`.
# What it relies on and what has not been tested on hardware: README, "On a real arm".
#
# The controller runs at 1 kHz and holds the last velocity between messages, so a command
# step reaches the motors within one 1 ms tick. The commanders therefore also run at 1 kHz
# (rate_hz), and their shaper bounds every step of the stream the controller applies to half
# of Franka's acceleration and jerk limits. libfranka's own rate limiter is a second barrier.
mapper:
  ros__parameters:
    robot: panda              # config/robots/panda.yaml: the map must be a Panda map
    map_plausibility_check: true  # never off on hardware: implausible maps are refused
    rate_hz: 1000.0
    step_on_input: false      # commands one period apart (the shaper's bounds are per period)
    input_timeout: 0.1        # s
    speed_scale: 0.3
    shaper: true
    shaper_limit_scale: 0.5   # half of Franka's velocity, acceleration and jerk limits
    zero_repeats: 10          # 10 ms of zeros at 1 kHz
    command_topic: cmd_guard/commands  # cmd_guard forwards them to the controller
    joint_state_topic: joint_states

mode_switch:
  ros__parameters:
    robot: panda              # config/robots/panda.yaml
    rate_hz: 1000.0
    input_timeout: 0.1
    joint_state_timeout: 0.1
    enable_button: 0          # dead-man: the trigger must be held to move
    scale_linear: 0.03        # m/s at full deflection (0.3 x the sim's 0.1)
    scale_angular: 0.15       # rad/s at full deflection (0.3 x 0.5)
    shaper: true
    shaper_limit_scale: 0.5
    zero_repeats: 10
    command_topic: cmd_guard/commands

joy_input:
  ros__parameters:
    enable_button: 0          # dead-man: the trigger must be held; released -> the mapper halts

cmd_guard:
  ros__parameters:
    input_topic: cmd_guard/commands
    output_topic: forward_velocity_controller/commands
    timeout: 0.1              # s without a command -> zeros (the controller has no timeout)
