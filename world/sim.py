"""`World`: the emulated B21 in the A-wing (or the museum) — one object the world process steps and queries.

It composes the parts (physics, base and odometry, sensors, doors, people, museum visitors,
items, battery, pan-tilt, buttons, scenario events) and owns sim time `t`. Nothing here knows the bus: the
process wrapper calls `step` at its rate, reads sensors at theirs, forwards commands, and
routes what `drain_external_events` / `drain_world_events` hand back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from maps import b21
from maps.raycast import Segments
from maps.satd import SatdMap
from world.base import Odometry, SynchroBase
from world.battery import Battery
from world.devices import Buttons, PanTilt
from world.doors import Doors, parse_door_state
from world.events import EventRunner
from world.geometry import PERSON_RADIUS, VISITOR_RADIUS, distance_to_furniture, obstacle_at
from world.items import ROBOT, Items
from world.people import PendingAct, People
from world.physics import LEAF_THICKNESS, Physics
from world.scenario import (
    BatteryAction,
    DoorAction,
    Event,
    KidnapAction,
    MoveItemAction,
    Scenario,
    parse_scenario,
)
from world.sensors import Laser, Sonar, circle_segments, leaf_segments, square_segments
from world.visitors import Visitors

SUBSTEP = 0.01  # s: 9.5 mm per substep at full speed, far below the 0.05 m leaf + 0.26 m radius
REACH = 1.5  # m: a person hands over an item only while the robot is this close to the furniture
LEG_HALF, LEG_OFFSET = 0.05, 0.1  # a person's legs at laser height
TORSO_HALF = 0.8 * PERSON_RADIUS  # a person's torso at sonar height


def _deg(a: float) -> float:
    return round(math.degrees(a), 3)


@dataclass(frozen=True)
class CameraScene:
    """A snapshot of what the camera sees at sim time `t` (views of `world.camera`, which is
    imported only when a camera is used)."""

    t: float
    view: Any  # camera.CameraView
    doors: dict[str, float]  # a copy: door -> opening angle (rad)
    items: tuple[Any, ...]  # camera.ItemView
    people: tuple[Any, ...]  # camera.PersonView


class World:
    """The simulated robot and office. Units: m, s, rad (truth() reports degrees, for people)."""

    def __init__(self, satd: SatdMap, scenario: Scenario | None = None, seed: int | None = None) -> None:
        self.satd = satd
        self.scenario = (
            scenario
            if scenario is not None
            else parse_scenario(f"name: default\nmap: {satd.name}\n", "<default>", satd)
        )
        self.seed = self.scenario.seed if seed is None else seed
        odo_rng, laser_rng, sonar_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(self.seed).spawn(3)
        )
        self.t = 0.0
        pose = self.scenario.robot.pose
        self.base = SynchroBase()
        self.doors = Doors(satd, self.scenario.doors)
        self.physics = Physics(satd, pose, self.doors.angle)
        self.odom = Odometry(pose, odo_rng)
        self.laser = Laser(satd, laser_rng)
        self.sonar = Sonar(satd, sonar_rng)
        self.people = People(satd, self.scenario.people)
        self.items_state = Items(satd, self.scenario.items)
        dock = next((p.pose[:2] for p in satd.places.values() if p.role == "charger"), None)
        self.battery_state = Battery(self.scenario.robot.battery, dock)
        self.pan_tilt = PanTilt()
        self.button_panel = Buttons()
        self.events = EventRunner(satd, self.scenario.events)
        self.collisions: list[dict[str, Any]] = []
        self.heard: list[dict[str, Any]] = []
        self.distance = 0.0
        self.velocity = (0.0, 0.0)
        self._world_events: list[dict[str, Any]] = []
        self._external: list[Event] = []
        self._door_started: dict[str, tuple[float, float]] = {}
        self._present: dict[str, tuple[float, float]] = {}
        self._dyn_key: tuple | None = None
        self._dyn_laser = self._dyn_sonar = Segments.empty()
        self._dyn_diffuse = np.zeros(0, dtype=bool)
        self._camera: Any = None
        self.visitors: Visitors | None = None
        if self.scenario.visitors is not None:  # museum visitors: only the world knows of them
            self.visitors = Visitors(satd, self.scenario.visitors, seed=self.seed)
            self.visitors.populate(self.t, self._clock_seconds())
            self._step_visitors()
        self._update_presence()
        self._fire_events()

    def __getstate__(self) -> dict[str, Any]:
        """What a checkpoint keeps (world/checkpoint.py): everything but the camera renderer,
        which is made again on the next grab."""
        return {**self.__dict__, "_camera": None}

    # ================================================================ time
    def step(self, dt: float) -> None:
        """Advance sim time by `dt` s in physics substeps of at most SUBSTEP."""
        if not (math.isfinite(dt) and dt >= 0):
            raise ValueError(f"dt must be a finite non-negative number, got {dt!r}")
        if dt == 0:
            return
        n = max(1, math.ceil(dt / SUBSTEP - 1e-9))
        h = dt / n
        for _ in range(n):
            self._substep(h)
        self.pan_tilt.update(dt)
        self._update_presence()

    def _substep(self, h: float) -> None:
        ph = self.physics
        v, w = self.base.advance(h, ph.forward_speed(), self.battery_state.powered)
        self.doors.blocked = ph.touching_doors()
        rates = self.doors.rates(h, ph.pose()[:2])
        x0, y0 = ph.robot.position
        th0 = ph.robot.angle
        for name in rates:
            self._door_started.setdefault(name, (self.t, self.doors.angle[name]))
        contacts = ph.step(h, v, w, rates)
        for name in self.doors.advance(rates, h):
            self._door_arrived(name)
        for name in rates:
            ph.snap_door(name, self.doors.angle[name])
        if contacts:
            self.base.halt()
            for c in contacts:
                rec = {"t": round(self.t + h, 3), "kind": c.kind, "object": c.name, "bumper": c.bumper}
                self.collisions.append(rec)
                self._world_events.append(
                    {
                        "t": rec["t"],
                        "kind": "collision",
                        "obstacle": c.kind,
                        "object": c.name,
                        "bumper": c.bumper,
                    }
                )
        x1, y1 = ph.robot.position
        dx, dy, dth = x1 - x0, y1 - y0, ph.robot.angle - th0
        ds = dx * math.cos(th0) + dy * math.sin(th0)  # wheels measure motion along the heading only
        moved = math.hypot(dx, dy)
        self.odom.update(ds, dth, h)
        self.distance += moved
        self.velocity = (math.copysign(moved, ds) / h, dth / h)
        self.battery_state.update(h, moved, x1, y1)
        self.t += h
        if self.visitors is not None:
            self._step_visitors()
        for act in self.people.due(self.t):
            self._carry_out(act)
        self._fire_events()

    def clock_of_day(self, t: float | None = None) -> str:
        """The time of day "HH:MM:SS" at sim time `t` (default: now), from the scenario clock."""
        return self.scenario.clock_of_day(self.t if t is None else t)

    def _clock_seconds(self) -> float:
        return self.scenario.clock_seconds + self.t

    # ================================================================ base
    def set_base_command(self, v: float, w: float) -> None:
        """Commanded translational (m/s) and rotational (rad/s) velocity; clamped to the B21's limits."""
        self.base.command(float(v), float(w))

    def truth_pose(self) -> tuple[float, float, float]:
        """Ground-truth (x, y, theta) of the robot centre; theta in (-pi, pi]."""
        return self.physics.pose()

    def odometry(self) -> tuple[float, float, float, float, float]:
        """(x, y, theta, v, w) dead-reckoned in the odom frame (= true start pose at t = 0)."""
        return self.odom.reading()

    def bumpers(self) -> list[bool]:
        """The 8 bumper segments (0 ahead, counter-clockwise), True while touching something."""
        return self.physics.bumpers()

    def battery(self) -> tuple[float, bool]:
        """(level 0..1, charging)."""
        return (self.battery_state.level, self.battery_state.charging)

    # ================================================================ sensors
    def _dynamic(self) -> tuple[Segments, Segments, np.ndarray]:
        key = (tuple(self.doors.angle.values()), tuple(self._present))
        if key != self._dyn_key:
            leaves = leaf_segments([self.doors.leaf(d) for d in self.doors.angle], LEAF_THICKNESS)
            legs = [(x + s * LEG_OFFSET, y) for x, y in self._present.values() for s in (-1.0, 1.0)]
            torsos = square_segments(list(self._present.values()), TORSO_HALF)
            self._dyn_laser = leaves + square_segments(legs, LEG_HALF)
            self._dyn_sonar = leaves + torsos
            self._dyn_diffuse = np.r_[np.zeros(len(leaves.label), bool), np.ones(len(torsos.label), bool)]
            self._dyn_key = key
        return self._dyn_laser, self._dyn_sonar, self._dyn_diffuse

    def _visitor_segments(self, pose: tuple[float, float, float]) -> Segments:
        """The visitors where they are now, as the sensor at `pose` sees them."""
        if self.visitors is None or not self.visitors.people:
            return Segments.empty()
        return circle_segments(self.visitors.positions_at(self.t), VISITOR_RADIUS, pose[:2])

    def laser_scan(self, noise: bool = True) -> np.ndarray:
        """float32 (360,) ranges (m) at b21.laser_angles(); LASER_RANGE where nothing is in range.

        `noise=False` gives the ideal scan of the same scene (for tests and sensor models).
        """
        pose = self.truth_pose()
        segs = self._dynamic()[0]
        if self.visitors is not None:
            segs = segs + self._visitor_segments(pose)
        return self.laser.scan(pose, segs, noise)

    def sonar_scan(self) -> np.ndarray:
        """float32 (24,) ranges (m from the centre) at b21.sonar_angles(); SONAR_RANGE for no echo."""
        pose = self.truth_pose()
        _, segs, diffuse = self._dynamic()
        if self.visitors is not None:  # people scatter sound back: never specular
            crowd = self._visitor_segments(pose)
            segs, diffuse = segs + crowd, np.r_[diffuse, np.ones(len(crowd.label), bool)]
        return self.sonar.scan(pose, segs, diffuse)

    # ================================================================ doors
    def set_door(self, room: str, state: str | float) -> None:
        """A person moves the door of `room` toward 'open' | 'close' | an angle in degrees."""
        self.doors.set_target(room, parse_door_state(state))

    def door_angles(self) -> dict[str, float]:
        """Door name -> current opening angle (rad): 0 closed, pi/2 open."""
        return dict(self.doors.angle)

    def _door_arrived(self, name: str) -> None:
        angle = self.doors.angle[name]
        started, start_angle = self._door_started.pop(name, (self.t, angle))
        self._world_events.append(
            {
                "t": round(self.t, 3),
                "kind": "door-moved",
                "door": name,
                "from": _deg(start_angle),
                "angle": _deg(angle),
                "state": self.satd.door_state(angle),
                "started": round(started, 3),
            }
        )

    # ================================================================ camera and pan-tilt
    def set_pantilt(self, pan: float, tilt: float) -> None:
        """Point the head (rad, pan left +, tilt up +); it slews there at a finite rate."""
        self.pan_tilt.point(float(pan), float(tilt))

    def pantilt(self) -> tuple[float, float]:
        return (self.pan_tilt.pan, self.pan_tilt.tilt)

    def grab_image(self, width: int = 320, height: int = 240, colour: bool = True) -> np.ndarray:
        """A camera image (H x W x 3 uint8, or H x W grey) from the robot's true pose and head."""
        return self.render_scene(self.camera_scene(), width, height, colour)

    def camera_scene(self) -> CameraScene:
        """What the camera sees now, as plain immutable data (cheap: no rendering).

        The world node takes it on its loop and renders on a worker thread, so a grab never
        holds back the sim clock and the render never reads state the next step changes.
        """
        from world import camera  # rendering is optional: a world without a camera still runs

        x, y, th = self.truth_pose()
        view = camera.CameraView(x, y, th, self.pan_tilt.pan, self.pan_tilt.tilt)
        items = tuple(
            camera.ItemView(i.id, i.kind, i.color, ix, iy, iz)
            for i, ix, iy, iz in self.items_state.positions()
        )
        people = tuple(camera.PersonView(name, px, py) for name, (px, py) in self._present.items())
        if self.visitors is not None:
            ids = [v.id for v in self.visitors.people]
            people += tuple(
                camera.PersonView(i, float(px), float(py))
                for i, (px, py) in zip(ids, self.visitors.positions_at(self.t))
            )
        return CameraScene(self.t, view, self.door_angles(), items, people)

    def render_scene(
        self, scene: CameraScene, width: int = 320, height: int = 240, colour: bool = True
    ) -> np.ndarray:
        """Render a `camera_scene`; `ValueError` for a size outside the camera's limits.

        Only one thread may render at a time (the renderer keeps per-size caches and a noise
        generator): the world node renders on its single camera worker.
        """
        from world import camera

        camera.check_size(width, height)
        if self._camera is None:
            self._camera = camera.CameraRenderer(self.satd, seed=self.seed)
        return self._camera.render(
            scene.view,
            dict(scene.doors),
            list(scene.items),
            list(scene.people),
            size=(height, width),
            colour=colour,
        )

    # ================================================================ buttons and speech
    def set_button_light(self, colour: str, mode: str) -> None:
        """Light of a button: colour in b21.BUTTONS, mode off | on | blink."""
        self.button_panel.set_light(colour, mode)

    def button_lights(self) -> dict[str, str]:
        return dict(self.button_panel.lights)

    def press_button(self, colour: str, by: str = "operator") -> None:
        """Someone presses a button now."""
        self.button_panel.press(self.t, colour)
        self._world_events.append({"t": round(self.t, 3), "kind": "button", "colour": colour, "by": by})

    def button_events(self) -> list[tuple[float, str]]:
        """Presses (t, colour) since the last call."""
        return self.button_panel.drain()

    def say(self, text: str, act: dict[str, Any] | None = None) -> list[str]:
        """The robot speaks; returns who heard it. A load/unload act schedules the nearest hearer's answer."""
        x, y, _ = self.truth_pose()
        hearers = self.people.hearers(self._clock_seconds(), x, y)
        for p in hearers:
            entry = {"t": round(self.t, 3), "person": p.name, "text": text, "act": act}
            self.heard.append(entry)
            self._world_events.append({"kind": "heard", **entry})
        if act:
            item = self.items_state.items.get(act.get("item")) if isinstance(act.get("item"), str) else None
            self.people.ask(self.t, hearers, act, item.at if item else None)
        return [p.name for p in hearers]

    def _carry_out(self, act: PendingAct) -> None:
        """A person answers a speech act — if still present, the robot still close, the item where
        expected."""
        person = self.people.people[act.person]
        item = self.items_state.items.get(act.item)
        x, y, _ = self.truth_pose()
        if item is None or not person.setup.present_at(self._clock_seconds()):
            return
        if distance_to_furniture(self.satd, act.furniture, x, y) > REACH:
            return
        expected, to = (act.furniture, ROBOT) if act.act == "load" else (ROBOT, act.furniture)
        if item.at != expected:
            return
        self._move_item(item.id, to, by=person.name)
        self.press_button(item.color, by=person.name)

    # ================================================================ items
    def items(self) -> dict[str, str]:
        """Item id -> furniture name or "robot" (ground truth)."""
        return self.items_state.locations()

    def _move_item(self, item_id: str, to: str, by: str) -> None:
        before = self.items_state.items[item_id].at
        if self.items_state.move(item_id, to):
            self._world_events.append(
                {
                    "t": round(self.t, 3),
                    "kind": "item-moved",
                    "item": item_id,
                    "from": before,
                    "to": to,
                    "by": by,
                }
            )

    # ================================================================ people
    def _update_presence(self) -> None:
        present = self.people.present(self._clock_seconds())
        if present != self._present:
            self._present = present
            self.physics.set_people(present)

    def present_people(self) -> dict[str, tuple[float, float]]:
        """Name -> position of everyone present now."""
        return dict(self._present)

    # ================================================================ museum visitors
    def _step_visitors(self) -> None:
        assert self.visitors is not None
        if not self.visitors.due(self.t):
            return
        x, y, th = self.truth_pose()
        if self.visitors.advance(self.t, self._clock_seconds(), (x, y, th, max(self.velocity[0], 0.0))):
            self.physics.set_visitors(self.visitors.bodies())

    def visitor_positions(self) -> dict[str, tuple[float, float]]:
        """Visitor id -> where the visitor is now (none without a `visitors:` section)."""
        if self.visitors is None:
            return {}
        ids = [v.id for v in self.visitors.people]
        return {i: (float(px), float(py)) for i, (px, py) in zip(ids, self.visitors.positions_at(self.t))}

    # ================================================================ scenario events
    def notify_event(self, kind: str) -> None:
        """Report an SRC trace event kind, for scenario events `when: {event: KIND}`."""
        self.events.notify(kind)

    def _fire_events(self) -> None:
        x, y, _ = self.truth_pose()
        for e in self.events.fire(self.t, x, y):
            if e.external:
                self._external.append(e)
            else:
                self._apply(e)

    def _apply(self, e: Event) -> None:
        a = e.action
        if isinstance(a, DoorAction):
            self.doors.set_target(a.door, a.angle)
        elif isinstance(a, KidnapAction):
            x, y, th = self.truth_pose()
            nx, ny = x + a.move[0], y + a.move[1]
            moved = obstacle_at(self.satd, nx, ny, b21.RADIUS) is None
            self.physics.teleport(nx if moved else x, ny if moved else y, th + a.rotate)
            self._world_events.append(
                {
                    "t": round(self.t, 3),
                    "kind": "kidnap",
                    "rotate": _deg(a.rotate),
                    "move": list(a.move) if moved else [0.0, 0.0],
                }
            )
        elif isinstance(a, MoveItemAction):
            self._move_item(a.item, a.to, by="scenario")
        elif isinstance(a, BatteryAction):
            self.battery_state.set_level(a.level)

    def drain_external_events(self) -> list[Event]:
        """Due mail / request / kill events, for the caller to route (the world does not act on them)."""
        out, self._external = self._external, []
        return out

    def drain_world_events(self) -> list[dict[str, Any]]:
        """Trace records since the last call: door-moved, item-moved, collision, button, heard, kidnap."""
        out, self._world_events = self._world_events, []
        return out

    # ================================================================ ground truth
    def truth(self) -> dict[str, Any]:
        """A JSON-ready snapshot of the true state (angles in degrees) for the recorder and reports."""
        x, y, th = self.truth_pose()
        ox, oy, oth, _, _ = self.odom.reading()
        level, charging = self.battery()
        return {
            "t": round(self.t, 3),
            "clock": self.clock_of_day(),
            "pose": [round(x, 4), round(y, 4), _deg(th)],
            "room": self.satd.room_of(x, y),
            "velocity": [round(self.velocity[0], 4), _deg(self.velocity[1])],
            "odometry": [round(ox, 4), round(oy, 4), _deg(oth)],
            "items": self.items(),
            "doors": {name: _deg(a) for name, a in self.doors.angle.items()},
            "battery": {"level": round(level, 5), "charging": charging},
            "collisions": len(self.collisions),
            "distance": round(self.distance, 3),
            "present": sorted(self._present),
            **({"visitors": self.visitors.truth(self.t)} if self.visitors is not None else {}),
        }
