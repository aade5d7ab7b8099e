"""The courier's soak (issue #20; the book's Minerva ran 94 h): `--hours` sim hours of deliveries
on the A-wing with a module killed every few sim minutes, and what became of every request and of
every process's memory.

    .venv/bin/python bench/soak.py [--hours 24] [--every 300] [--kills-per-hour 12] [--seed 1] [--json]

The soak is one `rhino run` of a generated scenario (`--print-scenario` shows it): eight items on
the office's desks and tables, and every `--every` sim s on average (exponential gaps) a person
asks for one of them — least recently asked for first, so one delivery is usually done before
its item is asked for again — to be brought to another desk or table; one request in three by
mail through the SMTP stub ("Please deliver the green book from Jan's desk to Michael's desk.",
from the asker's address), the others as internal requests. Requests stop 20 sim min before the
end so the last can end. Beside it `rhino chaos --rate` kills a random module `--kills-per-hour`
times a sim hour (never the world, the router or the mail stub), and a sampler reads the RSS of
every supervised process (psutil) every few wall seconds.

It prints the requests sent, received, delivered, failed (with their reasons), still pending at
the end and lost (sent but never received, or received and never ended: must be 0); the kills
survived and the modules not back; the restarts; and per program the slope of its RSS after
start-up in MB per sim hour (target <= 1). Long soaks run in the background (`nohup`); a campaign
can split one into independent chunks by seed (`--seed`).
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import random
import sys
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from longrun import long_run, rss_slopes, say  # noqa: E402
from system import Sampler  # noqa: E402

from maps.satd import SatdMap  # noqa: E402

ITEMS = [  # id, kind, colour, where it starts
    ("red-letter", "letter", "red", "meeting-table"),
    ("green-book", "book", "green", "librarian-desk"),
    ("blue-book", "book", "blue", "wolfram-desk"),
    ("yellow-letter", "letter", "yellow", "oleg-desk"),
    ("blue-letter", "letter", "blue", "dieter-desk"),
    ("red-book", "book", "red", "hanno-desk"),
    ("green-letter", "letter", "green", "jan-desk"),
    ("yellow-book", "book", "yellow", "michael-desk"),
]
QUIET_END_S = 1200.0  # no request in the last 20 sim minutes
SLOPE_TARGET = 1.0  # MB per sim hour


def phrase(place: str, satd: SatdMap) -> str:
    """How a person names a place in a mail ("Jan's desk", "the meeting table in room A-111")."""
    owner = next((p.name for p in satd.people.values() if p.desk == place), None)
    if owner is not None:
        return "the librarian's desk" if owner == "librarian" else f"{owner.capitalize()}'s desk"
    room = satd.furniture[place].room if place in satd.furniture else None
    return f"the {place.replace('-', ' ')}" + (f" in room {room}" if room else "")


def soak_scenario(hours: float, seed: int, every: float) -> dict[str, Any]:
    satd = SatdMap.load("a-wing")
    x, y, th = satd.robot_start
    rng = random.Random(seed)
    people = sorted(satd.people)
    places = sorted(p for p in satd.furniture if satd.furniture[p].category in ("desk", "table"))
    where = {item: at for item, _, _, at in ITEMS}
    asked = {item: -1.0 for item, *_ in ITEMS}
    events: list[dict[str, Any]] = []
    t, horizon = 10.0, hours * 3600.0 - QUIET_END_S
    while t < horizon:
        item = min(asked, key=lambda i: (asked[i], i))
        _, kind, colour, _ = next(x for x in ITEMS if x[0] == item)
        to = rng.choice([p for p in places if p != where[item]])
        person = rng.choice(people)
        if rng.random() < 1 / 3:
            body = (
                f"Please deliver the {colour} {kind} from {phrase(where[item], satd)} to {phrase(to, satd)}."
            )
            events.append({"at": round(t), "mail": {"from": person, "subject": "Delivery", "body": body}})
        else:
            events.append({"at": round(t), "request": {"item": item, "to": to, "from": person}})
        where[item], asked[item] = to, t
        t += rng.expovariate(1.0 / every)
    return {
        "name": "courier-soak",
        "speed": 20,
        "clock": "08:00",
        "seed": seed,
        "robot": {"pose": [x, y, round(math.degrees(th))]},  # the A-wing's start
        "items": [{"id": i, "kind": k, "color": c, "at": at} for i, k, c, at in ITEMS],
        "events": events,
        "end": {"max_time": hours * 3600.0, "when": "time"},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hours", type=float, default=24.0, help="sim hours (default 24)")
    ap.add_argument("--every", type=float, default=300.0, help="mean sim s between requests (default 300)")
    ap.add_argument("--kills-per-hour", type=float, default=12.0, help="module kills per sim hour (12)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--print-scenario", action="store_true", help="print the soak's scenario and stop")
    ap.add_argument("--json", action="store_true", help="print only the figures as JSON on stdout")
    args = ap.parse_args()
    if args.hours * 3600.0 <= QUIET_END_S or args.every <= 0 or args.kills_per_hour < 0:
        ap.error(f"--hours must exceed {QUIET_END_S / 3600:g}, --every > 0, --kills-per-hour >= 0")
    scn = soak_scenario(args.hours, args.seed, args.every)
    if args.print_scenario:
        print(yaml.safe_dump(scn, sort_keys=False))
        return 0
    result, killed, sampler, wall = long_run(
        scn, "soak", args.kills_per_hour, lambda line: "request-ended" in line
    )
    figures = summarize(scn, result, killed, sampler, wall)
    if args.json:
        print(json.dumps(figures))
    else:
        show(figures)
    return 0


def summarize(
    scn: dict[str, Any], result: dict[str, Any], killed: dict[str, Any], sampler: Sampler, wall: float
) -> dict[str, Any]:
    """The soak's figures; nothing filtered out: a request that did not end in a defined way is
    `lost`, a failure is listed with its reason."""
    sent = len(scn["events"])
    requests = result.get("requests") or []
    by_status = collections.Counter(r.get("status") for r in requests)
    reasons = collections.Counter(r.get("reason") or "?" for r in requests if r.get("status") == "failed")
    sim_time = float(result.get("sim_time") or 0.0)
    speed = sim_time / wall if wall > 0 else 0.0
    slopes = rss_slopes(sampler.usage, speed)
    return {
        "sim_hours": round(sim_time / 3600.0, 2),
        "wall_s": round(wall, 1),
        "achieved_speed": round(speed, 2),
        "sent": sent,
        "received": len(requests),
        "delivered": by_status.get("delivered", 0),
        "failed": by_status.get("failed", 0),
        "failed_reasons": dict(reasons),
        "rejected": by_status.get("rejected", 0),
        "pending": by_status.get("pending", 0),
        "lost": max(0, sent - len(requests)) + by_status.get("pending", 0),
        "kills": killed.get("kills"),
        "kills_survived": killed.get("survived"),
        "not_back": killed.get("not_back"),
        "restarts": (result.get("modules") or {}).get("restarts"),
        "rss_slopes": slopes,
        "rss_worst_slope": max((v["mb_per_sim_hour"] for v in slopes.values()), default=0.0),
        "ok": bool(result.get("ok")),
        "error": result.get("error"),
    }


def show(f: dict[str, Any]) -> None:
    say(f"\nsoak: {f['sim_hours']} sim h in {f['wall_s']} wall s (x{f['achieved_speed']})")
    say(
        f"  requests sent {f['sent']}, received {f['received']}: delivered {f['delivered']}, "
        f"failed {f['failed']} {f['failed_reasons']}, rejected {f['rejected']}, pending {f['pending']}"
    )
    say(f"  lost {f['lost']} (target 0) {'PASS' if f['lost'] == 0 else 'MISS'}")
    say(f"  kills {f['kills']}, survived {f['kills_survived']}, not back {f['not_back']}")
    say(f"  restarts {f['restarts']}")
    for name, v in sorted(f["rss_slopes"].items()):
        say(f"  {name:<22} RSS {v['rss_mb']:7.1f} MB, {v['mb_per_sim_hour']:+.3f} MB per sim hour")
    worst = f["rss_worst_slope"]
    verdict = "PASS" if worst <= SLOPE_TARGET else "MISS"
    say(f"  steepest RSS slope {worst:+.3f} MB per sim hour (target <= {SLOPE_TARGET:g}) {verdict}")


if __name__ == "__main__":
    sys.exit(main())
