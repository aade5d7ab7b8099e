"""The B21's pan-tilt colour camera: a 2.5-D ray-cast renderer of the A-wing.

One horizontal ray per image column leaves the camera (at `CAMERA_HEIGHT`, pointing along
heading + pan, horizontal field of view `CAMERA_FOV`) and collects the surfaces it meets:

* walls (floor to ceiling: they end every ray) and lintels above the doorways,
* door leaves at their current opening angles,
* furniture boxes from the SATD map: shelves, wastebaskets, desk and table tops (thin slabs at
  table height) and their legs,
* people (vertical cylinders: trousers, shirt, head) and items (small boxes lying at height z).

Each surface is projected into its column with a pinhole model (vertical focal length equal to
the horizontal one, camera tilted by `tilt`): a vertical face covers the rows between its bottom
and top edge, a horizontal face (a desk top or a letter seen from above) the rows between its
near and far edge. A z-buffer keeps, per pixel, the nearest surface; floor and ceiling fill the
rest. Colours depend on the kind of surface (desks use their `attributes.colour`), shaded by
distance and by the angle of incidence; the columns at the ends of every face are darkened so
that the vertical edges of furniture stand out; the scene is scaled by a brightness factor and
per-pixel sensor noise (sigma ~3 grey levels) is added.

The ray casting against segments is `maps.raycast.cast` (the lasers and sonars use the same
code); it returns the nearest hit per ray, so the renderer casts each group of surfaces that can
hide one another exactly (all walls; all door leaves; each furniture part; each item) separately.

Doors are drawn only when `doors` gives their angle (like `SatdMap.occupancy_grid`): the world
passes the angles of all doors. It imports no zenoh.
"""

from __future__ import annotations

import math
import zlib
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from maps.b21 import CAMERA_FOV, CAMERA_HEIGHT
from maps.raycast import Segments, cast
from maps.satd import Box, SatdMap

CEILING_HEIGHT = 3.0  # the walls of the A-wing are 3 m high and meet the ceiling
DOOR_HEIGHT = 2.05  # door leaves; a lintel fills the doorway above
PERSON_RADIUS = 0.22
PERSON_BANDS = ((0.0, 0.85, "trousers"), (0.85, 1.45, "shirt"), (1.45, 1.70, "skin"))  # ~1.7 m tall
ITEM_SIZES = {"letter": (0.30, 0.22, 0.012), "book": (0.24, 0.17, 0.04)}  # x extent, y extent, height
DEFAULT_ITEM_SIZE = (0.20, 0.15, 0.05)
MAX_RANGE = 100.0
NOISE_SIGMA = 3.0
EDGE_FACTOR = 0.6  # brightness of the columns at the ends of a face
LIGHT_RANGE = (0.7, 1.3)
_CULL_MARGIN = math.radians(3.0)
# Image sizes the camera produces (pixels). The camera server grabs 160x120, 320x240 or
# 640x480 and Recipe's slots hold 640x480x3; the ceiling leaves room above that. Without it one
# 4000x4000 grab took 4 s and ~1 GB (the per-size noise banks alone are 4 bytes per sample).
MIN_SIZE = (16, 12)  # width, height
MAX_SIZE = (1280, 960)
GEOMETRY_CACHE = 4  # image sizes (and channel counts) whose constants are kept, least recent dropped

