"""The RWI B21's geometry and sensor layout: the robot description every party shares.

Like a URDF in ROS: the world emulates these sensors, the servers publish them, the
localization and door estimator model them. Angles are in the robot frame (0 = ahead,
counter-clockwise positive), in radians.
"""

import math

import numpy as np

RADIUS = 0.26  # m
MAX_SPEED = 0.95  # m/s
MAX_TURN_RATE = math.radians(90.0)  # rad/s
MAX_ACCEL = 0.6  # m/s^2
MAX_TURN_ACCEL = math.radians(120.0)  # rad/s^2

# Two 180-degree lasers (front and rear), merged into one 360-beam scan at 1 degree.
LASER_RANGE = 8.19
LASER_BEAMS = 360
LASER_ANGLE_MIN = -math.pi
LASER_INCREMENT = math.radians(1.0)
LASER_RATE = 10.0  # Hz (sim)


def laser_angles() -> np.ndarray:
    return LASER_ANGLE_MIN + LASER_INCREMENT * np.arange(LASER_BEAMS)


# 24 sonars in a ring, 15 degrees apart, wide cones.
SONAR_COUNT = 24
SONAR_RANGE = 6.5
SONAR_CONE = math.radians(15.0)
SONAR_RATE = 4.0  # Hz (sim)


def sonar_angles() -> np.ndarray:
    return np.radians(15.0) * np.arange(SONAR_COUNT)


BUMPER_SEGMENTS = 8  # tactile ring, 45 degrees per segment, segment 0 centred ahead
CAMERA_HEIGHT = 1.25  # m above the floor
CAMERA_FOV = math.radians(60.0)  # horizontal field of view
BUTTONS = ("red", "yellow", "green", "blue")
