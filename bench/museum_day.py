"""A museum day (book §6.2: MINERVA's 13 days, 620 tours, > 44 km): the tour guide on the whole
system for `--hours` sim hours with crowds, tours asked for all day, and one random module
killed per sim hour.

    .venv/bin/python bench/museum_day.py [--hours 8] [--seed 1] [--tour-every 480] [--json]

The day is one `rhino run` of a generated scenario (`--print-scenario` shows it): the museum
opens at nine, its visitors follow a schedule (a few in the morning, a crowd at noon, fewer late),
and a visitor asks for a tour every `--tour-every` sim s on average (600: the guide is busy about
two thirds of the day; the day ends once the last tour has) (through `srv/tour` and, one
in four, by mail: SMTP stub -> email server -> language server -> NEW-EMAIL), about a random
topic or any, for four to ten minutes. Beside it `rhino chaos --rate 1/60` kills a random module
about once a sim hour (never the world, the router or the mail stub), and a sampler reads the RSS
of every supervised process (psutil) every few wall seconds.

It prints the tours by how they ended (every tour must end completed | battery | lost |
cancelled, none may hang), the km driven, the plan adaptations, the kills survived and the
modules not back, and per program the RSS growth of every process that lived through at least
half the day (from the end of its first tenth to its end; target <= 10 %).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from longrun import long_run, rss_growth  # noqa: E402
from system import Usage  # noqa: E402

from maps.satd import SatdMap  # noqa: E402

OPEN = 9 * 3600  # the museum opens at nine
VISITORS = [["09:00", 3], ["10:00", 8], ["12:00", 14], ["14:00", 10], ["16:00", 5]]
ENDINGS = ("completed", "battery", "lost", "cancelled")
RSS_TARGET = 0.10


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def clock(seconds: float) -> str:
    s = int(seconds) % 86400
    return f"{s // 3600:02d}:{s % 3600 // 60:02d}"


def day_scenario(hours: float, seed: int, every: float) -> dict[str, Any]:
    """The day: tour requests at random times (exponential gaps of mean `every`)."""
    rng = random.Random(seed)
    topics = sorted({e.topic for e in SatdMap.load("museum").exhibits.values()})
    events: list[dict[str, Any]] = []
    t, horizon = 20.0, hours * 3600.0 - 900.0  # the last request 15 min before closing
    while t < horizon:
        minutes = rng.randint(4, 10)
        topic = rng.choice([None, None, *topics])
        if rng.random() < 0.25:
            about = f" about {topic.replace('-', ' ')}" if topic else ""
            body = f"Please give us a tour{about}, {minutes} minutes."
            sender = f"visitor{len(events) + 1}@museum.local"
            events.append({"at": round(t), "mail": {"from": sender, "subject": "Tour", "body": body}})
        else:
            tour: dict[str, Any] = {"budget_s": 60 * minutes}
            if topic:
                tour["topic"] = topic
            events.append({"at": round(t), "tour": tour})
        t += rng.expovariate(1.0 / every)
    return {
        "name": "museum-day",
        "map": "museum",
        "speed": 20,
        "clock": clock(OPEN),
        "seed": seed,
        "robot": {"pose": [38.2, 12.5, 180]},
        "visitors": {"attracted": 0.2, "schedule": VISITORS},
        "events": events,
        # the day ends once the last tour has ended (at most half an hour after closing)
        "end": {"max_time": hours * 3600.0 + 1800.0, "when": "idle"},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hours", type=float, default=8.0, help="sim hours of the day (default 8)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tour-every", type=float, default=600.0, help="mean sim s between tour requests")
    ap.add_argument("--kills-per-hour", type=float, default=1.0)
    ap.add_argument("--print-scenario", action="store_true", help="print the day's scenario and stop")
    ap.add_argument("--json", action="store_true", help="print only the figures as JSON on stdout")
    args = ap.parse_args()
    if args.hours <= 0 or args.tour_every <= 0 or args.kills_per_hour < 0:
        ap.error("--hours and --tour-every must be > 0, --kills-per-hour >= 0")
    scn = day_scenario(args.hours, args.seed, args.tour_every)
    if args.print_scenario:
        print(yaml.safe_dump(scn, sort_keys=False))
        return 0
    result, killed, sampler, wall = long_run(
        scn, "museum-day", args.kills_per_hour, lambda line: "tour-ended" in line
    )
    report(result, killed, sampler.usage, wall, args.json)
    return 0


def report(
    result: dict[str, Any], killed: dict[str, Any], usage: dict[str, Usage], wall: float, as_json: bool
) -> None:
    """Print the day's figures (a table on stderr, or one JSON object on stdout)."""
    tours = result.get("tours") or []
    events = result.get("events") or []
    ended = {e: sum(1 for t in tours if t.get("ended") == e) for e in ENDINGS}
    undefined = [t["id"] for t in tours if t.get("ended") not in ENDINGS]
    rss = rss_growth(usage)
    worst = max((v["growth"] for v in rss.values()), default=0.0)
    figures = {
        "sim_hours": round(float(result.get("sim_time") or 0) / 3600, 2),
        "wall_s": round(wall, 1),
        "tours": len(tours),
        "ended": ended,
        "not_ended": undefined,
        "km": round(float((result.get("robot") or {}).get("distance") or 0) / 1000, 2),
        "collisions": (result.get("robot") or {}).get("collisions"),
        "plan_adaptations": sum(1 for e in events if e.get("kind") == "plan-adaptation"),
        "relocalizations": sum(1 for e in events if e.get("kind") == "relocalize-start"),
        "kills": killed.get("kills"),
        "kills_survived": killed.get("survived"),
        "not_back": killed.get("not_back"),
        "restarts": (result.get("modules") or {}).get("restarts"),
        "rss": rss,
        "rss_worst_growth": worst,
        "ok": bool(result.get("ok")),
        "error": result.get("error"),
    }
    if as_json:
        print(json.dumps(figures))
        return
    say(f"\nmuseum day: {figures['sim_hours']} sim h in {figures['wall_s']} wall s")
    how = ", ".join(f"{k} {v}" for k, v in ended.items())
    say(f"  tours {len(tours)}: {how}; not ended {undefined}")
    say(f"  {figures['km']} km driven, {figures['collisions']} collisions")
    adaptations, relocs = figures["plan_adaptations"], figures["relocalizations"]
    say(f"  plan adaptations {adaptations}, relocalizations {relocs}")
    say(f"  kills {figures['kills']}, survived {figures['kills_survived']}, not back {figures['not_back']}")
    for name, v in sorted(rss.items()):
        say(f"  {name:<22} RSS {v['from_mb']:7.1f} -> {v['rss_mb']:7.1f} MB ({100 * v['growth']:+.1f} %)")
    verdict = "PASS" if worst <= RSS_TARGET else "MISS"
    say(f"  worst RSS growth {100 * worst:+.1f} % (target <= {100 * RSS_TARGET:.0f} %) {verdict}")


if __name__ == "__main__":
    sys.exit(main())
