"""Running a node as an executable: argument handling, clean shutdown, exit codes."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """Init rclpy, build the node, spin it until Ctrl-C; return the process exit code.

    A node that cannot start (bad model file, bad parameter) logs why and exits 1,
    so nothing is left commanding the robot.
    """
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except (ValueError, FileNotFoundError, KeyError) as err:
        name = node.get_name() if node is not None else "actionmap_teleop"
        rclpy.logging.get_logger(name).fatal(f"cannot start: {err}")
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