# BGR base colours (before shading).
PALETTE: dict[str, tuple[int, int, int]] = {
    "red": (30, 30, 205),
    "yellow": (30, 205, 225),
    "green": (45, 165, 40),
    "blue": (195, 75, 20),
    "white": (235, 235, 235),
    "black": (35, 35, 35),
    "grey": (155, 155, 152),
    "gray": (155, 155, 152),
    "brown": (40, 75, 120),
    "orange": (20, 120, 230),
    "purple": (140, 40, 120),
    "pink": (180, 150, 240),
}
KIND_COLOURS: dict[str, tuple[int, int, int]] = {
    "wall": (200, 202, 198),  # light grey
    "lintel": (200, 202, 198),
    "door": (55, 95, 150),  # wood
    "floor": (150, 130, 112),  # grey-blue
    "ceiling": (225, 225, 222),
    "shelf": (50, 58, 72),  # dark
    "desk": (125, 165, 200),  # light wood, unless the map gives a colour
    "table": (150, 175, 195),
    "leg": (70, 70, 75),
    "wastebasket": (85, 85, 95),
    "trousers": (70, 55, 45),
    "skin": (140, 165, 205),
}
SHIRTS = ((150, 110, 70), (95, 120, 95), (125, 120, 140), (80, 95, 140), (160, 150, 140), (110, 80, 110))
_UNKNOWN = (150, 150, 150)
_NORMALS = np.array(
    [[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]
)  # faces of Segments.from_boxes, in order
_KEY = np.array([0.6, 0.8])  # a weak directional light, so that faces of a box differ


@dataclass(frozen=True)
class CameraView:
    """Robot pose (m, rad) and pan-tilt angles (rad; pan counter-clockwise, tilt up positive)."""

    x: float
    y: float
    heading: float
    pan: float = 0.0
    tilt: float = 0.0


@dataclass(frozen=True)
class ItemView:
    """An item lying at height z (the top of the furniture it lies on); kind letter | book."""

    id: str
    kind: str
    colour: str
    x: float
    y: float
    z: float


@dataclass(frozen=True)
class PersonView:
    name: str
    x: float
    y: float


def check_size(width: Any, height: Any) -> tuple[int, int]:
    """(width, height) as ints, or a `ValueError` naming the limits (a bad grab is refused)."""
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (width, height)):
        raise ValueError(f"image width and height must be integers, got {width!r:.20} x {height!r:.20}")
    w, h = int(width), int(height)
    if not (MIN_SIZE[0] <= w <= MAX_SIZE[0] and MIN_SIZE[1] <= h <= MAX_SIZE[1]):
        raise ValueError(
            f"image size {w}x{h} is outside the camera's limits: width {MIN_SIZE[0]}..{MAX_SIZE[0]}, "
            f"height {MIN_SIZE[1]}..{MAX_SIZE[1]} pixels"
        )
    return w, h


def colour_of(name: str | None, default: tuple[int, int, int] = _UNKNOWN) -> tuple[int, int, int]:
    """BGR base colour for a colour name (case-insensitive); `default` when unknown."""
    if not name:
        return default
    return PALETTE.get(str(name).lower(), default)


class _Group:
    """Boxes that are cast together (they cannot show through one another) with one z-range each."""

    def __init__(
        self, boxes: list[Box], colours: list[tuple[int, int, int]], kind: str, top_face: bool = True
    ) -> None:
        self.kind = kind
        self.n = len(boxes)
        self.segs = Segments.from_boxes(boxes)
        self.segs.label = np.arange(4 * self.n)  # face index: box = label % n, side = label // n
        arr = np.array([[b.x0, b.y0, b.x1, b.y1, b.z0, b.z1] for b in boxes], dtype=float)
        self.x0, self.y0, self.x1, self.y1, self.z0, self.z1 = arr.T
        self.colour = np.array(colours, dtype=np.float32)
        self.bbox = (float(self.x0.min()), float(self.y0.min()), float(self.x1.max()), float(self.y1.max()))
        self.top_face = top_face


@dataclass
class _Geometry:
    """Per-image-size constants."""

    f: float
    cos_a: np.ndarray  # (W,) cosine of each column's angle to the optical axis
    inv_cos: np.ndarray
    alpha: np.ndarray  # (W,) column angles (left positive)
    up: np.ndarray  # (H,) camera-frame vertical slope of each row (up positive)
    rows: np.ndarray  # (H, 1) row indices
    cols: np.ndarray  # (W,) column indices
    bg_index: np.ndarray  # (H, W) int32: every pixel pointing at its background (row) entry
    noise_pos: np.ndarray  # flat uint8 banks of |noise| (positive / negative parts)
    noise_neg: np.ndarray


