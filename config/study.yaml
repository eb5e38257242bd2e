# The user-study session (actionmap_teleop.nodes.study; protocol: docs/METHOD.md §6).
# The protocol defaults below are also read by the `study` command before any node starts;
# its --seed/--maps/--training-trials/--testing-trials/--trial-seconds flags override them.
study:
  ros__parameters:
    maps: [scn, scl, ae]          # data-driven maps: balanced, randomised, shown as interface A/B/C
    baseline: mode_switching      # first block, not blinded; "" for none
    training_trials: 2
    training_s: 120.0             # 2 min
    testing_trials: 2
    testing_s: 180.0              # 3 min
    seed: 20260101                # the study's randomisation seed: keep it fixed for the whole study
    joy_topic: joy
    action_topic: action         # the map's 2-D input
    command_topic: forward_velocity_controller/commands
    gripper_topic: gripper/command
    cup_pose_topic: cup_pose
    joint_state_topic: joint_states
    hand_pose_topic: hand_pose
    mode_topic: mode_switch/mode
    cup_state_topic: cup_state   # recorded so `render` can show the cup and its contents
    robot_status_topic: sim_robot/status
    events_topic: task/events    # task monitor events (std_msgs/String, JSON)
    outcome_topic: task/outcome  # trial outcome (std_msgs/String, JSON)
    view_topic: study/view       # out: blind label and time left for the participant view (JSON, latched)
    end_trial_service: task/end_trial
    reset_trial_service: task_monitor/reset_trial
    robot_reset_service: reset   # the sim's reset, used when the monitor offers none
    service_timeout: 2.0          # s to wait for the task monitor's services to appear
    outcome_timeout: 3.0          # s to wait for the outcome after ending a trial
    dead_zone: 0.05               # |axis| <= this on every axis is no input (joy_input's deadzone)
    start_wait_s: 60.0            # after "go!", the clock starts when the stick moves; not by then: no_input
    silence_limit_s: 3.0          # no /joy for this long in a trial (a joystick repeats at 20 Hz): no_input
