# Scripted Joy source (actionmap_teleop.nodes.joy_script).
# Axis 0 = stick left/right (left +1), axis 1 = stick up/down (up +1), as from joy_linux.
joy_script:
  ros__parameters:
    # Default: rest, up, rest, left, diagonal up-left, rest (segments [duration_s, axes, buttons]).
    script: "[[0.5, [0.0, 0.0], [0, 0, 0, 0]], [2.0, [0.0, 0.8], []], [0.5, [0.0, 0.0], []],
      [2.0, [0.8, 0.0], []], [2.0, [0.5, 0.5], []], [0.5, [0.0, 0.0], []]]"
    script_file: ""           # YAML/JSON file with the script; when set, used instead of script
    rate_hz: 50.0
    topic: joy
    loop: false
    wait_for_subscribers: 1
    frame_id: joy
