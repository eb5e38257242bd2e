import os

# Keep test traffic on this machine, and each test in its own DDS domain (see ros_graph).
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

# train.autotune's calibration cache: one per test session, never the user's
# (~/.cache/actionmap_teleop/autotune.json), so a loaded test run cannot leave its timings behind.
if "ACTIONMAP_TELEOP_AUTOTUNE_CACHE" not in os.environ:
    import tempfile

    os.environ["ACTIONMAP_TELEOP_AUTOTUNE_CACHE"] = os.path.join(tempfile.mkdtemp(prefix="autotune-"),
                                                                 "autotune.json")
