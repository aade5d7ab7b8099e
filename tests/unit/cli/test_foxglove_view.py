"""`rhino foxglove`'s converters, called directly: the map as a floor-plan grid, the scan, the
pose and its transform, the path, the doors, the items, the SRC's events and requests — each
message decoded back from the protobuf bytes the SDK sends, with the schema the SDK advertises;
the layout file; the command without the optional extra.

The SDK's message objects keep their fields to themselves (no getters), so `decode_message`
reads the bytes with the schema's own descriptors; the integration test decodes what comes over
the WebSocket with it too.
"""

from __future__ import annotations

import json
import math
import struct
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

pytest.importorskip("foxglove")

from maps.satd import SatdMap  # noqa: E402
from rhino_cli import foxglove_view as view  # noqa: E402
from rhino_cli.main import main  # noqa: E402
from rhino_cli.paths import ROOT  # noqa: E402
from tcx.messages import (  # noqa: E402
    DoorState,
    LaserScan,
    MapDescription,
    Odometry,
    PoseEstimate,
    RequestView,
    SrcEvent,
    SrcRequests,
    Truth,
    pack_floats,
)

A_WING = MapDescription(**SatdMap.load().to_dict())
LAYOUT = ROOT / "deploy" / "foxglove" / "rhino-layout.json"
CHANNELS = ("/map", "/scan", "/pose", "/odom", "/tf", "/path", "/doors", "/truth/items", "/events")


