# Mode-switching baseline preset: Xbox-style pad (Xbox 360 / One, Logitech F710 in X mode)
# with joy_linux: axes 0/1 = left stick (left +1, up +1), 2 = LT, 3/4 = right stick, 5 = RT,
# 6/7 = d-pad; buttons 0 = A, 1 = B, 2 = X, 3 = Y, 4 = LB, 5 = RB, 6 = back, 7 = start.
# (The SDL-based ROS 2 joy_node numbers buttons differently: check with a Joy echo.)
# Index -1 disables an axis or button (teleop_twist_joy's convention).
#
# What the stick does in each mode (base frame, REP 103: x forward, y left, z up):
#   xy:         forward -> +x,      left -> +y
#   xz:         forward -> +z (up), left -> -x (right -> forward; seen from the robot's right)
#   yz:         forward -> +z (up), left -> +y (seen from behind the robot)
#   yaw_pitch:  left -> +yaw (CCW from above), forward -> +pitch (hand tips forward like the stick)
#   pitch_roll: forward -> +pitch,  left -> -roll (hand tips left like the stick)
#   yaw_roll:   left -> +yaw,       forward -> +roll
# Rotations are about the base axes at the hand (yaw = z, pitch = y, roll = x); the hand's
# position is held. Buttons act on press; after a reset the node waits for a centred stick.
mode_switch:
  ros__parameters:
    robot: panda              # the arm's profile (config/robots/): its joints, limits, kinematics
    joy_topic: joy
    joint_state_topic: joint_states
    command_topic: forward_velocity_controller/commands
    mode_topic: mode_switch/mode
    reset_service: reset
    robot_status_topic: sim_robot/status   # relays the sim's COLLISION_REFUSED

    axis_horizontal: 0        # left stick left/right
    axis_vertical: 1          # left stick up/down
    enable_button: -1         # deadman; -1: none (0 = A would make it one)
    next_mode_button: 5       # RB
    previous_mode_button: 4   # LB
    reset_button: 3           # Y

    deadzone: 0.1
    scale_linear: 0.1         # m/s at full deflection
    scale_angular: 0.5        # rad/s at full deflection

    initial_mode: xy
    rate_hz: 100.0
    lockstep: false
    realtime_priority: 0      # SCHED_FIFO priority (1-99) of the process; 0 = normal scheduling
    input_timeout: 0.2        # s without Joy (joy's autorepeat_rate must be above 1/this)
    joint_state_timeout: 0.2  # s without /joint_states
    zero_repeats: 3           # zeros sent on each transition to halted (one per period), then nothing
    joint_limit_margin: 0.1   # rad: within this of a position limit the whole command slows

    # Closed loop (cartesian.hold): held DOFs pulled back; slow/stop towards singularities.
    hold_gain: 10.0                        # 1/s; 0: open loop (the hand may drift)
    lower_singularity_threshold: 17.0      # condition number (READY_POSE: 8.0)
    hard_stop_singularity_threshold: 30.0  # condition number

    damping: 0.0001               # lambda^2 of the damped least squares
    singularity_threshold: 0.02   # manipulability (READY_POSE: 0.080) below which damping rises
    singularity_damping: 0.05     # lambda^2 added at manipulability 0

    shaper: true              # bound each command's change by the arm's acceleration/jerk limits; a halt decelerates
    shaper_limit_scale: 1.0   # fraction of those limits (and of the velocity limits) the shaper allows
