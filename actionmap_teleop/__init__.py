"""Drive a 7-DOF arm with a 2-axis joystick through a learned action map."""

__version__ = "0.1.0"