# ---------------------------------------------------------------- protobuf, read with the schema
def _varint(buf: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = buf[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def _fields(buf: bytes) -> Iterator[tuple[int, int, Any]]:
    """(field number, wire type, raw value) of each field in a protobuf message."""
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(buf, i)
        elif wire == 2:
            size, i = _varint(buf, i)
            value, i = buf[i : i + size], i + size
        else:
            size = {1: 8, 5: 4}[wire]
            value, i = buf[i : i + size], i + size
        yield number, wire, value


def _types(schema: bytes) -> dict[str, dict[int, tuple[str, int, str, bool]]]:
    """A FileDescriptorSet's message types: ".pkg.Name" -> field number -> (field name, type,
    type name, repeated)."""
    types: dict[str, dict[int, tuple[str, int, str, bool]]] = {}

    def add(scope: str, desc: bytes) -> None:
        name, fields, nested = "", {}, []
        for number, _, value in _fields(desc):
            if number == 1:
                name = value.decode()
            elif number == 2:
                f = {n: v for n, _, v in _fields(value)}
                fields[f[3]] = (f[1].decode(), f[5], f.get(6, b"").decode(), f.get(4) == 3)
            elif number == 3:
                nested.append(value)
        types[f"{scope}.{name}"] = fields
        for inner in nested:
            add(f"{scope}.{name}", inner)

    for _, _, file in _fields(schema):
        parts = {n: v for n, _, v in _fields(file) if n == 2}
        for number, _, desc in _fields(file):
            if number == 4:
                add("." + parts.get(2, b"").decode(), desc)
    return types


SCALARS = {1: ("<d", 8), 2: ("<f", 4), 6: ("<Q", 8), 7: ("<I", 4), 15: ("<i", 4), 16: ("<q", 8)}


def _decode(types: dict[str, dict[int, tuple[str, int, str, bool]]], name: str, buf: bytes) -> dict:
    out: dict[str, Any] = {}
    for number, wire, raw in _fields(buf):
        field, kind, type_name, repeated = types[name][number]
        if kind == 11:
            values = [_decode(types, type_name, raw)]
        elif kind == 9:
            values = [raw.decode()]
        elif kind == 12:
            values = [raw]
        elif kind in SCALARS:
            fmt, size = SCALARS[kind]
            values = [struct.unpack(fmt, raw[i : i + size])[0] for i in range(0, len(raw), size)]
        elif wire == 2:  # packed varints
            values, i = [], 0
            while i < len(raw):
                v, i = _varint(raw, i)
                values.append(v)
        else:
            values = [raw]
        if repeated:
            out.setdefault(field, []).extend(values)
        else:
            out[field] = values[0]
    return out


def decode_message(schema: bytes, schema_name: str, payload: bytes) -> dict:
    """A protobuf payload as a dict of field names, read with its FileDescriptorSet `schema`
    (proto3: fields at their default value are absent)."""
    return _decode(_types(schema), "." + schema_name, payload)


def decoded(msg: Any) -> dict:
    schema = type(msg).get_schema()
    return decode_message(schema.data, schema.name, msg.encode())


def seconds(ts: dict) -> float:
    return ts.get("sec", ts.get("seconds", 0)) + ts.get("nsec", ts.get("nanos", 0)) / 1e9


def xyz(v: dict) -> tuple[float, float, float]:
    return (v.get("x", 0.0), v.get("y", 0.0), v.get("z", 0.0))


def yaw(q: dict) -> float:
    return 2 * math.atan2(q.get("z", 0.0), q.get("w", 0.0))


def pose(t: float = 12.25, x: float = 3.0, y: float = 9.5, theta: float = math.pi / 2) -> PoseEstimate:
    return PoseEstimate(t, x, y, theta, [0.0] * 9, 0.1, 1, 1000, [], True)


# ---------------------------------------------------------------- the map
def tiny_map() -> MapDescription:
    return MapDescription(
        name="tiny",
        bounds=[0.0, 0.0, 1.0, 1.0],
        walls=[[0.0, 0.0, 1.0, 0.2]],
        regions=[{"name": "room", "kind": "room", "rect": [0.0, 0.2, 0.5, 1.0]}],
        doors=[],
        objects=[],
    )


def test_the_walls_are_rasterised_at_5_cm_without_spilling_over_cell_edges():
    grid = view.occupancy(tiny_map())
    assert grid.shape == (20, 20)
    assert grid[:4].all() and not grid[4:].any()  # a 20 cm wall is four rows of cells, not five
    wing = view.occupancy(A_WING)
    assert wing.shape == (420, 600)  # 21 m × 30 m
    assert wing[:4].all() and wing[-4:].all() and wing[:, :4].all()  # the outer walls


def test_the_map_is_an_rgba_floor_plan_in_the_map_frame():
    msg = decoded(view.map_grid(tiny_map(), t=7.5))
    assert msg["frame_id"] == "map" and seconds(msg["timestamp"]) == 7.5
    assert xyz(msg["pose"]["position"]) == (0.0, 0.0, 0.0)
    assert (msg["column_count"], msg["cell_stride"], msg["row_stride"]) == (20, 4, 80)
    assert xyz(msg["cell_size"])[:2] == (0.05, 0.05)
    assert [f["name"] for f in msg["fields"]] == ["red", "green", "blue", "alpha"]
    assert [f.get("offset", 0) for f in msg["fields"]] == [0, 1, 2, 3]
    cells = np.frombuffer(msg["data"], dtype=np.uint8).reshape(20, 20, 4)
    assert tuple(cells[0, 0]) == view.WALL  # row 0 is the map's lower edge (y = 0)
    assert tuple(cells[10, 5]) == view.FLOOR  # in the room
    assert tuple(cells[10, 15]) == (0, 0, 0, 0)  # outside every region: transparent


# ---------------------------------------------------------------- the robot
def test_the_scan_is_in_base_link_with_max_range_beams_as_nothing_seen():
    ranges = [2.0] * 359 + [8.19]
    msg = decoded(
        view.laser_scan(LaserScan(12.25, -math.pi, math.radians(1.0), 8.19, pack_floats(ranges), []))
    )
    assert msg["frame_id"] == "base_link" and seconds(msg["timestamp"]) == 12.25
    assert msg["start_angle"] == -math.pi
    assert msg["end_angle"] == pytest.approx(math.pi - math.radians(1.0))
    assert len(msg["ranges"]) == 360 and msg["ranges"][0] == 2.0 and msg["ranges"][-1] == math.inf


def test_the_pose_is_in_the_map_and_places_base_link():
    est = pose()
    msg = decoded(view.robot_pose(est))
    assert msg["frame_id"] == "map" and seconds(msg["timestamp"]) == 12.25
    assert xyz(msg["pose"]["position"]) == (3.0, 9.5, 0.0)
    assert yaw(msg["pose"]["orientation"]) == pytest.approx(math.pi / 2)
    tf = decoded(view.robot_transform(est))
    assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("map", "base_link")
    assert seconds(tf["timestamp"]) == 12.25 and xyz(tf["translation"]) == (3.0, 9.5, 0.0)
    assert yaw(tf["rotation"]) == pytest.approx(math.pi / 2)
    odo = decoded(view.odometry_pose(Odometry(4.0, 1.0, 2.0, -0.5, 0.3, 0.0)))
    assert odo["frame_id"] == "map" and xyz(odo["pose"]["position"]) == (1.0, 2.0, 0.0)
    assert yaw(odo["pose"]["orientation"]) == pytest.approx(-0.5)
    assert view.nanos(12.25) == 12_250_000_000


def test_the_path_grows_a_point_each_5_cm():
    path = view.Path()
    assert path.add(pose(1.0, 0.0, 0.0))
    assert not path.add(pose(1.1, 0.03, 0.0))  # 3 cm: not yet
    assert path.add(pose(1.2, 0.06, 0.0))
    (entity,) = decoded(path.scene())["entities"]
    assert entity["id"] == "path" and entity["frame_id"] == "map" and seconds(entity["timestamp"]) == 1.2
    (line,) = entity["lines"]
    assert [xyz(p)[:2] for p in line["points"]] == [(0.0, 0.0), (0.06, 0.0)]


def test_the_path_breaks_where_the_estimate_jumps():
    path = view.Path()
    path.add(pose(1.0, 0.0, 0.0))
    path.add(pose(1.1, 0.1, 0.0))
    lost = PoseEstimate(1.2, 9.0, 9.0, 0.0, [0.0] * 9, 3.0, 4, 1000, [], False)
    assert not path.add(lost)  # not localized: no point
    path.add(pose(1.3, 5.0, 5.0))  # localized again, elsewhere
    path.add(pose(1.4, 5.1, 5.0))
    path.add(pose(1.5, 8.0, 5.0))  # a 2.9 m jump between two estimates
    lines = decoded(path.scene())["entities"][0]["lines"]
    assert [[xyz(p)[:2] for p in line["points"]] for line in lines] == [
        [(0.0, 0.0), (0.1, 0.0)],
        [(5.0, 5.0), (5.1, 5.0)],
        [(8.0, 5.0)],
    ]


def test_the_path_keeps_its_newest_points(monkeypatch):
    monkeypatch.setattr(view, "PATH_POINTS", 3)
    path = view.Path()
    for t, x in enumerate((0.0, 0.1, 5.0, 5.1)):  # two segments of two points
        path.add(pose(t, x, 0.0))
    lines = decoded(path.scene())["entities"][0]["lines"]
    assert [[xyz(p)[0] for p in line["points"]] for line in lines] == [[0.1], [5.0, 5.1]]
    path.add(pose(5.0, 5.2, 0.0))
    lines = decoded(path.scene())["entities"][0]["lines"]
    assert [[xyz(p)[0] for p in line["points"]] for line in lines] == [[5.0, 5.1, 5.2]]  # the first is gone


# ---------------------------------------------------------------- doors and items
def test_each_door_is_drawn_where_the_estimator_believes_its_leaf():
    doors = view.map_doors(A_WING)
    hx, hy = doors["A-120"].hinge
    states = [
        DoorState(5.0, "A-120", 0.0, "closed", 0.9, True),
        DoorState(6.0, "A-111", math.pi / 2, "open", 0.8, False),
        DoorState(6.0, "B-001", 0.0, "closed", 0.9, True),  # not a door of this map: left out
    ]
    closed, opened = decoded(view.door_scene(doors, states))["entities"]
    assert closed["id"] == "door/A-120" and closed["frame_id"] == "map"
    start, end = (xyz(p)[:2] for p in closed["lines"][0]["points"])
    assert start == (hx, hy) and end == pytest.approx((hx + 1.0, hy))  # closed: in the wall line
    assert closed["lines"][0]["color"]["r"] > closed["lines"][0]["color"]["g"]  # red
    assert closed["texts"][0]["text"] == "A-120 closed 0.90"
    a111 = doors["A-111"]  # a north-side room: its door swings north, into the room
    end = xyz(opened["lines"][0]["points"][1])[:2]
    assert end == pytest.approx((a111.hinge[0], a111.hinge[1] + a111.width))
    assert opened["lines"][0]["color"]["g"] > opened["lines"][0]["color"]["r"]  # green


def test_the_items_lie_where_the_world_has_them():
    truth = Truth(
        9.0, {"items": {"red-letter": "meeting-table", "blue-cup": "meeting-table", "green-book": "robot"}}
    )
    truth.data["items"]["lost-key"] = "nowhere"  # not a place of the map: left out
    entities = {e["id"]: e for e in decoded(view.item_scene(A_WING, truth))["entities"]}
    assert set(entities) == {"item/red-letter", "item/blue-cup", "item/green-book"}
    table = view.places(A_WING)["meeting-table"]
    cup, letter = (
        xyz(entities[f"item/{i}"]["cubes"][0]["pose"]["position"]) for i in ("blue-cup", "red-letter")
    )
    assert cup[:2] == letter[:2] == pytest.approx(table) and letter[2] > cup[2]  # stacked
    book = entities["item/green-book"]
    assert book["frame_id"] == "base_link" and xyz(book["cubes"][0]["pose"]["position"])[:2] == (0.0, 0.0)
    colour = entities["item/red-letter"]["cubes"][0]["color"]
    assert colour["r"] > 0.5 > colour.get("g", 0.0)
    assert entities["item/red-letter"]["texts"][0]["text"] == "red-letter"


# ---------------------------------------------------------------- the SRC
def test_trace_events_are_log_lines_failures_as_warnings():
    msg = decoded(
        view.event_log(SrcEvent(30.5, 0.0, "failure", {"request": "r1", "door": "A-120", "at": [1, 2]}))
    )
    assert msg["level"] == 3 and msg["name"] == "src_agent" and seconds(msg["timestamp"]) == 30.5
    assert msg["message"] == "failure request=r1 door=A-120 at=[1, 2]"
    assert decoded(view.event_log(SrcEvent(31.0, 0.0, "parked", {})))["level"] == 2  # info
    assert decoded(view.event_log(SrcEvent(31.0, 0.0, "parked", {})))["message"] == "parked"


def test_requests_are_logged_when_they_appear_and_when_their_status_changes():
    log = view.RequestLog()

    def update(status: str) -> list[dict]:
        msg = SrcRequests([RequestView("r1", "red-letter", "michael-desk", status)], idle=False)
        return [decoded(line) for line in log.update(msg, 40.0)]

    (first,) = update("pending")
    assert first["message"] == "request r1 red-letter → michael-desk: pending" and first["level"] == 2
    assert update("pending") == []  # the latched list again: nothing new
    (failed,) = update("failed")
    assert failed["level"] == 3 and seconds(failed["timestamp"]) == 40.0


# ---------------------------------------------------------------- the layout and the command
def test_the_layout_shows_the_channels_in_a_3d_panel_a_log_and_raw_messages():
    layout = json.loads(LAYOUT.read_text())
    panels = layout["configById"]
    kinds = {pid.split("!")[0]: cfg for pid, cfg in panels.items()}
    assert set(kinds) == {"3D", "RosOut", "RawMessages"}
    three_d = kinds["3D"]
    assert set(three_d["topics"]) == set(CHANNELS) - {"/tf", "/events"}
    assert all(three_d["topics"][t]["visible"] for t in three_d["topics"])
    assert three_d["followTf"] == "map"  # the whole wing from above; the robot moves across it
    assert kinds["RosOut"]["topicToRender"] == "/events"

    def leaves(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)


def test_without_the_extra_the_command_says_what_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "foxglove", None)  # as if it were not installed
    assert main(["foxglove", "--port", "0"]) == 2
    assert (
        capsys.readouterr().err
        == "rhino foxglove needs the optional extra: pip install 'rhino-src[foxglove]'\n"
    )


@pytest.mark.parametrize("bad", ["70000", "-1", "http"])
def test_a_port_outside_0_to_65535_is_refused_by_the_parser(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["foxglove", "--port", bad])
    assert exc.value.code == 2 and "argument --port" in capsys.readouterr().err
