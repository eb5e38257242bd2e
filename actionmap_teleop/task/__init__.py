"""The user-study task's scoring, without ROS: scene snapshots in, sub-task events and a trial outcome out."""
