"""`rhino drive PLACE...`: drive the robot along a route of map places.

When colli is alive, every place is one ROBOT-GOTO of colli (`rhino/colli/act/goto`: planner,
localization, dynamic window). Otherwise, as a demonstration of the functional layer alone, it
inserts the doorways between rooms into the route and steers towards each waypoint with a
proportional controller on the base server's odometry. Place names are those of the map the
running system uses (its map server's).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any

from maps.satd import SatdMap
from rhino_cli.client import BusClient
from tcx import keys, topics
from tcx.messages import Odometry, Velocity
from tcx.params import system_map


def route(satd: SatdMap, start: tuple[float, float], places: list[str]) -> list[tuple[float, float]]:
    """Waypoints through the doorways between consecutive places."""
    points: list[tuple[float, float]] = []
    here = start
    for name in places:
        gx, gy, _ = satd.resolve_pose(name)
        a, b = satd.room_of(*here), satd.room_of(gx, gy)
        for room in (a, b) if a != b else ():
            if room in satd.doors:
                door = satd.doors[room]
                cx, cy = door.centre
                inside = (cx, cy - 1.0) if door.side == "south" else (cx, cy + 1.0)
                hall = door.hallway_side(1.2)
                points += [inside, hall] if room == a else [hall, inside]
        points.append((gx, gy))
        here = (gx, gy)
    return points


def running_map(bus: Any) -> str:
    """The map of the running system (its map server's), else the one `RHINO_MAP` names."""
    try:
        reply = bus.call(keys.srv("map_server", "params"), {}, timeout=1.0)
    except Exception:  # no map server: nothing runs, or it is restarting
        return system_map()
    name = reply.data.get("map") if reply.ok and isinstance(reply.data, dict) else None
    return name if isinstance(name, str) and name else system_map()


def drive(places: list[str], timeout: float = 120.0) -> int:
    with BusClient("rhino-drive") as client:
        satd = SatdMap.load(running_map(client.bus))  # place names of the map the system runs on
        for name in places:
            try:
                satd.resolve_pose(name)
            except ValueError as exc:
                print(f"rhino drive: {exc}", file=sys.stderr)
                return 2
        if "colli" in client.bus.alive_modules(0.5):
            return _drive_colli(client.bus, satd, places, timeout)
    done = threading.Event()
    state: dict[str, object] = {"wps": None, "i": 0}
    with BusClient("rhino-drive") as client:
        bus = client.bus

        def on_odom(msg: Odometry, _key: str) -> None:
            if state["wps"] is None:
                state["wps"] = route(satd, (msg.x, msg.y), places)
                print(f"route: {[(round(x, 1), round(y, 1)) for x, y in state['wps']]}", file=sys.stderr)
            wps = state["wps"]
            i = int(state["i"])
            if i >= len(wps):
                bus.send(topics.CMD_VEL, Velocity(0.0, 0.0))
                done.set()
                return
            gx, gy = wps[i]
            dx, dy = gx - msg.x, gy - msg.y
            dist = math.hypot(dx, dy)
            if dist < (0.25 if i == len(wps) - 1 else 0.4):
                print(
                    f"t={msg.t:7.1f}  reached waypoint {i + 1}/{len(wps)} at ({msg.x:.2f}, {msg.y:.2f})",
                    file=sys.stderr,
                )
                state["i"] = i + 1
                return
            err = math.atan2(
                math.sin(math.atan2(dy, dx) - msg.theta), math.cos(math.atan2(dy, dx) - msg.theta)
            )
            w = max(-1.2, min(1.2, 2.0 * err))
            v = 0.0 if abs(err) > 0.6 else min(0.7, 0.8 * dist) * math.cos(err)
            bus.send(topics.CMD_VEL, Velocity(v, w))

        bus.on(topics.ODOMETRY, on_odom, latest=True)
        ok = done.wait(timeout)
        bus.send(topics.CMD_VEL, Velocity(0.0, 0.0))
        time.sleep(0.1)
    print("arrived" if ok else "gave up: route not completed in time", file=sys.stderr)
    return 0 if ok else 1


def _drive_colli(bus, satd: SatdMap, places: list[str], timeout: float) -> int:
    """One colli goto per place, in order; stops at the first failure."""
    from tcx.actions import ActionClient

    client = ActionClient(bus, "colli", "goto")
    client.wait_server(5.0)  # colli's goal service routable (results missed are asked for)
    deadline = time.monotonic() + timeout
    for name in places:
        x, y, th = satd.resolve_pose(name)
        done = threading.Event()
        out: list = []
        client.send_goal({"goal": [x, y, th]}, lambda r, out=out, done=done: (out.append(r), done.set()))
        if not done.wait(max(0.0, deadline - time.monotonic())):
            print(f"gave up: {name} not reached in time", file=sys.stderr)
            return 1
        res = out[0]
        if res.status != "succeeded":
            print(f"goto {name} {res.status}: {res.reason} {res.data or ''}", file=sys.stderr)
            return 1
        d = res.data or {}
        print(f"reached {name} at ({d.get('x', 0.0):.2f}, {d.get('y', 0.0):.2f}) with colli", file=sys.stderr)
    print("arrived", file=sys.stderr)
    return 0
