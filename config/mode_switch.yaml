# Mode-switching baseline (actionmap_teleop.nodes.mode_switch), default mapping: the
# Logitech Extreme 3D Pro of the user study (same values as mode_switch_extreme3d.yaml).
# joy_linux reports the Logitech Extreme 3D Pro as: axes 0 = stick left/right (left +1),
# 1 = stick forward/back (forward +1), 2 = twist, 3 = throttle slider, 4/5 = hat;
# buttons 0 = trigger, 1 = thumb, 2-5 = top buttons labelled 3-6, 6-11 = base buttons 7-12.
# Index -1 disables an axis or button (teleop_twist_joy's convention). The trigger is left
# free (a deadman with enable_button: 0, or the gripper in other nodes).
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

    axis_horizontal: 0        # stick left/right
    axis_vertical: 1          # stick forward/back
    enable_button: -1         # deadman; -1: none
    next_mode_button: 1       # thumb button
    previous_mode_button: 2   # top button labelled 3
    reset_button: 6           # base button labelled 7: out of the way of the fingers

    deadzone: 0.1
    scale_linear: 0.1         # m/s at full deflection
    scale_angular: 0.5        # rad/s at full deflection

    initial_mode: xy
    rate_hz: 100.0
    lockstep: false           # true: one command per Joy, no timer (with sim_robot lockstep)
    realtime_priority: 0      # SCHED_FIFO priority (1-99) of the process; 0 = normal scheduling
    input_timeout: 0.2        # s without Joy (joy's autorepeat_rate must be above 1/this)
    joint_state_timeout: 0.2  # s without /joint_states
    zero_repeats: 3           # zeros sent on each transition to halted (one per period), then nothing
    joint_limit_margin: 0.1   # rad: within this of a position limit the whole command slows

    # Closed loop (actionmap_teleop.cartesian.hold): while the stick is deflected, the DOFs it
    # does not drive are pulled back to where they were when the motion started; near a
    # singularity (the stretched-out arm at the workspace edge included) motion towards it
    # slows from the lower condition number of the Jacobian and stops at the hard one
    # (moveit_servo's lower_singularity_threshold / hard_stop_singularity_threshold).
    hold_gain: 10.0                        # 1/s; 0: open loop (the hand may drift)
    lower_singularity_threshold: 17.0      # condition number (READY_POSE: 8.0)
    hard_stop_singularity_threshold: 30.0  # condition number

    damping: 0.0001               # lambda^2 of the damped least squares
    singularity_threshold: 0.02   # manipulability (READY_POSE: 0.080) below which damping rises
    singularity_damping: 0.05     # lambda^2 added at manipulability 0

    shaper: true              # bound each command's change by the arm's acceleration/jerk limits; a halt decelerates
    shaper_limit_scale: 1.0   # fraction of those limits (and of the velocity limits) the shaper allows
