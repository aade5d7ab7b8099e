"""Battery, pan-tilt head and buttons."""

from __future__ import annotations

import math

import pytest

from maps import b21
from tests.unit.world.driving import hold_command, settle
from world.battery import DRIVE_DRAIN, IDLE_DRAIN


def test_battery_drains_with_time_and_motion(make_world):
    idle = make_world("name: t\nrobot: {pose: [10.0, 10.6, 0]}\n")
    settle(idle, 100.0)
    assert idle.battery() == (pytest.approx(1.0 - 100 * IDLE_DRAIN), False)
    moving = make_world("name: t\nrobot: {pose: [10.0, 10.6, 0]}\n")
    hold_command(moving, 0.5, 0.0, 10.0)
    assert moving.battery()[0] == pytest.approx(1.0 - 10 * IDLE_DRAIN - moving.distance * DRIVE_DRAIN)
    hours_of_driving = 1.0 / (IDLE_DRAIN + 0.5 * DRIVE_DRAIN) / 3600
    assert 1.5 < hours_of_driving < 2.5


def test_battery_charges_at_the_parking_place(make_world):
    w = make_world("name: t\nrobot: {at: parking, battery: 0.2}\n")
    settle(w, 600.0)
    level, charging = w.battery()
    assert charging and 0.28 < level < 0.35  # about 1/90 per minute: 90 min from empty to full


def test_an_empty_battery_stops_the_motors(make_world):
    w = make_world("name: t\nrobot: {pose: [10.0, 10.6, 0], battery: 0.0}\n")
    w.set_base_command(0.5, 0.0)
    settle_steps = 40
    for _ in range(settle_steps):
        w.step(0.05)
    assert w.distance == 0.0


def test_pantilt_slews_within_limits(make_world):
    w = make_world()
    w.set_pantilt(math.radians(90), math.radians(-90))
    w.step(0.5)
    pan, tilt = w.pantilt()
    assert pan == pytest.approx(math.radians(45)) and tilt == pytest.approx(math.radians(-45))
    w.step(1.0)
    pan, tilt = w.pantilt()
    assert pan == pytest.approx(math.radians(90)) and tilt == pytest.approx(math.radians(-47))


def test_buttons_lights_and_presses(make_world):
    w = make_world()
    w.set_button_light("red", "blink")
    assert w.button_lights() == {"red": "blink", "yellow": "off", "green": "off", "blue": "off"}
    with pytest.raises(ValueError):
        w.set_button_light("purple", "on")
    with pytest.raises(ValueError):
        w.set_button_light("red", "flash")
    w.step(1.0)
    w.press_button("blue")
    assert w.button_events() == [(pytest.approx(1.0), "blue")] and w.button_events() == []
    assert set(b21.BUTTONS) == set(w.button_lights())
