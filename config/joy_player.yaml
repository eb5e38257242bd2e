# Joy bag player (actionmap_teleop.nodes.joy_player).
joy_player:
  ros__parameters:
    bag_path: ""              # empty: the bundled bags/demo_joy (scripts/record_demo_joy_bag.py)
    topic: joy               # read from the bag and published
    loop: false
    rate: 1.0                 # playback speed factor
    wait_for_subscribers: 1   # start once the consumer (joy_input / mode_switch) is connected
    frame_id: joy
    pace_topic: ""            # e.g. joint_states: advance playback pace_period s per sim tick; "" = node clock
    lockstep: false           # with pace_topic: message k answers the k-th tick (the sim in lockstep)
    pace_period: 0.01         # s per pace message: the sim's 1 / rate_hz (config/sim_robot.yaml)
