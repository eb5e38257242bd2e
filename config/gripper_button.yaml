# Parameters of the `gripper_button` node (descriptions and ranges: actionmap_teleop/nodes/gripper_button.py).
gripper_button:
  ros__parameters:
    robot: panda              # = sim_robot's robot: whose finger joints tell open from closed
    joy_topic: joy
    gripper_topic: gripper/command
    joint_state_topic: joint_states  # finger positions: a press closes an open gripper, else opens it
    button: 0                 # the trigger (mode_switch leaves it free; Xbox pads: A)
    joint_state_timeout: 0.5  # s; an older joint state falls back to toggling the last command
