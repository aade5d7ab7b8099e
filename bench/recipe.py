"""Recipe benchmark: latency, throughput and copies of image processing over the bus, on one core.

Run from the repository root: `python bench/recipe.py [--seconds S] [--frames N]`.

Real processes — a zenoh router, the capture server and the processing server it starts — all
pinned with this process to one CPU. The camera is a stand-in in this process answering
`rhino/camera_server/srv/grab` with frames `world.camera.CameraRenderer` drew beforehand of
wolfram-shelf in A-111 (so that rendering does not count). Figures:

* grab -> result latency of a Canny pipeline on 240 x 320 colour frames (GRAB-IMAGE, then
  PROCESS-IMAGE canny), p50 / p95;
* sustained frames per second of the pipeline grab -> ROI -> Canny -> lines, one frame after
  the other (target >= 15);
* bytes copied per frame on the way from the camera reply to the processing server's operator
  (the capture server's one write into shared memory; the processing server maps it) — target
  at most one frame's bytes;
* the IP-EXAMPLE plan run over and over by the RPL interpreter through the SRC's Recipe process
  modules (frames per second and grab -> edge image time of the plan, target >= 15 fps);
* the vision tasks: shelf recognition from 20 A-111 viewpoints with a pose estimate off by
  σ = 10 cm, 10 cm, 3° (images from the true pose), the letter colour check at a known
  position, and the courier's check of the letters on a desk (position unknown).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import socket  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from maps.satd import SatdMap  # noqa: E402
from modules.recipe.tasks.furniture import recognize_furniture  # noqa: E402
from modules.recipe.tasks.letter import check_letter_colour  # noqa: E402
from world.camera import CameraRenderer, CameraView, ItemView  # noqa: E402

SIZE = (240, 320)
TARGET_P50_MS, TARGET_P95_MS = 15.0, 30.0
TARGET_FPS = 15.0
TARGET_COPIES = 1.0  # frames' worth of bytes copied per frame
SIGMA = (0.10, 0.10, math.radians(3.0))


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *args], cwd=ROOT, stdout=subprocess.DEVNULL)


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(3)
        except subprocess.TimeoutExpired:
            proc.kill()


def bus_figures(seconds: float, frames: int) -> list[bool]:
    import threading

    from tcx import keys
    from tcx.bus import Bus
    from tcx.loop import EventLoop
    from tcx.messages import Status

    satd = SatdMap.load("a-wing")
    renderer = CameraRenderer(satd, seed=0)
    doors = {n: math.pi / 2 for n in satd.doors}
    view = CameraView(9.6, 16.2, math.atan2(0.8, 2.53))
    pool = [
        renderer.render(view, doors, [], [], size=SIZE, light=light).tobytes()
        for light in (0.8, 0.9, 1.0, 1.1, 1.2)
    ]
    n = [0]

    def grab(args: dict) -> dict:
        n[0] += 1
        return {
            "id": n[0],
            "t": 0.05 * n[0],
            "width": SIZE[1],
            "height": SIZE[0],
            "channels": 3,
            "data": pool[n[0] % len(pool)],
            "pan": 0.0,
            "tilt": 0.0,
        }

    router = start("-m", "tcx.router")
    time.sleep(0.3)
    bus = Bus("bench-recipe", EventLoop("bench-recipe"))
    loop_thread = threading.Thread(target=bus.loop.run, daemon=True)
    loop_thread.start()
    bus.serve(keys.srv("camera_server", "grab"), grab)
    beats: dict[str, dict] = {}
    bus.subscribe(keys.status("recipe_ip1"), Status, lambda m, _k: beats.__setitem__(m.name, m.info or {}))
    capture = start("-m", "modules.recipe.capture", "--set", "servers=[ip1]")

    def call(service: str, args: dict) -> dict:
        reply = bus.call(keys.srv("recipe", service), args, timeout=10.0)
        if not reply.ok:
            raise RuntimeError(f"{service}: {reply.error}")
        return reply.data

    try:
        t0 = time.monotonic()
        while True:
            try:
                cfg = call("config", {})
                if cfg["servers"]["ip1"]["dispatch"]["state"] == "ready":
                    break
            except Exception:  # not up yet
                pass
            if time.monotonic() - t0 > 20:
                raise RuntimeError("recipe did not come up")
            time.sleep(0.1)
        for m in ("edges", "lines"):
            call("load_module", {"module": m})
        for _ in range(20):  # warm-up
            call("process", {"image": call("grab", {})["image"], "operator": "canny"})

        lat = []
        for _ in range(frames):
            t = time.perf_counter()
            image = call("grab", {"width": SIZE[1], "height": SIZE[0], "colour": True})["image"]
            call("process", {"image": image, "operator": "canny"})
            lat.append(1000 * (time.perf_counter() - t))
        p50, p95 = np.percentile(lat, [50, 95])
        ok_lat = p50 <= TARGET_P50_MS and p95 <= TARGET_P95_MS
        print(
            f"grab -> canny result, {SIZE[0]}x{SIZE[1]} colour: "
            f"p50 {p50:.1f} ms, p95 {p95:.1f} ms over {frames} frames "
            f"(target p50 <= {TARGET_P50_MS:.0f}, p95 <= {TARGET_P95_MS:.0f} ms) {verdict(ok_lat)}"
        )

        before = call("config", {})["copies"]
        count, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            image = call("grab", {"width": SIZE[1], "height": SIZE[0], "colour": True})["image"]
            roi = call("roi", {"image": image, "x": 40, "y": 10, "w": 260, "h": 220})["roi"]
            edges = call("process", {"roi": roi, "operator": "canny"})
            call("process", {"roi": edges["roi"], "operator": "lines", "params": {"min_length": 40}})
            count += 1
        fps = count / (time.perf_counter() - t0)
        print(
            f"grab -> ROI -> canny -> lines, sustained on one core: {fps:.1f} frames/s over {count} frames "
            f"(target >= {TARGET_FPS:.0f}) {verdict(fps >= TARGET_FPS)}"
        )

        time.sleep(1.2)  # one more heartbeat of ip1 with its counters
        after = call("config", {})["copies"]
        frames_in = after["frames"] - before["frames"]
        frame_bytes = SIZE[0] * SIZE[1] * 3
        capture_bytes = (after["bytes"] - before["bytes"]) / max(frames_in, 1)
        info = beats.get("recipe_ip1", {})
        proc_copied = info.get("copied_bytes", 0) / max(info.get("results", 1), 1)
        per_frame = (capture_bytes + proc_copied) / frame_bytes
        print(
            f"bytes copied per frame, camera reply -> operator: {capture_bytes:.0f} B into "
            f"shared memory (capture server) + {proc_copied:.0f} B (processing server: "
            f"frames mapped, {info.get('mapped_bytes', 0) / 1e6:.0f} MB read in place) "
            f"= {per_frame:.2f} frame (target <= {TARGET_COPIES:.0f}) {verdict(per_frame <= TARGET_COPIES)}"
        )
        print(
            "    (below Recipe, the bus transport of the camera reply copies too: "
            "zenoh payload -> bytes, msgpack -> bytes)"
        )
        ok_plan = plan_figures(bus, seconds)
        return [ok_lat, fps >= TARGET_FPS, per_frame <= TARGET_COPIES, ok_plan]
    finally:
        stop(capture)
        bus.loop.stop()
        loop_thread.join(1.0)
        bus.close()
        stop(router)


def plan_figures(bus, seconds: float) -> bool:
    """The same work as the SRC does it: the IP-EXAMPLE plan (GRAB-IMAGE, then the pipeline
    CREATE-ROI -> Canny) run again and again by the RPL interpreter on wall time, through the
    Recipe process modules and the fluents the plan creates for them."""
    import threading

    from src_agent.binding.vision import vision_process_modules
    from src_agent.rpl import Interpreter, RealtimeClock, loop, prim, seq, with_local_fluents
    from src_agent.vision.plans import grab, ip_example, load_modules

    ip = Interpreter(RealtimeClock())
    ip.fluent("img-out", False)
    for pm in vision_process_modules(bus):
        ip.register_process_module(pm)
    frames: list[float] = []
    ip.register_primitive("FRAME-DONE", lambda ctx: frames.append(time.perf_counter()))
    ip.run_until_complete(load_modules("roi", "edges"), timeout=20.0)
    task = ip.spawn(
        with_local_fluents(
            [("img-in", False), ("grab-done-fl", False)],
            loop(seq(grab("img-in", "grab-done-fl"), ip_example(), prim("FRAME-DONE"))),
        )
    )
    runner = threading.Thread(target=lambda: ip.run_until_complete(task, timeout=seconds + 1.0))
    t0 = time.perf_counter()
    runner.start()
    runner.join(seconds + 10.0)
    steady = [t for t in frames if t - t0 > 0.5]
    lat = np.diff(steady) * 1000 if len(steady) > 2 else np.array([float("nan")])
    fps = (len(steady) - 1) / (steady[-1] - steady[0]) if len(steady) > 2 else 0.0
    print(
        f"IP-EXAMPLE as a plan (GRAB-IMAGE, CREATE-ROI, Canny; interpreter + process modules): "
        f"{fps:.1f} frames/s, grab -> edge image p50 {np.median(lat):.1f} ms, "
        f"p95 {np.percentile(lat, 95):.1f} ms "
        f"over {len(steady)} frames (target >= {TARGET_FPS:.0f} fps) {verdict(fps >= TARGET_FPS)}"
    )
    return fps >= TARGET_FPS


def vision_figures() -> list[bool]:
    satd = SatdMap.load("a-wing")
    renderer = CameraRenderer(satd, seed=1)
    doors = {n: math.pi / 2 for n in satd.doors}
    rng = np.random.default_rng(0)
    rows, t_rec = [], []
    while len(rows) < 20:
        x, y = rng.uniform(9.0, 10.3), rng.uniform(14.5, 19.5)
        if any(
            a - 0.3 < x < c + 0.3 and b - 0.3 < y < d + 0.3
            for a, b, c, d in (satd.furniture[f].footprint() for f in ("meeting-table", "wolfram-desk"))
        ):
            continue
        true = (x, y, math.atan2(17.0 - y, 12.13 - x) + rng.normal(0, math.radians(8)))
        tilt = float(rng.uniform(-0.05, 0.15))
        est = tuple(np.array(true) + rng.normal(0, 1, 3) * SIGMA)
        img = renderer.render(CameraView(*true, 0.0, tilt), doors, [], [], light=float(rng.uniform(0.7, 1.3)))
        t = time.perf_counter()
        r = recognize_furniture(img, satd, "wolfram-shelf", est, SIGMA, 0.0, tilt)
        t_rec.append(1000 * (time.perf_counter() - t))
        rows.append((true, est, r))
    hits = [(t, e, r) for t, e, r in rows if r.recognized]

    def pos(a, b):
        return math.hypot(a[0] - b[0], a[1] - b[1])

    def head(a, b):
        return abs(math.degrees(math.remainder(a[2] - b[2], 2 * math.pi)))

    rate = len(hits) / len(rows)
    eb, ea = np.mean([pos(t, e) for t, e, _ in hits]), np.mean([pos(t, r.pose) for t, _, r in hits])
    hb, ha = np.mean([head(t, e) for t, e, _ in hits]), np.mean([head(t, r.pose) for t, _, r in hits])
    ok_shelf = rate >= 0.85 and ea < 0.6 * eb and ha < 0.5 * hb
    print(
        "shelf recognition, 20 viewpoints in A-111, estimate off by sigma 10 cm / 3 deg: recognized "
        f"{rate:.0%}; position error {100 * eb:.1f} -> {100 * ea:.1f} cm, heading error {hb:.2f} -> {ha:.2f} "
        f"deg (means); {np.median(t_rec):.0f} ms each (target >= 85 %, errors reduced) {verdict(ok_shelf)}"
    )
    right = total = 0
    for desk in (f for f in satd.furniture.values() if f.category == "desk"):
        ax, ay, ath = desk.approach_pose(satd.approach_distance)
        x0, y0, x1, y1 = desk.footprint()
        for colour in ("red", "yellow", "green", "blue"):
            for light in (0.7, 0.85, 1.0, 1.15, 1.3):
                lx, ly = rng.uniform(x0 + 0.2, x1 - 0.2), rng.uniform(y0 + 0.15, y1 - 0.15)
                true = (ax, ay, math.atan2(ly - ay, lx - ax))
                est = tuple(np.array(true) + rng.normal(0, 1, 3) * SIGMA)
                img = renderer.render(
                    CameraView(*true, 0.0, -0.5),
                    doors,
                    [ItemView("l", "letter", colour, lx, ly, desk.size[2])],
                    [],
                    light=light,
                )
                right += (
                    check_letter_colour(img, (lx, ly, desk.size[2]), est, SIGMA, 0.0, -0.5).colour == colour
                )
                total += 1
    print(
        f"letter colour check, 8 desks x 4 colours x light 0.7..1.3: {right}/{total} right "
        f"({right / total:.1%}; target >= 95 %) {verdict(right / total >= 0.95)}"
    )
    ok_desk = desk_letter_figures(satd, renderer, doors, rng)
    return [ok_shelf, right / total >= 0.95, ok_desk]


def desk_letter_figures(
    satd: SatdMap, renderer: CameraRenderer, doors: dict, rng: np.random.Generator
) -> bool:
    """The courier's check before loading (CHECK-LETTER-COLOUR): where on the desk the letter
    lies is not known, the owner sits behind the desk; the verdict for the colour asked for and
    for each other colour must be right."""
    from modules.recipe.tasks.letter import letters_on_desk
    from world.camera import PersonView
    from world.people import seat_for

    owners = {p.desk: p.name for p in satd.people.values()}
    right = total = 0
    for desk in (f for f in satd.furniture.values() if f.category in ("desk", "table")):
        ax, ay, ath = desk.approach_pose(satd.approach_distance)
        cx, cy, th = desk.pose
        fwd = desk.size[1] / 2 - 0.15
        people = (
            [PersonView(owners[desk.name], *seat_for(satd, desk.name, set()))] if desk.name in owners else []
        )
        for colour in ("red", "yellow", "green", "blue"):
            for light in (0.7, 1.0, 1.3):
                lateral = rng.uniform(-0.25, 0.25)
                lx, ly = (
                    cx + fwd * math.cos(th) - lateral * math.sin(th),
                    cy + fwd * math.sin(th) + lateral * math.cos(th),
                )
                true = (ax + rng.normal(0, 0.05), ay + rng.normal(0, 0.05), ath + rng.normal(0, 0.03))
                est = tuple(np.array(true) + rng.normal(0, 1, 3) * SIGMA)
                img = renderer.render(
                    CameraView(*true, 0.0, -0.5),
                    doors,
                    [ItemView("l", "letter", colour, lx, ly, desk.size[2])],
                    people,
                    light=light,
                )
                right += letters_on_desk(img, desk, est, SIGMA, 0.0, -0.5).colours == [colour]
                total += 1
    print(
        f"letter on a desk, position unknown, owner behind it, light 0.7..1.3: {right}/{total} right "
        f"({right / total:.1%}; target >= 95 %) {verdict(right / total >= 0.95)}"
    )
    return right / total >= 0.95


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="duration of the throughput run")
    ap.add_argument("--frames", type=int, default=300, help="frames for the latency figures")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # children inherit the one core
    os.environ.update({"RHINO_ROUTER": f"tcp/127.0.0.1:{free_port()}", "RHINO_CLOCK": "wall"})
    os.environ.setdefault("RHINO_LOG_LEVEL", "WARNING")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"one core of {os.cpu_count()} (load average {load:.1f}: "
        "other processes on the machine compete for it)"
    )
    results = bus_figures(args.seconds, args.frames) + vision_figures()
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())
