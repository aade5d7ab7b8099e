"""The world: a pymunk emulation of Rhino (an RWI B21) and its building (the A-wing office, the
museum), free of any bus.

`world.node` (the process) wraps this core; tests and benchmarks use it directly.
Units: metres, seconds, radians (robot frame angles as in `maps.b21`); `truth()` and the trace
events report degrees, like scenario files and run results.

Scenario files (shared/SCENARIOS.md) — `world.scenario`::

    load_scenario(path, satd=None) -> Scenario          # map loaded from the file's `map:` unless given
    parse_scenario(text, source="<scenario>", satd=None) -> Scenario
    ScenarioError(ValueError): .source .line .key .problem; str() = "file:LINE: key.path: problem"
    Scenario: name map speed clock clock_seconds seed description robot doors people items events end
              visitors; clock_of_day(t) -> "HH:MM:SS"; sim_time(clock_seconds) -> s
    VisitorSetup: schedule ((clock s, count), ...) attracted seed_offset entrance entrance_pose;
              count_at(clock_seconds) -> int
    Event: index line trigger action; .kind ("door", "kidnap", "move_item", "battery", "mail",
           "request", "kill"); .external (mail/request/kill); .as_dict()
    triggers AtTime(t) | RobotIn(room) | RobotNear(name, x, y, radius) | OnEvent(kind)
    actions  DoorAction(door, angle) KidnapAction(rotate, move) MoveItemAction(item, to)
             BatteryAction(level) MailAction(sender, body, subject, to)
             RequestAction(item, to, sender, before, deadline) KillAction(module)

The simulation — `world.sim.World(satd, scenario=None, seed=None)` (seed None: the scenario's)::

    t                                   sim time, s
    step(dt)                            advance physics (substeps <= 10 ms), doors, people, battery, events
    set_base_command(v, w)              m/s, rad/s; clamped; accel-limited; a new bumper contact drops v
    truth_pose() -> (x, y, theta)
    odometry() -> (x, y, theta, v, w)   drifting dead reckoning, odom frame = true start pose
    laser_scan(noise=True) -> f32 (360,) at b21.laser_angles(), from the robot centre
    sonar_scan() -> float32 (24,)       at b21.sonar_angles(), from the robot centre
    bumpers() -> list[bool] (8)         segment 0 ahead, counter-clockwise
    collisions: list[dict]              {t, kind: wall|door|furniture|person, object, bumper}
    battery() -> (level, charging)
    set_door(room, "open"|"close"|deg); door_angles() -> {door: rad}
    set_pantilt(pan, tilt); pantilt() -> (pan, tilt)        rad, slewing
    grab_image(width=320, height=240, colour=True) -> uint8 image (world.camera.CameraRenderer)
    set_button_light(colour, "off"|"on"|"blink"); button_lights(); press_button(colour)
    button_events() -> [(t, colour)]    drained
    say(text, act=None) -> [hearer names]   act {"act": "load", "item": ID} |
                                        {"act": "unload", "item": ID, "to": FURNITURE}
    heard: list[dict]                   {t, person, text, act}
    items() -> {id: furniture | "robot"}; present_people() -> {name: (x, y)}
    visitors: world.visitors.Visitors | None    museum visitors (a scenario's `visitors:`)
    visitor_positions() -> {id: (x, y)}
    notify_event(kind)                  for scenario events `when: {event: KIND}`
    drain_external_events() -> [Event]  mail / request / kill events that fell due
    drain_world_events() -> [dict]      door-moved, item-moved, collision, button, heard, kidnap
    truth() -> dict                     JSON-ready ground truth snapshot (with `visitors`: id,
                                        pose, state, attracted, when there are visitors)
    clock_of_day(t=None) -> "HH:MM:SS"
"""

from __future__ import annotations

from typing import Any

_LAZY = {
    "World": "world.sim",
    "Scenario": "world.scenario",
    "ScenarioError": "world.scenario",
    "load_scenario": "world.scenario",
    "parse_scenario": "world.scenario",
}


def __getattr__(name: str) -> Any:
    """Import on first use, so that `import world.scenario` does not pull in pymunk."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'world' has no attribute {name!r}")