class CameraRenderer:
    """Renders what the B21's camera sees in a SATD map with doors, items and people."""

    def __init__(self, satd: SatdMap, seed: int = 0) -> None:
        self.satd = satd
        self._rng = np.random.default_rng(seed)
        # Per-size constants (~20 bytes per pixel and channel): an LRU, so asking for ever new
        # sizes cannot grow it (60 sizes once took the world from 233 to 847 MiB).
        self._geo: OrderedDict[tuple[int, int, int], _Geometry] = OrderedDict()
        self._walls = _Group(
            list(satd.walls), [KIND_COLOURS["wall"]] * len(satd.walls), "wall", top_face=False
        )
        self._door_names = list(satd.doors)
        lintels = [
            Box(
                d.doorway.x0,
                d.doorway.y0,
                d.doorway.x1,
                d.doorway.y1,
                DOOR_HEIGHT,
                CEILING_HEIGHT,
                "wall",
                f"lintel-{d.name}",
            )
            for d in satd.doors.values()
        ]
        self._groups: list[_Group] = (
            [_Group(lintels, [KIND_COLOURS["lintel"]] * len(lintels), "lintel", top_face=False)]
            if lintels
            else []
        )
        for f in satd.furniture.values():
            boxes = f.boxes()
            base = KIND_COLOURS.get(f.category, _UNKNOWN)
            base = colour_of(f.attributes.get("colour"), base)
            tops = [b for b in boxes if b.kind == "table-top"]
            legs = [b for b in boxes if b.kind == "leg"]
            rest = [b for b in boxes if b.kind not in ("table-top", "leg")]
            if tops:
                self._groups.append(_Group(tops, [base] * len(tops), f.category))
            if legs:
                self._groups.append(_Group(legs, [KIND_COLOURS["leg"]] * len(legs), "leg", top_face=False))
            for b in rest:
                self._groups.append(_Group([b], [base], f.category))
        self._bbox = np.array([g.bbox for g in self._groups], dtype=float).reshape(-1, 4)

    # ------------------------------------------------------------------ public
    def render(
        self,
        view: CameraView,
        doors: dict[str, float],
        items: list[ItemView],
        people: list[PersonView],
        size: tuple[int, int] = (240, 320),
        colour: bool = True,
        light: float | None = None,
    ) -> np.ndarray:
        """The camera image: (H, W, 3) uint8 BGR when `colour`, else (H, W) uint8 grey."""
        W, H = check_size(size[1], size[0])
        unknown = set(doors) - set(self.satd.doors)
        if unknown:
            raise ValueError(f"unknown doors {sorted(unknown)} (the map's doors are named after their rooms)")
        if light is None:
            light = float(self._rng.uniform(*LIGHT_RANGE))
        g = self._geometry(H, W, 3 if colour else 1)
        h = CAMERA_HEIGHT
        ox, oy = float(view.x), float(view.y)
        yaw = float(view.heading) + float(view.pan)
        tilt = float(view.tilt)
        ct, st = math.cos(tilt), math.sin(tilt)
        ang = yaw + g.alpha
        dx, dy = np.cos(ang), np.sin(ang)
        tf_scale = g.cos_a  # forward (optical-axis) component per metre along a column's ray

        def rows_of(t: np.ndarray, z: float | np.ndarray) -> np.ndarray:
            """Continuous image row of the point at distance t along each column's ray, height z."""
            fwd = t * tf_scale
            dz = z - h
            depth = np.maximum(fwd * ct + dz * st, 1e-4)
            return H / 2 - g.f * (dz * ct - fwd * st) / depth

        def pix(r: np.ndarray) -> np.ndarray:
            return np.clip(np.ceil(r - 0.5), 0, H).astype(np.int32)

        # rows: where each row's ray meets a horizontal plane, per metre of height difference
        fwd_v = ct - g.up * st
        dz_v = st + g.up * ct
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.abs(dz_v) > 1e-9, fwd_v / dz_v, np.inf)  # (H,)

        colours: list[np.ndarray] = []  # per surface, (W, 3) float BGR
        idx = g.bg_index.copy()
        o = (ox, oy)

        # ---- walls: they end every ray and are drawn first
        tw, lw = cast(o, ang, self._facing(self._walls, ox, oy, yaw), MAX_RANGE)
        hit_w = lw >= 0
        r0 = pix(rows_of(tw, CEILING_HEIGHT))
        r1 = pix(rows_of(tw, 0.0))
        colours.append(self._shade(self._walls, lw, hit_w, tw, dx, dy, light))
        wall_mask = (g.rows >= r0) & (g.rows < r1) & hit_w
        np.copyto(idx, H + g.cols, where=wall_mask)
        zb = np.broadcast_to(np.where(hit_w, tw, MAX_RANGE).astype(np.float32), (H, W)).copy()
        far = float(tw.max())

        def paint(
            tin: np.ndarray,
            hit: np.ndarray,
            ra: np.ndarray,
            rb: np.ndarray,
            col: np.ndarray,
            plane: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        ) -> None:
            """Z-buffer a surface: rows [ra, rb) in the columns where `hit`; vertical (depth tin) or
            horizontal (plane = (z, t_near, t_far) per column)."""
            nz = np.flatnonzero(hit)
            if nz.size == 0:
                return
            a, b = int(nz[0]), int(nz[-1]) + 1
            p0 = np.where(hit, pix(np.minimum(ra, rb)), 0)[a:b]
            p1 = np.where(hit, pix(np.maximum(ra, rb)), 0)[a:b]
            lo, hi = int(p0.min()), int(p1.max())
            if hi <= lo:
                return
            s = len(colours)
            colours.append(col)
            rr = g.rows[lo:hi]
            if plane is None:
                dep = tin[None, a:b].astype(np.float32)
            else:
                z, tn, tx = plane
                dep = ((z[a:b] - h)[None, :] * ratio[lo:hi, None]) * g.inv_cos[None, a:b]
                dep = np.clip(dep, tn[None, a:b], tx[None, a:b]).astype(np.float32)
            zsub = zb[lo:hi, a:b]
            mask = (rr >= p0) & (rr < p1) & (dep < zsub)
            np.copyto(zsub, dep, where=mask)
            np.copyto(idx[lo:hi, a:b], H + s * W + g.cols[a:b], where=mask)

        # ---- door leaves (one cast: each leaf hides any farther one)
        lines = [
            (*self.satd.doors[n].hinge, *self.satd.doors[n].leaf_end(float(doors[n])))
            for n in self._door_names
            if n in doors
        ]
        if lines:
            segs = Segments(
                np.array([ln[:2] for ln in lines], dtype=float),
                np.array([ln[2:] for ln in lines], dtype=float),
                np.arange(len(lines)),
            )
            td, ld = cast(o, ang, segs, MAX_RANGE)
            hit = (ld >= 0) & (td < tw)
            if hit.any():
                s = segs.q - segs.p
                n = (
                    np.stack([-s[:, 1], s[:, 0]], axis=1)
                    / np.maximum(np.linalg.norm(s, axis=1), 1e-9)[:, None]
                )
                li = np.maximum(ld, 0)
                cos_i = np.abs(dx * n[li, 0] + dy * n[li, 1])
                shade = self._shade_common(td, cos_i, n[li], ld, hit, light)
                col = np.float32(KIND_COLOURS["door"]) * shade[:, None]
                paint(td, hit, rows_of(td, DOOR_HEIGHT), rows_of(td, 0.0), col)

        # ---- furniture groups (culled to the view), then items
        groups = [self._groups[i] for i in self._visible(self._bbox, ox, oy, yaw, CAMERA_FOV / 2, far)]
        groups += self._item_groups(items, ox, oy, yaw, far)
        for grp in groups:
            t, lab = cast(o, ang, self._facing(grp, ox, oy, yaw) if grp.n > 2 else grp.segs, MAX_RANGE)
            hit = (lab >= 0) & (t < tw)
            if not hit.any():
                continue
            bi = np.where(hit, lab % grp.n, 0)
            z0, z1 = grp.z0[bi], grp.z1[bi]
            col = self._shade(grp, lab, hit, t, dx, dy, light)
            paint(t, hit, rows_of(t, z1), rows_of(t, z0), col)
            if grp.top_face and (z1.min() < h or z0.max() > h):
                tout = self._exit(grp, bi, ox, oy, dx, dy, t)
                edge = self._edges(bi, hit)  # the top is one face: dark only at the box's ends
                dist = self._dist(t)
                if (hit & (z1 < h)).any():  # the top, seen from above
                    top = hit & (z1 < h)
                    c = grp.colour[bi] * (light * dist * np.where(edge, EDGE_FACTOR, 1.05))[:, None]
                    paint(t, top, rows_of(tout, z1), rows_of(t, z1), c, plane=(z1, t, tout))
                if (hit & (z0 > h)).any():  # the bottom, seen from below
                    bot = hit & (z0 > h)
                    c = grp.colour[bi] * (light * dist * np.where(edge, EDGE_FACTOR, 0.6))[:, None]
                    paint(t, bot, rows_of(t, z0), rows_of(tout, z0), c, plane=(z0, t, tout))

        # ---- people: vertical cylinders
        for person in people:
            cx, cy = float(person.x) - ox, float(person.y) - oy
            b = dx * cx + dy * cy
            disc = b * b - (cx * cx + cy * cy - PERSON_RADIUS**2)
            ok = disc >= 0
            tin = b - np.sqrt(np.where(ok, disc, 0.0))
            hit = ok & (tin > 0.05) & (tin < tw)
            if not hit.any():
                continue
            nx, ny = dx * tin - cx, dy * tin - cy
            cos_i = np.abs(dx * nx + dy * ny) / PERSON_RADIUS
            nrm = np.stack([nx, ny], axis=1) / PERSON_RADIUS
            shade = self._shade_common(tin, cos_i, nrm, np.where(hit, 0, -1), hit, light)
            shirt = SHIRTS[zlib.crc32(person.name.encode()) % len(SHIRTS)]
            for z0, z1, part in PERSON_BANDS:
                base = np.float32(shirt if part == "shirt" else KIND_COLOURS[part])
                paint(tin, hit, rows_of(tin, z1), rows_of(tin, z0), base * shade[:, None])

        # ---- compose: background rows (floor / ceiling) then the surfaces' per-column colours
        d_bg = np.where(dz_v < 0, h, CEILING_HEIGHT - h) * np.abs(ratio)
        bg_base = np.where(
            (dz_v < 0)[:, None], np.float32(KIND_COLOURS["floor"]), np.float32(KIND_COLOURS["ceiling"])
        )
        bg = bg_base * (light * self._dist(np.minimum(d_bg, MAX_RANGE)))[:, None]
        table = np.concatenate([bg.reshape(H, 3), np.concatenate(colours, axis=0)], axis=0)
        np.clip(table, 0, 255, out=table)
        if colour:
            table8 = (table + 0.5).astype(np.uint8)
        else:
            table8 = (table @ np.array([0.114, 0.587, 0.299], dtype=np.float32) + 0.5).astype(np.uint8)
        img = np.take(table8, idx, axis=0)
        return self._noise(img, g)

    # ------------------------------------------------------------------ helpers
    def _geometry(self, H: int, W: int, C: int) -> _Geometry:
        key = (H, W, C)
        g = self._geo.get(key)
        if g is None:
            f = (W / 2) / math.tan(CAMERA_FOV / 2)
            xc = np.arange(W) + 0.5 - W / 2
            alpha = np.arctan(-xc / f)
            yc = np.arange(H) + 0.5 - H / 2
            n = H * W * C
            noise = np.rint(self._rng.normal(0.0, NOISE_SIGMA, 2 * n)).clip(-60, 60).astype(np.int16)
            g = _Geometry(
                f=f,
                cos_a=np.cos(alpha),
                inv_cos=1.0 / np.cos(alpha),
                alpha=alpha,
                up=-yc / f,
                rows=np.arange(H, dtype=np.int32)[:, None],
                cols=np.arange(W, dtype=np.int32),
                bg_index=np.broadcast_to(np.arange(H, dtype=np.int32)[:, None], (H, W)).copy(),
                noise_pos=np.maximum(noise, 0).astype(np.uint8),
                noise_neg=np.maximum(-noise, 0).astype(np.uint8),
            )
            self._geo[key] = g
            while len(self._geo) > GEOMETRY_CACHE:
                self._geo.popitem(last=False)
        self._geo.move_to_end(key)
        return g

    def _noise(self, img: np.ndarray, g: _Geometry) -> np.ndarray:
        n = img.size
        k = int(self._rng.integers(0, g.noise_pos.size - n + 1))
        pos = g.noise_pos[k : k + n].reshape(img.shape)
        neg = g.noise_neg[k : k + n].reshape(img.shape)
        out = np.add(img, pos, dtype=np.int16)
        out -= neg
        np.clip(out, 0, 255, out=out)
        return out.astype(np.uint8)

    @staticmethod
    def _dist(t: np.ndarray) -> np.ndarray:
        return 1.0 / (1.0 + 0.03 * t)

    @staticmethod
    def _edges(lab: np.ndarray, hit: np.ndarray) -> np.ndarray:
        """Columns at the end of a face: the face (or the presence of a hit) changes next door."""
        lab = np.where(hit, lab, -1)
        left = np.concatenate([lab[:1], lab[:-1]])
        right = np.concatenate([lab[1:], lab[-1:]])
        return hit & ((lab != left) | (lab != right))

    def _shade_common(
        self,
        t: np.ndarray,
        cos_i: np.ndarray,
        normal: np.ndarray,
        lab: np.ndarray,
        hit: np.ndarray,
        light: float,
    ) -> np.ndarray:
        inc = 0.55 + 0.45 * cos_i
        key = 1.0 + 0.06 * (normal[:, 0] * _KEY[0] + normal[:, 1] * _KEY[1])
        edge = np.where(self._edges(lab, hit), EDGE_FACTOR, 1.0)
        return (light * self._dist(t) * inc * key * edge).astype(np.float32)

    def _shade(
        self,
        grp: _Group,
        lab: np.ndarray,
        hit: np.ndarray,
        t: np.ndarray,
        dx: np.ndarray,
        dy: np.ndarray,
        light: float,
    ) -> np.ndarray:
        """(W, 3) colours of the vertical faces hit by each column."""
        li = np.maximum(lab, 0)
        nrm = _NORMALS[li // grp.n]
        cos_i = np.abs(dx * nrm[:, 0] + dy * nrm[:, 1])
        shade = self._shade_common(t, cos_i, nrm, lab, hit, light)
        return grp.colour[li % grp.n] * shade[:, None]

    @staticmethod
    def _facing(grp: _Group, ox: float, oy: float, yaw: float) -> Segments:
        """The group's faces that can be the first hit: turned towards the camera (all faces of a box
        the camera stands in) and not outside the view cone; a cheap cull before the cast."""
        segs = grp.segs
        nrm = _NORMALS[segs.label // grp.n]
        px, py = segs.p[:, 0] - ox, segs.p[:, 1] - oy
        qx, qy = segs.q[:, 0] - ox, segs.q[:, 1] - oy
        bi = segs.label % grp.n
        inside = (
            (grp.x0[bi] <= ox) & (ox <= grp.x1[bi]) & (grp.y0[bi] <= oy) & (oy <= grp.y1[bi])
        )  # e.g. under a lintel
        front = (px * nrm[:, 0] + py * nrm[:, 1] < 0.0) | inside
        c, s = math.cos(yaw), math.sin(yaw)
        hm = CAMERA_FOV / 2 + _CULL_MARGIN
        sh, ch = math.sin(hm), math.cos(hm)
        pf, pl = px * c + py * s, -px * s + py * c
        qf, ql = qx * c + qy * s, -qx * s + qy * c
        out = (
            ((pf < 0) & (qf < 0))
            | ((pl * ch - pf * sh > 0) & (ql * ch - qf * sh > 0))
            | ((-pl * ch - pf * sh > 0) & (-ql * ch - qf * sh > 0))
        )
        keep = front & ~out
        return Segments(segs.p[keep], segs.q[keep], segs.label[keep])

    @staticmethod
    def _exit(
        grp: _Group, bi: np.ndarray, ox: float, oy: float, dx: np.ndarray, dy: np.ndarray, tin: np.ndarray
    ) -> np.ndarray:
        """Where each column's ray leaves the box it entered at `tin` (slab test on that box only)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(dx > 0, (grp.x1[bi] - ox) / dx, np.where(dx < 0, (grp.x0[bi] - ox) / dx, np.inf))
            ty = np.where(dy > 0, (grp.y1[bi] - oy) / dy, np.where(dy < 0, (grp.y0[bi] - oy) / dy, np.inf))
        return np.maximum(np.minimum(tx, ty), tin)

    @staticmethod
    def _visible(
        bbox: np.ndarray, ox: float, oy: float, yaw: float, half_fov: float, far: float
    ) -> np.ndarray:
        """Indices of the boxes (x0, y0, x1, y1) that may show in the view cone within `far`."""
        if bbox.shape[0] == 0:
            return np.zeros(0, dtype=np.int64)
        cx = np.stack([bbox[:, 0], bbox[:, 2], bbox[:, 2], bbox[:, 0]], axis=1) - ox
        cy = np.stack([bbox[:, 1], bbox[:, 1], bbox[:, 3], bbox[:, 3]], axis=1) - oy
        c, s = math.cos(yaw), math.sin(yaw)
        fwd = cx * c + cy * s
        lat = -cx * s + cy * c
        hm = half_fov + _CULL_MARGIN
        sh, ch = math.sin(hm), math.cos(hm)
        behind = (fwd < 0).all(axis=1)
        left = (-fwd * sh + lat * ch > 0).all(axis=1)
        right = (-fwd * sh - lat * ch > 0).all(axis=1)
        ddx = np.maximum(np.maximum(bbox[:, 0] - ox, ox - bbox[:, 2]), 0.0)
        ddy = np.maximum(np.maximum(bbox[:, 1] - oy, oy - bbox[:, 3]), 0.0)
        too_far = np.hypot(ddx, ddy) > far
        return np.flatnonzero(~(behind | left | right | too_far))

    def _item_groups(
        self, items: list[ItemView], ox: float, oy: float, yaw: float, far: float
    ) -> list[_Group]:
        if not items:
            return []
        boxes, cols = [], []
        for it in items:
            sx, sy, sz = ITEM_SIZES.get(it.kind, DEFAULT_ITEM_SIZE)
            x, y, z = float(it.x), float(it.y), float(it.z)
            boxes.append(Box(x - sx / 2, y - sy / 2, x + sx / 2, y + sy / 2, z, z + sz, it.kind, it.id))
            cols.append(colour_of(it.colour))
        bbox = np.array([[b.x0, b.y0, b.x1, b.y1] for b in boxes], dtype=float)
        return [
            _Group([boxes[i]], [cols[i]], "item")
            for i in self._visible(bbox, ox, oy, yaw, CAMERA_FOV / 2, far)
        ]
