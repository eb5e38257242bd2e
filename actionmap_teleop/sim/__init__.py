"""The MuJoCo sim of any profiled arm (default the Panda): the scene model (scene.py), the
kinematic sim (panda_sim.py, ArmSim; its model and part lookup sim_model.py, its collision rules
contacts.py, its fingers and grasp gripper.py, its step's result step_result.py), sim_robot's
decisions without ROS (robot_core.py), the task's reachability check (task_reach.py)."""
