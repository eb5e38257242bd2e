import os

# Keep test traffic on this machine, and each test in its own DDS domain (see ros_graph).
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
