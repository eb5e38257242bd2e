# Demonstration recorder (actionmap_teleop.nodes.record_demo): one rosbag2 bag per demo,
# output_dir/demo_000, demo_001, ...; load them with actionmap_teleop.data.joint_bags.
record_demo:
  ros__parameters:
    output_dir: ~/actionmap_demos   # '~' expanded; created if missing; numbering continues
    joint_state_topic: joint_states
    robot: panda              # the arm's profile (config/robots/): ur5, ur10, xarm7, ...
    joint_names: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
                  panda_joint6, panda_joint7]   # ARM_JOINTS: a message must carry them, finite;
                                                # left so on another robot: its arm joints
    best_effort: false        # true: also matches sensor-data (best-effort) publishers
    joy_topic: ""             # e.g. joy; empty: no record button
    record_button: -1         # Joy button index toggling start/stop; -1: none
    auto_segment: false       # start on motion, stop after idle_timeout at rest
    start_speed: 0.05         # rad/s: a joint faster than this counts as motion
    idle_timeout: 2.0         # s at rest that end an auto-started demo
