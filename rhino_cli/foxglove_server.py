"""`rhino foxglove`: the bus, converted, on Foxglove's WebSocket server for the Foxglove app.

A bus client listens — subscriptions and latched values only, like `rhino console`, so it never
slows the system down — and logs each message, converted by `rhino_cli.foxglove_view`, on a
channel of the Foxglove SDK's server. It serves whatever is on the bus of RHINO_ROUTER: a live
system, or `rhino replay`, which publishes a recording onto the bus.

Every piece of state lives on the bus client's loop thread (bus callbacks run there, and the
Foxglove server's callbacks are posted to it), so nothing needs a lock. Foxglove's protocol has
no latching: a client that subscribes to the map, the doors, the items or the path after they
were logged would see nothing until they change, so the bridge logs them again on each
subscription.
"""

from __future__ import annotations

import signal
import sys
import time

import foxglove
from foxglove.channels import (
    FrameTransformChannel,
    GridChannel,
    LaserScanChannel,
    LogChannel,
    PoseInFrameChannel,
    SceneUpdateChannel,
)
from foxglove.websocket import ChannelView, Client, ServerListener

from maps.satd import Door
from rhino_cli import foxglove_view as view
from rhino_cli.client import BusClient
from tcx import topics
from tcx.bus import Bus
from tcx.codec import DecodeError, decode
from tcx.messages import (
    DoorState,
    LaserScan,
    MapDescription,
    Odometry,
    PoseEstimate,
    SrcEvent,
    SrcRequests,
    Truth,
)

PATH_PERIOD = 0.5  # wall s between two logs of the growing path (it is the whole path each time)
POLL = 1.0  # wall s between two asks for the latched map (until it has come), and their timeout


