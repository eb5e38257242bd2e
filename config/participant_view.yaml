# The participant's window on a trial (actionmap_teleop.nodes.participant_view; `study --view`).
# 960x540 at most 15 frames/s: on a 2-core machine without a GPU (Mesa llvmpipe under Xvfb) the
# scene alone draws at ~18 frames/s at this size, ~13 at 1280x720; beside a study trial, at nice
# 10, it gets 3 to 8 (README, User study). With a GPU, 1280x720 at 25 is within reach.
participant_view:
  ros__parameters:
    joint_state_topic: joint_states
    cup_state_topic: cup_state
    mode_topic: mode_switch/mode # shown bottom left in a mode-switching trial (latched)
    view_topic: study/view       # the study's blind label and time left (JSON, latched)
    robot: panda                 # the arm drawn (the trial's; `study --robot`)
    width: 960
    height: 540
    fps: 15.0
    screen: 0                    # the display's monitor (GLFW's order); another X screen: --view-display
    fullscreen: false
    nice: 10                     # the view yields the CPU to the control loop
    idle_priority: true          # SCHED_IDLE: it draws only on CPU time the loop and the study leave
    report_s: 10.0               # frame rate reached, logged this often
