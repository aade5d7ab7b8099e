"""Fault injection on the courier: modules killed mid-task, every request still delivered exactly once.

The book's Fig. 1.3 (a) deliveries (red letter A-111 -> A-120, green book A-110 -> A-113) on
the whole system while `rhino chaos` kills modules at random moments, one at a time; the HLI
restarts them, the plans pause and resume, a killed SRC resumes from its journal. The faults
of the email and language servers hit the same deliveries asked for by mail: no mail of the
robot's is lost or sent twice. The restart
latencies (the HLI's fault-detected -> alive again) are printed, not asserted: they depend on
the machine's load.
"""

from __future__ import annotations

import json
import os
import sys
import time

import pytest

from rhino_cli import launch
from tests.integration.faults_support import CourierRun, Pane, robot_x, start_chaos, stop_chaos
from tests.support import ROOT, rhino, wait_until

FIG_1_3_A = ROOT / "scenarios" / "fig-1-3-a.yaml"
FIG_1_3_A_MAIL = ROOT / "scenarios" / "fig-1-3-a-mail.yaml"
SPEED = 20
REQUESTS = {"r1": ("red-letter", "michael-desk"), "r2": ("green-book", "jan-desk")}


MAIL_MODULES = ("email_server", "nl_server")  # their faults are run on the requests by mail


@pytest.fixture()
def courier(request):
    by_mail = request.node.callspec.params.get("module") in MAIL_MODULES
    before = {m["id"] for m in wolframs_mail()}  # the Maildir outlives earlier systems of the session
    run = CourierRun(FIG_1_3_A_MAIL if by_mail else FIG_1_3_A, SPEED)
    run.mail_before = before
    yield run
    run.close()


def wolframs_mail() -> list[dict]:
    res = rhino("mail", "inbox", "wolfram", "--json")
    return json.loads(res.stdout) if res.returncode == 0 else []


def assert_no_mail_lost_or_doubled(run: CourierRun) -> None:
    """The robot's mail to Wolfram (acknowledgements, reports) of this run is in his mailbox once
    each. Maildirs are durable across `rhino up`: the mail of earlier runs is left out."""
    sent = sorted(e.data["subject"] for e in run.events("mail-sent") if "wolfram" in e.data["to"])
    assert len(sent) >= 2  # at least one answer per mailed request

    def inbox() -> list[str]:
        return sorted(m["subject"] for m in wolframs_mail() if m["id"] not in run.mail_before)

    seen: list[list[str]] = [[]]
    try:
        wait_until(
            lambda: (seen.append(inbox()) or seen[-1]) == sent,
            20,
            f"wolfram's mailbox to hold {sent}",
            step=0.5,
        )
    except AssertionError as exc:
        raise AssertionError(f"{exc}; it holds {seen[-1]}") from None


def assert_delivered_exactly_once(run: CourierRun, requests: dict[str, tuple[str, str]]) -> None:
    assert run.delivered() == {rid: 1 for rid in requests}, [(e.t, e.kind, e.data) for e in run.trace]
    assert {item: run.harness.truth["items"][item] for item, _to in requests.values()} == dict(
        requests.values()
    )
    assert run.item_arrivals(dict(requests.values())) == {item: 1 for item, _to in requests.values()}
    assert not run.harness.errors
    final = {r["id"]: r["status"] for r in run.harness.src("requests", [])}
    assert final == {rid: "delivered" for rid in requests}  # the restarted SRC holds each request once


def assert_all_back(run: CourierRun, summary: dict) -> None:
    assert summary["kills"] and summary["survived"] == summary["kills"], summary["stderr"][-2000:]
    states = run.modules()
    assert all(m["state"] == "up" for m in states.values()), states
    downs = {e.data.get("module") for e in run.events("module-down")}
    ups = {e.data.get("module") for e in run.events("module-up")}
    traced = {k["module"] for k in summary["log"]} - {
        "src_agent",
        "hli",
    }  # a dead SRC traces nothing; the HLI is not watched by itself
    assert traced <= downs and traced <= ups, (traced, downs, ups)


def report(summary: dict) -> None:
    for k in summary["log"]:
        print(
            f"FAULT {k['module']:16s} SIG{k['signal']:4s} t={k['t']:7.1f}"
            f"  back after {k['back_after']} s wall, HLI restart latency {k['hli_latency']} s"
        )


@pytest.mark.slow  # ~1 min; the default run keeps the SRC kill below and the HLI's kill tests
def test_fig_1_3_a_survives_kills_of_colli_planner_localization_and_the_src():
    run = CourierRun(FIG_1_3_A, SPEED)
    try:
        chaos = start_chaos(
            "--modules",
            "colli,planner,localization,src_agent",
            "--rate",
            "1.5",
            "--count",
            "4",
            "--seed",
            "7",
        )
        run.wait_delivered(len(REQUESTS), wall=240)
        summary = stop_chaos(chaos)
        report(summary)
        assert_delivered_exactly_once(run, REQUESTS)
        last = max(e.t for e in run.events("deliver"))
        assert (
            summary["kills"] == 4 and sum(k["t"] < last for k in summary["log"]) >= 2
        )  # spread over the deliveries
        assert_all_back(run, summary)
    finally:
        run.close()