class Bridge(ServerListener):
    """The bus's messages on Foxglove channels (/map, /scan, /pose, /odom, /tf, /path, /doors,
    /truth/items, /events), with what a late subscriber needs kept to log again; the listener of
    Foxglove's server (the protocol's other callbacks keep their do-nothing defaults)."""

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.map = GridChannel("/map")
        self.scan = LaserScanChannel("/scan")
        self.pose = PoseInFrameChannel("/pose")
        self.odom = PoseInFrameChannel("/odom")
        self.tf = FrameTransformChannel("/tf")
        self.path = SceneUpdateChannel("/path")
        self.doors = SceneUpdateChannel("/doors")
        self.items = SceneUpdateChannel("/truth/items")
        self.events = LogChannel("/events")
        self.t = 0.0  # sim time of the newest pose, scan or odometry: when what is logged again is
        self.description: MapDescription | None = None
        self.map_doors: dict[str, Door] = {}
        self.door_states: dict[str, DoorState] = {}
        self.truth: Truth | None = None
        self.trail = view.Path()
        self.path_logged = 0.0  # wall time
        self.requests = view.RequestLog()
        self.again = {
            "/map": self._log_map,
            "/doors": self._log_doors,
            "/truth/items": self._log_items,
            "/path": self._log_path,
        }

    # ------------------------------------------------------------------ the bus side (loop thread)
    def subscribe(self) -> None:
        bus = self.bus
        bus.on(topics.MAP, lambda m, _k: self.on_map(m))
        bus.on(topics.POSE, lambda m, _k: self.on_pose(m), latest=True)
        bus.on(topics.SCAN, lambda m, _k: self.on_scan(m), latest=True)
        bus.on(topics.ODOMETRY, lambda m, _k: self.on_odometry(m), latest=True)
        bus.on(topics.DOOR, lambda m, _k: self.on_door(m))
        bus.on(topics.WORLD_TRUTH, lambda m, _k: self.on_truth(m), latest=True)
        bus.on(topics.SRC_TRACE, lambda m, _k: self.on_event(m))
        bus.on(topics.SRC_REQUESTS, lambda m, _k: self.on_requests(m))

    def on_map(self, msg: MapDescription) -> None:
        self.description = msg
        self.map_doors = view.map_doors(msg)
        self._log_map()
        self._log_doors()
        self._log_items()

    def on_pose(self, msg: PoseEstimate) -> None:
        self.t = msg.t
        self.pose.log(view.robot_pose(msg), log_time=view.nanos(msg.t))
        self.tf.log(view.robot_transform(msg), log_time=view.nanos(msg.t))
        now = time.monotonic()
        if self.trail.add(msg) and now - self.path_logged >= PATH_PERIOD:
            self.path_logged = now
            self._log_path()

    def on_scan(self, msg: LaserScan) -> None:
        self.t = msg.t
        if self.scan.has_sinks():  # 360 beams at 10 Hz sim time: converted only for a viewer
            self.scan.log(view.laser_scan(msg), log_time=view.nanos(msg.t))

    def on_odometry(self, msg: Odometry) -> None:
        self.t = msg.t
        if self.odom.has_sinks():
            self.odom.log(view.odometry_pose(msg), log_time=view.nanos(msg.t))

    def on_door(self, msg: DoorState) -> None:
        self.door_states[msg.door] = msg
        self.doors.log(view.door_scene(self.map_doors, [msg]), log_time=view.nanos(msg.t))

    def on_truth(self, msg: Truth) -> None:
        moved = self.truth is None or self.truth.data.get("items") != msg.data.get("items")
        self.truth = msg
        if moved:
            self._log_items()

    def on_event(self, msg: SrcEvent) -> None:
        self.events.log(view.event_log(msg), log_time=view.nanos(msg.t))

    def on_requests(self, msg: SrcRequests) -> None:
        for line in self.requests.update(msg, self.t):
            self.events.log(line, log_time=view.nanos(self.t))

    def _log_map(self) -> None:
        if self.description is not None:
            self.map.log(view.map_grid(self.description, self.t), log_time=view.nanos(self.t))

    def _log_doors(self) -> None:
        scene = view.door_scene(self.map_doors, self.door_states.values())
        self.doors.log(scene, log_time=view.nanos(self.t))

    def _log_items(self) -> None:
        if self.description is not None and self.truth is not None:
            self.items.log(view.item_scene(self.description, self.truth), log_time=view.nanos(self.truth.t))

    def _log_path(self) -> None:
        self.path.log(self.trail.scene(), log_time=view.nanos(self.trail.t))

    # -------------------------------------------------------- latched values (asked from the main thread)
    def ask_latched(self) -> None:
        """Ask for the map and the doors' beliefs latched before this bridge started (the bus
        posts the replies to the loop; `serve` asks again until the map has come)."""
        self.bus.last_async(topics.MAP, self._on_latched_map, timeout=POLL)
        self.bus.get_raw_async(topics.DOOR.key, self._on_latched_door, timeout=POLL)

    def _on_latched_map(self, msg: MapDescription | None) -> None:
        if msg is not None:  # None: the map server has not answered (yet)
            self.on_map(msg)

    def _on_latched_door(self, data: bytes, key: str) -> None:
        try:
            self.on_door(decode(data, DoorState))
        except DecodeError as exc:
            self.bus.count_malformed(key, exc)

    # ------------------------------------------------------------------ the Foxglove side (its threads)
    def on_subscribe(self, _client: Client, channel: ChannelView) -> None:
        """Foxglove's server listener: a new subscriber to a channel of state gets its value."""
        again = self.again.get(channel.topic)
        if again is not None:
            self.bus.loop.post(again)


def serve(host: str, port: int) -> int:
    """Serve the bus until SIGINT or SIGTERM; 1 when the server cannot listen on host:port."""
    signals: list[int] = []  # a flag, not an Event: a handler that takes a lock can deadlock the thread
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: signals.append(signum))
    with BusClient("rhino-foxglove") as client:
        bridge = Bridge(client.bus)
        try:
            server = foxglove.start_server(name="rhino", host=host, port=port, server_listener=bridge)
        except RuntimeError as exc:
            print(f"rhino foxglove: cannot serve on {host}:{port}: {exc}", file=sys.stderr)
            return 1
        print(f"serving the bus on ws://{host}:{server.port} for the Foxglove app", flush=True)
        try:
            bridge.subscribe()
            asked = -POLL
            while not signals:
                if bridge.description is None and time.monotonic() - asked >= POLL:
                    asked = time.monotonic()
                    bridge.ask_latched()
                time.sleep(0.1)
        finally:
            server.stop()
    return 0
