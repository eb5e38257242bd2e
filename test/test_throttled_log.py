"""ThrottledLogger: one message per key and period, keys independent, the period per call."""

import time

import rclpy.logging

from actionmap_teleop.ros.throttled_log import ThrottledLogger


def test_a_key_logs_once_per_period_and_keys_are_independent():
    log = ThrottledLogger(rclpy.logging.get_logger("test_throttled_log"), period_s=0.2)
    assert log.due("joint-limit")
    assert not log.due("joint-limit")
    assert log.due("collision")  # another call site is not throttled by the first
    time.sleep(0.25)
    assert log.due("joint-limit")
    assert not log.due("joint-limit")


def test_a_call_may_ask_for_its_own_period():
    log = ThrottledLogger(rclpy.logging.get_logger("test_throttled_log"), period_s=10.0)
    assert log.due("halted", period_s=0.05)
    time.sleep(0.1)
    assert log.due("halted", period_s=0.05)
    assert not log.due("halted")  # the default 10 s has not passed

