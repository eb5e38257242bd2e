# The simulated user-study scene (read by actionmap_teleop/sim/scene.py; a plain YAML
# file, not a ROS params file). `sim_robot` loads it through its `scene_file` parameter.
#
# Frames: world = the robot base frame = panda_link0, which stands on the table top,
# so the table top is z = 0 and every x, y below is in the base frame (metres).
# Sizes are full extents (not MuJoCo's half-sizes). An object stands on the table
# unless `stands_on:` names the object it stands on; its z follows from the heights.
# Objects are static except a `graspable: true` one (a cylinder: the cup), which is a
# free body the gripper can pick up, carry, tilt and drop (actionmap_teleop/sim/cup.py);
# the fingers may touch it without the arm's step being refused (see PandaSim). Its
# `wall` is the wall and floor thickness; `contents` is what it holds: `count` small
# spheres of `radius` standing for a fill level `fill` (of the inner depth) that pours
# out like a liquid when the cup tilts, and lands wherever it falls.
table:
  size: [1.2, 1.6, 0.04]      # x, y, thickness
  center_xy: [0.3, 0.0]       # the base stands 0.3 m from the table's back edge
  height: 0.75                # table top above the floor (the floor is for looks only)
  rgba: [0.55, 0.4, 0.28, 1.0]
objects:
  - name: blue_box
    shape: box
    size: [0.1, 0.1, 0.1]
    xy: [0.5, -0.25]
    rgba: [0.15, 0.3, 0.85, 1.0]
  - name: cup
    shape: cylinder
    size: [0.07, 0.07, 0.1]   # diameter, diameter, height
    xy: [0.5, -0.25]
    stands_on: blue_box
    graspable: true
    wall: 0.004
    contents: {count: 20, fill: 0.6, radius: 0.006, rgba: [0.45, 0.25, 0.1, 1.0]}
    rgba: [0.95, 0.95, 0.9, 1.0]
  - name: red_container
    shape: container          # open top: a floor and four walls of thickness `wall`
    size: [0.2, 0.2, 0.1]
    wall: 0.01
    xy: [0.5, 0.3]
    rgba: [0.85, 0.15, 0.15, 1.0]
  - name: green_bin
    shape: container
    size: [0.2, 0.16, 0.14]
    wall: 0.01
    xy: [0.15, 0.5]
    rgba: [0.2, 0.7, 0.25, 1.0]
