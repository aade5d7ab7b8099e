"""Draw the museum map (docs/img/museum-map.png) from `SatdMap`, as docs/museum.md shows it.

Run: .venv/bin/python bench/draw_museum.py [--map museum] [--out docs/img/museum-map.png]
Walls, doorways, pillars, rope barriers (in another colour: the lasers do not see them), the
exhibits' plinths coloured by topic and numbered in map order, their presentation poses as
arrows, the charger, the central area and the robot's start.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from maps.satd import SatdMap

ROOT = Path(__file__).resolve().parent.parent
TOPIC_COLOURS = ("tab:brown", "tab:orange", "tab:blue", "tab:green", "tab:purple", "tab:olive", "tab:cyan")


def draw(satd: SatdMap, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    fig, ax = plt.subplots(figsize=(13, 8.6))
    for b in satd.walls:
        ax.add_patch(Rectangle((b.x0, b.y0), b.x1 - b.x0, b.y1 - b.y0, color="black", lw=0))
    for d in satd.doors.values():
        g = d.doorway
        ax.add_patch(Rectangle((g.x0, g.y0), g.x1 - g.x0, g.y1 - g.y0, color="peru", lw=0))
    for r in satd.rooms.values():
        x = r.region.x0 + 0.25 * (r.region.x1 - r.region.x0)
        ax.text(x, r.region.y0 + 1.2, r.name, ha="center", fontsize=11, color="dimgrey", weight="bold")
    ax.text(
        satd.hallway.centre[0],
        satd.hallway.y1 - 2.2,
        satd.hallway.name,
        ha="center",
        fontsize=11,
        color="dimgrey",
        weight="bold",
    )
    for b in satd.boxes():
        if b.kind == "pillar":
            ax.add_patch(Rectangle((b.x0, b.y0), b.x1 - b.x0, b.y1 - b.y0, color="dimgrey", lw=0))
        elif b.kind == "barrier":
            ax.add_patch(
                Rectangle((b.x0, b.y0), b.x1 - b.x0, b.y1 - b.y0, color="crimson", lw=1.5, ec="crimson")
            )
    topics = list(dict.fromkeys(e.topic for e in satd.exhibits.values()))
    colour = {t: TOPIC_COLOURS[i % len(TOPIC_COLOURS)] for i, t in enumerate(topics)}
    for k, e in enumerate(satd.exhibits.values(), start=1):
        x0, y0, x1, y1 = e.footprint()
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color=colour[e.topic], alpha=0.85, lw=0))
        ax.text(*e.pose, str(k), ha="center", va="center", fontsize=8, color="white", weight="bold")
        px, py, th = e.presentation
        ax.annotate(
            "",
            xy=(px + 0.8 * math.cos(th), py + 0.8 * math.sin(th)),
            xytext=(px, py),
            arrowprops={"arrowstyle": "-|>", "color": colour[e.topic], "lw": 1.4},
        )
        ax.plot(px, py, "o", ms=3, color=colour[e.topic])
    for p in satd.places.values():
        marker, c = ("P", "tab:green") if p.role == "charger" else ("*", "tab:red")
        ax.plot(p.pose[0], p.pose[1], marker, ms=13, color=c, zorder=5)
        ax.annotate(
            p.name, p.pose[:2], xytext=(0, -15), textcoords="offset points", ha="center", fontsize=9, color=c
        )
    sx, sy, sth = satd.robot_start
    ax.plot(sx, sy, "o", ms=9, mfc="none", mec="black")
    ax.annotate("start", (sx, sy), xytext=(-28, 4), textcoords="offset points", fontsize=8)
    handles = [Patch(color=colour[t], label=t) for t in topics] + [
        Patch(color="dimgrey", label="pillar (all sensors)"),
        Patch(color="crimson", label="rope barrier, z 0.80-0.95 m (sonars only)"),
        Patch(color="peru", label="doorway (door open)"),
        Line2D([], [], color="grey", marker=r"$\rightarrow$", ls="none", ms=12, label="presentation pose"),
    ]
    ax.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.07), ncols=5, fontsize=9, frameon=False
    )
    bx0, by0, bx1, by1 = satd.bounds
    ax.set_xlim(bx0 - 0.3, bx1 + 0.3)
    ax.set_ylim(by0 - 0.3, by1 + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    width, depth = bx1 - bx0, by1 - by0
    ax.set_title(
        f"The museum ({width:.0f} x {depth:.0f} m): {len(satd.exhibits)} exhibits, numbered in map order; "
        f"{len(satd.tour_pairs)} tour pairs"
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="museum")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "museum-map.png")
    args = ap.parse_args()
    draw(SatdMap.load(args.map), args.out)


if __name__ == "__main__":
    main()
