# Live joystick through the Linux joystick interface (actionmap_teleop.nodes.joystick).
# Same conventions and defaults as ROS's joy_linux: axes in [-1, 1], left/up = +1.
joystick:
  ros__parameters:
    dev: /dev/input/js0
    dev_name: ""              # e.g. "Logitech Extreme 3D"; when set, overrides dev
    deadzone: 0.05            # of the [-1, 1] range; the rest is rescaled to reach ±1
    autorepeat_rate: 20.0     # Hz; keeps the stream fresh for mapper/mode_switch timeouts (0.2 s)
    coalesce_interval: 0.001  # s; axis events this close together go out as one message
    topic: joy
    frame_id: joy
