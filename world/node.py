"""The world process: runs the pymunk emulation and talks to the hardware servers over the bus.

It owns simulated time: it paces `World.step` against the wall clock at `speed` (a ceiling),
publishes `rhino/clock`, the raw sensor streams on `rhino/hw/...` at their sim rates, ground
truth on `rhino/world/truth` (for the recorder, tests and reports only) and world events.
When the stepping cannot keep up, the achieved speed drops and is published; nothing is
skipped or faked.
"""

from __future__ import annotations

import logging
import math
import os
import time
from typing import Any

import numpy as np

from maps import b21
from maps.satd import SatdMap
from tcx import keys, topics
from tcx.clock import MAX_SPEED, tick_period
from tcx.config import run_dir
from tcx.messages import (
    Battery,
    Bumpers,
    ButtonPress,
    Clock,
    LaserScan,
    Odometry,
    PanTilt,
    Progress,
    SonarScan,
    Truth,
    WorldEvent,
    pack_floats,
)
from tcx.module import Module
from tcx.params import MAP, MODULE_NAME, Param
from world.checkpoint import CHECKPOINT, Checkpoint
from world.scenario import ScenarioError, load_scenario
from world.sim import World

log = logging.getLogger(__name__)

ODOMETRY_RATE = 20.0  # Hz sim
BUMPER_RATE = 10.0
BATTERY_RATE = 1.0
TRUTH_RATE = 5.0
CHECKPOINT_PERIOD = 1.0  # wall s between checkpoints (and one before each change the modules hear of)
GRAB_QUEUE = 2  # grabs waiting for the camera worker before "busy" (the camera server asks one at a time)


class _Every:
    """A sim-time schedule: `due(t)` is true once per period."""

    def __init__(self, rate: float) -> None:
        self.period, self.next = 1.0 / rate, 0.0

    def due(self, t: float) -> bool:
        if t + 1e-9 >= self.next:
            self.next = max(self.next + self.period, t)
            return True
        return False


