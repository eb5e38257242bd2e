# Parameters of the `sim_robot` node (descriptions and ranges: actionmap_teleop/nodes/sim_robot.py).
# The scene itself (table, objects) is config/scene.yaml, a plain YAML file named by scene_file.
sim_robot:
  ros__parameters:
    robot: panda              # the arm: a bundled profile (config/robots/: panda, ur5, ur10, xarm7) or a profile YAML path
    rate_hz: 100.0            # integration step dt = 1 / rate_hz
    lockstep: false           # true: one step per command received, no timer (deterministic replays)
    status_rate_hz: 20.0      # ~/status heartbeat; a new code is published at once
    cup_state_rate_hz: 100.0  # /cup_state and /cup_pose at most this often (every tick at 100 Hz), and after resets
    realtime_priority: 0      # SCHED_FIFO priority (1-99) of the process; 0 = normal scheduling
    command_timeout: 0.2      # s without a valid command -> zero velocity
    arbitration_timeout: 0.5  # s: the first commander (by publisher GID) keeps the arm until silent this long; 0 = off
    home_pose: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]  # READY_POSE (rad); another robot: its profile's home
    finger_speed: 0.1         # m/s per finger: open (0.04 m) to closed (0.0) in 0.4 s
    scene_file: ""            # empty = the package's config/scene.yaml
    viewer: false             # MuJoCo passive viewer; needs a DISPLAY
    dynamics: false           # true: the arm follows commands through its velocity servos (URDF inertias, 1 kHz), with lag
    command_topic: forward_velocity_controller/commands
    joint_state_topic: joint_states
    hand_pose_topic: hand_pose
    gripper_topic: gripper/command
    reset_service: reset
    cup_object: cup           # the scene's cup whose task state is published ("" = none)
    cup_state_topic: cup_state  # std_msgs/String JSON (actionmap_teleop.task.snapshot), for task_monitor
    cup_pose_topic: cup_pose    # geometry_msgs/PoseStamped in panda_link0
    robot_description_topic: robot_description  # std_msgs/String URDF, latched (robot_state_publisher's)
    scene_markers_topic: scene_markers          # visualization_msgs/MarkerArray in panda_link0, latched