@pytest.mark.slow  # ~45 s: a whole delivery; the journal's recovery is unit-tested, the SRC killed
# with the router and supervisord in test_infrastructure_faults (also -m slow)
def test_an_src_killed_while_the_person_answers_knows_on_restart_that_the_letter_was_taken():
    """SIGKILL the SRC the moment Michael hears the unload request: he takes the letter and presses
    the button while no controller listens. The restarted SRC asks with the journaled time of
    its first asking, buttons_server says the press was made, and the red letter counts as
    delivered once — not "nobody-unloaded" with the letter on his desk."""
    run = CourierRun(FIG_1_3_A, SPEED)
    try:

        def asked_to_unload() -> bool:
            return any(
                e["kind"] == "heard"
                and e.get("person") == "michael"
                and (e.get("act") or {}).get("act") == "unload"
                for e in list(run.harness.world_log)
            )

        wait_until(asked_to_unload, 200, "Michael to be asked to take the red letter", step=0.05)
        assert launch.kill("src_agent") == 0
        run.wait_delivered(len(REQUESTS), wall=240)
        assert_delivered_exactly_once(run, REQUESTS)
        unloads = [
            e
            for e in run.harness.world_log
            if e["kind"] == "item-moved" and e["item"] == "red-letter" and e["to"] == "michael-desk"
        ]
        assert len(unloads) == 1 and unloads[0]["by"] == "michael"
        # the restarted SRC's own trace (what `rhino trace` and `rhino run --json` show) still has the
        # run before the kill
        kinds = [e["kind"] for e in run.harness.src("trace", [])]
        assert kinds.count("pickup") == 2 and kinds.count("request-received") == 2 and "recovered" in kinds
    finally:
        run.close()


@pytest.mark.slow  # one system per module: ~1 min each
@pytest.mark.parametrize(
    "module, sig",
    [
        (m, "KILL")
        for m in (
            "colli",
            "planner",
            "localization",
            "door_estimator",
            "laser_server",
            "base_server",
            "map_server",
            "email_server",
            "nl_server",
            "src_agent",
        )
    ]
    + [("colli", "STOP")],
)
def test_fig_1_3_a_survives_a_fault_of(courier, module, sig):
    seed = sum(map(ord, module + sig))  # a different random moment for each module
    chaos = start_chaos(
        "--modules", module, "--signal", sig, "--rate", "0.6", "--count", "1", "--seed", str(seed)
    )
    courier.wait_delivered(len(REQUESTS), wall=240)
    summary = stop_chaos(chaos)
    report(summary)
    assert_delivered_exactly_once(courier, REQUESTS)
    assert summary["kills"] == 1 and summary["log"][0]["t"] < max(
        e.t for e in courier.events("deliver")
    )  # mid-task
    assert_all_back(courier, summary)
    if module in MAIL_MODULES:
        assert_no_mail_lost_or_doubled(courier)


SOAK_WALL = float(
    os.environ.get("RHINO_SOAK_WALL", "900")
)  # wall s for the 30 sim min (chaos on a loaded 2-core machine: ~x5)


@pytest.mark.slow  # 30 sim minutes: 3 to 8 min wall, depending on the machine's load
@pytest.mark.timeout(SOAK_WALL + 300)  # the soak's own bound, and the summary and teardown after it
def test_chaos_for_30_sim_minutes_loses_and_duplicates_no_request_and_the_console_stays_up():
    run = CourierRun(ROOT / "scenarios" / "chaos-30min.yaml", speed=10)
    pane = Pane([sys.executable, "-m", "rhino_cli.main", "console"])
    requests = {f"r{i + 1}": (e.action.item, e.action.to) for i, e in enumerate(run.scenario.events)}
    try:
        chaos = start_chaos(
            "--rate",
            "3",
            "--duration",
            str(run.scenario.end.max_time - run.harness.sim_time() - 20),
            "--seed",
            "30",
        )
        screens, t0 = [], time.monotonic()
        while run.harness.sim_time() < run.scenario.end.max_time and time.monotonic() - t0 < SOAK_WALL:
            time.sleep(5.0)
            screens.append(pane.capture())
            assert pane.alive(), screens[-2:]
        summary = stop_chaos(chaos, timeout=30 if run.harness.sim_time() >= run.scenario.end.max_time else 1)
        slowest = [
            (k["module"], k["back_after"])
            for k in sorted(summary["log"], key=lambda k: k["back_after"] or 99)[-3:]
        ]
        print(
            f"CHAOS {summary['kills']} kills, {summary['survived']} survived; "
            f"back after {summary['back_after']}, HLI restart latency {summary['hli_restart_latency']}; "
            f"delivered {sorted(run.delivered().items())} by sim "
            f"t={run.harness.sim_time():.0f} in {time.monotonic() - t0:.0f} s wall; slowest: {slowest}"
        )
        assert run.harness.sim_time() >= run.scenario.end.max_time, (
            f"30 sim min did not pass in {SOAK_WALL:.0f} s wall"
        )
        assert_delivered_exactly_once(run, requests)
        assert summary["kills"] >= 45  # one about every 20 sim s, unless the last victim is slow to come back
        assert_all_back(run, summary)
        assert (
            len({robot_x(s) for s in screens} - {None}) >= 10 and len(set(screens[-6:])) >= 2
        )  # it followed the robot, and still draws
    finally:
        pane.close()
        run.close()
