"""The MuJoCo Panda: the scene model (scene.py) and the kinematic sim (panda_sim.py)."""
