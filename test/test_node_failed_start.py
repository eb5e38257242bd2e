"""A node whose constructor fails leaves nothing behind: the next node of that name still logs
to /rosout after the failed one is garbage collected (rcl keys rosout publishers by name)."""

from __future__ import annotations

import gc
import importlib
import inspect
import pkgutil

import pytest
from fault_support import RosoutLog
from rclpy.node import Node
from ros_graph import RosGraph

import actionmap_teleop.nodes
from actionmap_teleop.nodes.mapper import MapperNode
from actionmap_teleop.ros.node import PackageNode


def test_a_failed_mapper_collected_later_does_not_silence_the_next_one(tmp_path) -> None:
    failures: list[BaseException] = []
    with RosGraph() as first:
        with pytest.raises(FileNotFoundError) as failed:
            MapperNode(context=first.context, overrides={"model": str(tmp_path / "missing.pt")})
        failures.append(failed.value)  # its traceback keeps the half-built node alive
        del failed
    with RosGraph() as g:
        log = RosoutLog(g.node("log_probe"))
        mapper = g.add(MapperNode(context=g.context))
        assert g.spin_until(lambda: log.lines("mapper", containing="loaded"), 5.0)
        failures.clear()
        gc.collect()  # the failed mapper goes now, while this one runs
        mapper.get_logger().warning("still on /rosout")
        assert g.spin_until(lambda: log.lines("mapper", containing="still on /rosout"), 5.0), \
            "the mapper's lines stopped reaching /rosout once the failed mapper was collected"


def node_classes() -> list[type[Node]]:
    found = []
    for info in pkgutil.iter_modules(actionmap_teleop.nodes.__path__):
        module = importlib.import_module(f"actionmap_teleop.nodes.{info.name}")
        found += [c for _, c in inspect.getmembers(module, inspect.isclass)
                  if issubclass(c, Node) and c.__module__ == module.__name__]
    return found


def test_every_node_of_the_package_is_a_package_node() -> None:
    classes = node_classes()
    assert len(classes) >= 15, classes
    assert [c.__name__ for c in classes if not issubclass(c, PackageNode)] == []