class WorldNode(Module):
    """The emulated B21 and its building (the A-wing office, or the museum), paced against the wall clock."""

    NAME = "world"
    OWNS_CLOCK = True
    PARAMS = {
        # read at start, except critical, max_lag and silent_after
        "speed": Param(None, type=float, min=0.001, max=MAX_SPEED, doc="sim s per wall s (null: scenario's)"),
        "scenario": Param(None, type=str, doc="scenario file; null or empty: the bare office"),
        "seed": Param(0, min=0, nullable=True, doc="noise and sampled events; 0 or null: the scenario's"),
        "map": MAP,
        # a longer step lets the base pass through thin obstacles between two collision checks
        "physics_dt": Param(0.02, min=0.001, max=0.05, doc="sim s per physics step"),
        "tick": Param(0.01, min=0.001, max=0.1, doc="wall s between pacing ticks"),
        "critical": Param(
            ["localization", "colli", "door_estimator", "planner", "src_agent"],
            pattern=MODULE_NAME,
            doc="modules whose lag holds sim time",
        ),
        "max_lag": Param(0.3, min=0.01, max=10.0, doc="sim s a critical module may lag before time is held"),
        "silent_after": Param(2.0, min=0.1, max=60.0, doc="wall s: a silent module no longer holds time"),
    }

    def setup(self) -> None:
        self.satd = SatdMap.load(self.params["map"])
        scenario = None
        if self.params["scenario"]:
            try:
                scenario = load_scenario(self.params["scenario"], self.satd)
            except ScenarioError as exc:
                raise SystemExit(f"world: {exc}") from None
        speed = (
            self.params["speed"]
            if self.params["speed"] not in (None, "")
            else (scenario.speed if scenario else 10.0)
        )
        self.speed = float(speed)
        if not (0 < self.speed <= 1000):
            raise SystemExit(f"world: speed must be in (0, 1000], got {self.speed}")
        seed = int(self.params["seed"] or (scenario.seed if scenario else 0))
        self.world = World(self.satd, scenario, seed=seed)
        self.paused = True  # `rhino up` starts sim time once every module is alive
        self.achieved = self.speed
        self.external_log: list[dict[str, Any]] = []
        self._window: list[tuple[float, float]] = []
        self._last_wall = time.monotonic()
        self._last_clock = 0.0
        self._image_id = 0
        self._sched = {
            "laser": _Every(b21.LASER_RATE),
            "sonar": _Every(b21.SONAR_RATE),
            "odom": _Every(ODOMETRY_RATE),
            "bumpers": _Every(BUMPER_RATE),
            "battery": _Every(BATTERY_RATE),
            "truth": _Every(TRUTH_RATE),
        }
        self.held = 0.0  # wall seconds sim time was held back for a lagging module
        supervised = bool(os.environ.get("SUPERVISOR_ENABLED"))
        self.checkpoint = Checkpoint(run_dir() / CHECKPOINT) if supervised else None
        if self.checkpoint is not None and int(os.environ.get("RHINO_GENERATION") or 1) > 1:
            self._resume()
        self.bus.on(topics.HW_BASE_CMD, lambda m, _k: self.world.set_base_command(m.v, m.w))
        self.bus.on(topics.HW_PANTILT_CMD, lambda m, _k: self.world.set_pantilt(m.pan, m.tilt))
        self.bus.on(topics.HW_BUTTON_LIGHT, lambda m, _k: self.world.set_button_light(m.colour, m.mode))
        self.bus.on(topics.HW_SPEECH, lambda m, _k: self.world.say(m.text, m.act))
        # scenario triggers `when: {event: KIND}` follow the SRC's trace (the world reads it; never the
        # reverse)
        self.bus.on(topics.SRC_TRACE, lambda m, _k: self.world.notify_event(m.kind))
        # on a worker: a render (0.1-0.5 s for a size not rendered lately) must not hold back sim time
        self.bus.serve(keys.HW_CAMERA_GRAB, self._grab, worker="camera", queue=GRAB_QUEUE)
        self.bus.serve(keys.srv("world", "door"), self._door)
        self.bus.serve(keys.srv("world", "pause"), self._pause)
        self.bus.serve(keys.srv("world", "info"), lambda _a: self._info_service())
        self.bus.serve(keys.srv("world", "external_events"), lambda _a: self.external_log)
        self.progress: dict[
            str, tuple[float, float]
        ] = {}  # alive critical module -> (sim time it has processed, wall time it said so)
        self.bus.on(topics.PROGRESS, self._on_progress)
        self._laser = {side: topics.HW_LASER.of(side) for side in ("front", "rear")}
        self.bus.watch_alive(self._on_alive)
        # pacing: as often as `tick`, but no more often than a physics step falls due (×1: 50 Hz)
        self._pace = max(float(self.params["tick"]), min(self.params["physics_dt"] / self.speed, 0.05))
        self._clock_period = tick_period(self.speed)
        self.loop.call_every(self._pace, self._tick, first=0.0)
        if self.checkpoint is not None:
            self.loop.call_every(CHECKPOINT_PERIOD, self._save)

    # ------------------------------------------------------------------ checkpoint
    def _state(self) -> dict[str, Any]:
        return {
            "world": self.world,
            "external_log": self.external_log,
            "image_id": self._image_id,
            "sched": self._sched,
            "held": self.held,
        }

    def _save(self) -> None:
        if self.checkpoint is not None:
            self.checkpoint.save(self._state())

    def _resume(self) -> None:
        """Started again by the keeper: the robot and the office as they were when the last world stopped."""
        assert self.checkpoint is not None
        state = self.checkpoint.load()
        if state is None:
            log.warning("no world checkpoint to resume from: the world starts from its scenario")
            return
        self.world, self.external_log = state["world"], state["external_log"]
        self._image_id, self._sched, self.held = state["image_id"], state["sched"], state["held"]
        log.info("resumed the world at t=%.2f from its checkpoint", self.world.t)

    def teardown(self) -> None:
        self._save()  # a world stopped by a dying supervisord is resumed by the next generation

    # ------------------------------------------------------------------ backpressure
    def _on_progress(self, msg: Progress, _key: str) -> None:
        if msg.name in self.params["critical"]:
            self.progress[msg.name] = (msg.t, time.monotonic())

    def _on_alive(self, name: str, up: bool) -> None:
        if not up:
            self.progress.pop(name, None)  # a dead module does not hold the world; HLI restarts it

    def lagging(self) -> list[str]:
        """Critical modules that have fallen more than `max_lag` sim seconds behind and still report.

        One silent for `silent_after` wall s does not hold time: it is starved of input (its
        sensor server died and waits for sensor data that only flowing time brings) or hung
        (the HLI's job); holding the world for it would deadlock the system.
        """
        now = time.monotonic()
        return [
            n
            for n, (t, said) in self.progress.items()
            if self.world.t - t > self.params["max_lag"] and now - said < self.params["silent_after"]
        ]

    # ------------------------------------------------------------------ pacing
    def _tick(self) -> None:
        now = time.monotonic()
        wall_dt = min(now - self._last_wall, 0.1)
        self._last_wall = now
        held = bool(self.lagging())
        if held:
            self.held += wall_dt
        elif not self.paused:
            budget_end = now + 0.8 * self._pace + 0.02
            target = self.world.t + wall_dt * self.speed
            dt = self.params["physics_dt"]
            while self.world.t + dt / 2 < target and time.monotonic() < budget_end:
                self.world.step(dt)
                self._publish_sensors()
            self._publish_events()
        self._window.append((now, self.world.t))
        while len(self._window) > 2 and now - self._window[0][0] > 1.0:
            self._window.pop(0)
        (w0, s0), (w1, s1) = self._window[0], self._window[-1]
        if w1 - w0 > 0.2:
            self.achieved = (s1 - s0) / (w1 - w0)
        if now - self._last_clock >= self._clock_period - self._pace / 2:
            self._last_clock = now
            stopped = self.paused or held  # time stands still for everybody while it is held
            self.bus.send(topics.CLOCK, Clock(self.world.t, self.speed, self.achieved, time.time(), stopped))
            self.clock.update(self.world.t, max(self.achieved, 1e-3), self.speed, stopped)

    # ------------------------------------------------------------------ sensors
    def _publish_sensors(self) -> None:
        w, t, s = self.world, self.world.t, self._sched
        if s["odom"].due(t):
            x, y, th, v, om = w.odometry()
            self.bus.send(topics.HW_ODOMETRY, Odometry(t, x, y, th, v, om))
        if s["laser"].due(t):
            x, y, th, _v, _w = w.odometry()
            ranges = w.laser_scan()
            front, rear = ranges[90:270], np.concatenate([ranges[270:], ranges[:90]])
            for side, half, a0 in (("front", front, -math.pi / 2), ("rear", rear, math.pi / 2)):
                self.bus.send(
                    self._laser[side],
                    LaserScan(t, a0, b21.LASER_INCREMENT, b21.LASER_RANGE, pack_floats(half), [x, y, th]),
                )
        if s["sonar"].due(t):
            x, y, th, _v, _w = w.odometry()
            self.bus.send(
                topics.HW_SONAR,
                SonarScan(
                    t, 0.0, math.radians(15.0), b21.SONAR_RANGE, pack_floats(w.sonar_scan()), [x, y, th]
                ),
            )
        if s["bumpers"].due(t):
            self.bus.send(topics.HW_BUMPERS, Bumpers(t, list(w.bumpers())))
        if s["battery"].due(t):
            level, charging = w.battery()
            self.bus.send(topics.HW_BATTERY, Battery(t, level, charging))
            pan, tilt = w.pantilt()
            self.bus.send(topics.HW_PANTILT_STATE, PanTilt(pan, tilt))
        if s["truth"].due(t):
            self.bus.send(topics.WORLD_TRUTH, Truth(t, w.truth()))

    def _publish_events(self) -> None:
        presses = list(self.world.button_events())
        changes = list(self.world.drain_world_events())
        external = list(self.world.drain_external_events())
        if presses or changes or external:
            self._save()  # what the modules are about to hear of is in the checkpoint first
        for t, colour in presses:
            self.bus.send(topics.HW_BUTTON_PRESS, ButtonPress(t, colour))
        for ev in changes:
            self.bus.send(
                topics.WORLD_EVENTS,
                WorldEvent(float(ev.get("t", self.world.t)), str(ev.get("kind", "?")), ev),
            )
        for ev in external:
            entry = ev.as_dict()
            self.external_log.append({"t": self.world.t, **entry})
            self.bus.send(topics.WORLD_EVENTS, WorldEvent(self.world.t, f"scenario-{ev.kind}", entry))

    # ------------------------------------------------------------------ services
    def _grab(self, args: dict[str, Any]) -> dict[str, Any]:
        """Runs on the camera worker: the scene is taken on the loop, the render happens here."""
        from world.camera import check_size  # rendering is optional: a world without a camera runs

        width, height = check_size(args.get("width", 320), args.get("height", 240))
        colour = args.get("colour", True)
        if not isinstance(colour, bool):
            raise ValueError(f"colour must be true or false, not {colour!r:.20}")

        def take() -> tuple[Any, float, float, int]:
            self._image_id += 1
            return (self.world.camera_scene(), *self.world.pantilt(), self._image_id)

        scene, pan, tilt, hw_id = self.bus.on_loop(take)
        img = self.world.render_scene(scene, width, height, colour)
        return {
            "t": scene.t,
            "width": width,
            "height": height,
            "channels": 3 if colour else 1,
            "data": img.tobytes(),
            "pan": pan,
            "tilt": tilt,
            "hw_id": hw_id,
        }

    def _door(self, args: dict[str, Any]) -> dict[str, Any]:
        room, state = str(args["room"]), args["state"]
        if room not in self.satd.doors:
            raise ValueError(f"no door {room!r}; doors: {', '.join(sorted(self.satd.doors))}")
        if state not in ("open", "close", "closed") and not isinstance(state, (int, float)):
            raise ValueError("state must be open, close or an angle in degrees")
        self.world.set_door(room, "close" if state == "closed" else state)
        return {"room": room, "state": state}

    def _pause(self, args: dict[str, Any]) -> dict[str, Any]:
        self.paused = bool(args.get("paused", True))
        return {"paused": self.paused}

    def _info_service(self) -> dict[str, Any]:
        return {
            "t": self.world.t,
            "speed": self.speed,
            "achieved": self.achieved,
            "paused": self.paused,
            "held_for": self.lagging(),
            "held_seconds": self.held,
            "clock_of_day": self.world.clock_of_day(self.world.t),
        }

    def info(self) -> dict[str, Any]:
        return {
            "t": round(self.world.t, 3),
            "speed": self.speed,
            "achieved": round(self.achieved, 2),
            "held_for": self.lagging(),
            "held_seconds": round(self.held, 2),
        }
