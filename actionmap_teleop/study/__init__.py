"""The user-study protocol (METHOD.md §6) and its analysis.

Pure parts (no ROS): `protocol` (schedule from participant id + seed, balanced order),
`questionnaire` (NASA-TLX and Likert schema, validation, prompting, CSV), `layout`
(study folder and outcome CSV), `stats` (Kruskal–Wallis, Dunn, Wilson), `plots`,
`report` (the `analyze` command's work) and `synthetic` (a generated study folder).
ROS parts: `session` runs trials on the live graph; the recorder node is
`actionmap_teleop.nodes.study.StudyNode`.
"""
