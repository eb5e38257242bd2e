"""Simulated joystick users for the cup task: the `sim_user` node and `study_sim` (no ROS in here
except trials.py).

- plan.py: `cup_task_plan(scene, home, PlanConfig)` -> [Target] (the scripted demos' grip-point
  via-points with tolerances, gripper presses at the grasp and release, the pour held until the
  cup is empty); `PlanTracker` (progress: reached / close enough / timed out, settle before a
  gripper press, grasp retry, re-grasp after a drop, restart after a robot reset).
- policies.py: `GreedyMapPolicy(ActionMap, GreedyConfig)` (METHOD §6: K sampled actions through
  the map, the best look-ahead wins) and `ModeSwitchingPolicy(ModeConfig)` (the mode whose two
  DOFs hold most of the 6-D error, with hysteresis; the stick along its axes).
- stick.py: `StickModel(JoyMapping)` inverts the Joy mapping (joy_input's or mode_switch's dead
  zone, scale, invert) so the interface receives the chosen value; stick noise on the raw axes.
- user.py: `SimUser(tracker, policy, stick, UserConfig)`: delayed observations in, Joy out.
- trials.py: `run_trial(TrialSpec, bag)` one real-time trial through the full live graph.
- results.py: results.csv rows, the Markdown table and the bar chart with Wilson intervals.
"""
