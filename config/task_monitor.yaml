# Parameters of the `task_monitor` node (descriptions and ranges: actionmap_teleop/nodes/task_monitor.py;
# the scoring rules: actionmap_teleop/task/monitor.py).
task_monitor:
  ros__parameters:
    snapshot_topic: cup_state        # sim_robot's cup_state_topic (std_msgs/String, JSON)
    mode_topic: mode_switch/mode     # std_msgs/String, latched; label changes are mode switches
    events_topic: task/events        # std_msgs/String, one JSON object per event
    outcome_topic: task/outcome      # std_msgs/String, JSON, latched; one per finished trial
    end_trial_service: task/end_trial
    reset_trial_service: ~/reset_trial  # = /task_monitor/reset_trial
    robot_reset_service: reset       # called by reset_trial; "" = reset_trial leaves the robot alone
    start_on_launch: true             # trial 1 starts when the node starts
    first_trial: 1                    # the first trial's number (the study passes its own)
    pour_target: red_container
    bin: green_bin
    lift_height: 0.02                 # m: held cup's lowest point above the surface under it -> picked
    pour_fraction: 0.75               # of the contents landed in pour_target -> poured
    end_when_binned: true             # the trial ends when the cup stands in the bin
    max_duration: 0.0                 # s; 0 = no limit (end with /task/end_trial)
    start_grace: 1.0                  # s: when the set-up reset is not known exactly (no cup state yet),
                                      # resets this soon after a trial starts are set-up, not counted
    snapshot_timeout: 1.0             # s without a cup state during a trial -> a warning
