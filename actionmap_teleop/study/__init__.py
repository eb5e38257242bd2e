"""The user-study protocol (docs/METHOD.md §6) and its analysis.

Pure parts (no ROS): `protocol` (schedule from participant id + seed, balanced order),
`questionnaire` (NASA-TLX and Likert schema, validation, prompting, CSV), `layout`
(study folder and outcome CSV), `stats` (Kruskal–Wallis, Dunn, Wilson), `plots`,
`report` (the `analyze` command's work), `synthetic` (a generated study folder),
`sim_results` (study_sim's results.csv, table and chart) and `trial_log` (what the recorder
node keeps of a trial).
ROS parts: `session` runs a participant's trials and `simulated` a simulated user's, both
on the live graph of actionmap_teleop.graph; the recorder node is
`actionmap_teleop.nodes.study.StudyNode`, the ROS shell over `trial_log.TrialLog`.
"""
