"""Command-line tools that are not ROS nodes: each a thin `main` over library code.

`teleop` and `study_sim` run the live graph (actionmap_teleop.graph); `train`, `evaluate`,
`analyze` and `study` drive training, the experiments and the user study.
"""
