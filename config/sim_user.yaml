# Parameters of the `sim_user` node (descriptions and ranges: actionmap_teleop/nodes/sim_user.py;
# the plan, the strategies and the stick model: actionmap_teleop/sim_user/).
sim_user:
  ros__parameters:
    robot: panda              # = sim_robot's robot (config/robots/): its joints, grip point, home and scene
    strategy: greedy_map      # greedy_map (through the learned map, METHOD §6) or mode_switching
    model: ""                 # the SAME file the mapper loads; empty = default_model from models/
    default_model: scn.pt
    verify_model: true        # load only trusted SHA-256s (a model file is code), as the mapper does
    model_manifest: ""        # empty = models/MANIFEST.json
    model_allow_list: ""
    speed_scale: 1.0          # = the mapper's speed_scale (config/mapper.yaml)
    zero_offset: true         # = the mapper's zero_offset
    joy_input_config: ""      # joy_input's params, inverted so the mapper receives the chosen action
    mode_switch_config: ""    # mode_switch's params: axes, dead zone, next/previous buttons, speeds
    scene_file: ""            # = sim_robot's scene_file (empty: the robot's scene, as sim_robot places it)
    home_pose: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]  # = sim_robot's home_pose; another robot: its profile's home

    lockstep: false           # true: one Joy per joint state, the user's clock in sim ticks
    tick_period: 0.01         # lockstep: s per tick, the sim's 1 / rate_hz (config/sim_robot.yaml)
    rate_hz: 50.0             # Joy rate (the joy driver's autorepeat is 20 Hz; the interfaces time out at 0.2 s)
    decision_hz: 25.0         # the user decides 25 times a second and holds the stick in between
    reaction_delay: 0.1       # s from seeing to acting (a queue of observations); the graph adds ~0.05 s
    compensate_delay: false   # greedy_map: move the seen state on by the actions given since (internal model)
    stick_noise: 0.03         # std on each raw axis (of full deflection); it goes through the dead zone
    action_norm: 1.0          # the largest action (greedy_map) / stick vector (mode_switching) norm
    samples: 48               # greedy_map: K actions a ~ N(0, I) per decision (half at the full norm)
    horizon: 0.6              # greedy_map: look-ahead ν (s), in `steps` Euler steps through the map,
    steps: 4                  #   each scored: the best of holding an action 0.15, 0.3, 0.45 or 0.6 s
    rotation_weight: 0.3      # m per rad: 0.1 rad of orientation error weighs like 3 cm
    mode_gain: 2.0            # mode_switching: full deflection at an error of speed / 2 (5 cm at 0.1 m/s)
    mode_hysteresis: 2.0      # mode_switching: switch when another mode holds twice the error share
    pour_angle_deg: 85.0      # the cup holds 27 % at 75 deg, 5 % at 85 deg (sim/cup.py)
    via_point_timeout: 15.0   # s at one target, then on as if reached
    time_limit: 90.0          # s; then the user lets go of the stick
    seed: 0
    gripper_button: 0         # = gripper_button's button
    press_s: 0.08             # a press: 80 ms down, 80 ms up
    joy_axes: 6               # the Logitech Extreme 3D Pro's layout (config/mode_switch.yaml)
    joy_buttons: 12
    joy_topic: joy
    joint_state_topic: joint_states
    cup_state_topic: cup_state
    mode_topic: mode_switch/mode
