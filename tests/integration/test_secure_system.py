"""The whole system on the secure bus (`rhino up --secure`, issue #20; docs/security.md): every
module in client mode with its host's certificate, the router on TLS with mutual TLS, passwords
and the role table's access control. The hostile effects an open bus allowed are tried again by
clients that hold no certificate, the operator's or the station's, against the real system; the
robot's true pose (the world's ground truth, read as the station) shows whether one got through.
Certificates are made at test time (`rhino certs init`)."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
import zenoh

from tcx import keys, topics
from tcx.codec import decode, encode
from tcx.messages import Call, Email, ModuleConfig, Status, Truth, Velocity
from tests.support import free_port, rhino, wait_until

SPEED = 20.0
SCENARIO = {  # the robot parked (where an idle courier stays), the red letter in A-111, nothing asked yet
    "name": "secure-courier",
    "speed": SPEED,
    "clock": "12:00",
    "seed": 3,
    "robot": {"pose": [28.5, 10.6, 180]},
    "items": [{"id": "red-letter", "kind": "letter", "color": "red", "at": "meeting-table"}],
}


class SecureSystem:
    def __init__(self, tmp: Path) -> None:
        port = free_port()
        self.run = tmp / "run"
        self.env = {
            "RHINO_DATA_DIR": str(tmp / "data"),
            "RHINO_RUN_DIR": str(self.run),
            "RHINO_ROUTER": f"tcp/127.0.0.1:{port}",
            "RHINO_SMTP_PORT": str(free_port()),
        }
        self.endpoint = f"tls/127.0.0.1:{port}"
        self.sessions: list[zenoh.Session] = []

    def session(self, role: str | None) -> zenoh.Session:
        """A client of `role` with the deployment's own configuration (its certificate, key and
        password), or, for None, what any local process can open: an open-bus peer."""
        if role is None:
            cfg = zenoh.Config()
            cfg.insert_json5("mode", '"peer"')
            cfg.insert_json5("scouting/multicast/enabled", "false")
            cfg.insert_json5("connect/endpoints", json.dumps([f"tcp/{self.endpoint[4:]}"]))
        else:
            cfg = zenoh.Config.from_file(str(self.run / "zenoh" / f"{role}.json5"))
        s = zenoh.open(cfg)
        self.sessions.append(s)
        return s

    def close(self) -> None:
        for s in reversed(self.sessions):
            s.close()


@pytest.fixture(scope="module")
def secure(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SecureSystem]:
    tmp = tmp_path_factory.mktemp("secure")
    system = SecureSystem(tmp)
    scenario = tmp / "secure-courier.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO))
    made = rhino("certs", "init", env=system.env)
    assert made.returncode == 0, made.stderr
    up = rhino("up", "--secure", "--scenario", str(scenario), "--timeout", "60", env=system.env, timeout=90)
    if up.returncode != 0:
        rhino("down", env=system.env)
        pytest.fail(f"rhino up --secure failed:\n{up.stderr[-3000:]}")
    truth = TruePose(system.session("station"))
    system.truth = truth  # type: ignore[attr-defined]
    wait_until(lambda: truth.pose is not None, 20, "the world's ground truth on the station's session")
    yield system
    system.close()
    down = rhino("down", env=system.env)
    assert down.returncode == 0, down.stderr


class TruePose:
    """The robot's true pose as the world publishes it (ground truth)."""

    def __init__(self, station: zenoh.Session) -> None:
        self.pose: list[float] | None = None
        self._sub = station.declare_subscriber(keys.WORLD_TRUTH, self._take)

    def _take(self, sample: zenoh.Sample) -> None:
        self.pose = decode(sample.payload.to_bytes(), Truth).data["pose"]

    def settled(self, timeout: float = 30.0) -> list[float]:
        """The pose once the robot stands still (two readings half a wall second apart)."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            first = list(self.pose or [])
            time.sleep(0.5)
            if first and moved(first, list(self.pose or first)) < 0.005:
                return first
        raise AssertionError(f"the robot did not stand still within {timeout} s")


class Inbox:
    """Everything a session receives under `key`."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.keys: list[str] = []
        self.payloads: list[bytes] = []
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(key, self._take)

    def _take(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.keys.append(str(sample.key_expr))
            self.payloads.append(sample.payload.to_bytes())


def drive(session: zenoh.Session, seconds: float = 1.5) -> None:
    """Command the base at 0.5 m/s, 20°/s for `seconds` wall s (15-30 sim s), both ways in: the
    emulated motors' key and the base server's velocity topic."""
    cmd = encode(Velocity(v=0.5, w=0.35))
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        session.put(keys.HW_BASE_CMD, cmd)
        session.put(topics.CMD_VEL.key, cmd)
        time.sleep(0.05)


def moved(before: list[float], after: list[float]) -> float:
    return max(abs(after[0] - before[0]), abs(after[1] - before[1])) + abs(after[2] - before[2]) / 90.0


def ask(session: zenoh.Session, key: str, args: dict[str, Any], timeout: float = 1.5) -> list[Any]:
    """The replies a query gets (none: nobody was allowed to answer it)."""
    return list(session.get(key, payload=encode(Call(args=args)), timeout=timeout))


def test_status_shows_every_module_alive_on_the_secure_bus_with_its_host(secure: SecureSystem) -> None:
    res = rhino("status", "--json", env=secure.env)
    assert res.returncode == 0, res.stderr
    st = json.loads(res.stdout)
    assert st["secure"] == secure.endpoint
    assert [m["name"] for m in st["modules"] if not m["alive"]] == []
    host = {m["name"]: m["host"] for m in st["modules"]}
    assert host["base_server"] == host["colli"] == host["world"] == "robot"
    assert host["src_agent"] == host["email_server"] == host["map_server"] == "station"
    assert "station" in rhino("status", env=secure.env).stdout  # the table shows the hosts too


def test_a_process_without_a_certificate_receives_nothing_and_cannot_drive_the_base(
    secure: SecureSystem,
) -> None:
    before = secure.truth.settled()  # type: ignore[attr-defined]
    anonymous = secure.session(None)
    inbox = Inbox(secure.session(None), "rhino/**")  # another session: not its own puts
    drive(anonymous)
    replies = ask(anonymous, keys.srv("world", "pause"), {"paused": True})
    time.sleep(0.5)
    assert inbox.keys == [] and replies == []
    assert moved(before, secure.truth.settled()) < 0.02  # type: ignore[attr-defined]


def test_the_operator_cannot_drive_the_base_set_the_pose_or_mail_as_the_robot(secure: SecureSystem) -> None:
    before = secure.truth.settled()  # type: ignore[attr-defined]
    operator = secure.session("operator")
    drive(operator)
    assert ask(operator, keys.srv("localization", "set_pose"), {"x": 5.0, "y": 5.0, "theta": 0.0}) == []
    assert ask(operator, keys.srv("email_server", "send"), {"to": "michael", "body": "hi"}) == []
    assert ask(operator, keys.srv("colli", "stop"), {}) == []
    time.sleep(0.5)
    assert moved(before, secure.truth.settled()) < 0.02  # type: ignore[attr-defined]


def test_the_operator_watches_the_pose_but_never_the_ground_truth(secure: SecureSystem) -> None:
    operator = secure.session("operator")
    pose, truth = Inbox(operator, topics.POSE.key), Inbox(operator, "rhino/world/**")
    wait_until(lambda: pose.keys, 10, "the localization's pose on the operator's session")
    time.sleep(1.0)  # the world publishes its truth several times a second
    assert not any(k.startswith(keys.WORLD_TRUTH) for k in truth.keys)


def test_forged_mail_heartbeats_and_configurations_of_the_operator_reach_no_module(
    secure: SecureSystem,
) -> None:
    station, operator = secure.session("station"), secure.session("operator")
    mail, beats, configs = (
        Inbox(station, topics.MAIL.key),
        Inbox(station, topics.STATUS.of("colli").key),
        Inbox(station, topics.CONFIG.of("localization").key),
    )
    wait_until(lambda: beats.keys, 5, "colli's own heartbeat")
    forged = {
        topics.MAIL.key: Email(
            id="x", sender="wolfram@a-wing.local", to="rhino", date="", subject="", body="x"
        ),
        topics.STATUS.of("colli").key: Status(
            name="colli", seq=10**6, state="running", pid=1, lag=0.0, uptime=1.0
        ),
        topics.CONFIG.of("localization").key: ModuleConfig(module="localization", config={"x": 1}),
    }
    for _ in range(5):
        for key, msg in forged.items():
            operator.put(key, encode(msg))
        time.sleep(0.1)
    time.sleep(0.5)
    received = mail.payloads + beats.payloads + configs.payloads  # the modules' own: colli's heartbeats
    assert not set(map(encode, forged.values())) & set(received)
    assert beats.payloads  # the station does hear colli's own


def test_the_station_cannot_drive_the_base_directly_and_the_robot_can(secure: SecureSystem) -> None:
    before = secure.truth.settled()  # type: ignore[attr-defined]
    drive(secure.session("station"), 1.0)
    time.sleep(0.5)
    assert moved(before, secure.truth.settled()) < 0.02  # type: ignore[attr-defined]
    # the same commands from the robot's own host reach the motors: the probe above can fail
    robot = secure.session("robot")
    drive(robot, 1.0)
    wait_until(lambda: moved(before, secure.truth.settled()) > 0.2, 10, "the robot driven by the robot host")  # type: ignore[attr-defined]
    robot.put(keys.HW_BASE_CMD, encode(Velocity(v=0.0, w=0.0)))


@pytest.mark.slow  # ~1-2 min: a whole delivery; the refusals above are the default run's
def test_a_job_mailed_by_a_person_is_acknowledged_and_delivered_on_the_secure_bus(
    secure: SecureSystem,
) -> None:
    body = (
        "Could you please put the red letter on the meeting table in room A-111"
        " on Michael's desk in room A-120."
    )
    sent = rhino("mail", "send", "--from", "wolfram", "--subject", "Delivery", body, env=secure.env)
    assert sent.returncode == 0, sent.stderr

    def replies() -> list[str]:
        res = rhino("mail", "inbox", "wolfram", "--json", env=secure.env)
        return [m["body"] for m in json.loads(res.stdout)] if res.returncode == 0 else []

    done = wait_until(
        lambda: [b for b in replies() if b.startswith("I have delivered")], 180, "the robot's mail", step=2.0
    )
    assert done[0].startswith("I have delivered the red letter to Michael's desk")
    assert any(b.startswith("I will deliver the red letter") for b in replies())


def test_the_mail_stub_and_supervisord_are_reachable_only_from_this_machine_and_this_user(
    secure: SecureSystem,
) -> None:
    """Beside the bus: the SMTP stub listens on 127.0.0.1 only and takes mail only for the local
    domain; supervisord's control socket is a unix socket only its user may use."""
    import smtplib
    import socket
    import stat

    port = int(secure.env["RHINO_SMTP_PORT"])
    with pytest.raises(OSError), socket.create_connection(("127.0.0.2", port), timeout=2.0):
        pass  # another loopback address: nobody listens there
    with smtplib.SMTP("127.0.0.1", port, timeout=5.0) as smtp:
        smtp.ehlo()
        smtp.mail("wolfram@a-wing.local")
        code, _ = smtp.rcpt("someone@example.com")
        assert code == 550  # no relay
    sock = secure.run / "supervisor.sock"
    assert stat.S_ISSOCK(sock.stat().st_mode) and stat.S_IMODE(sock.stat().st_mode) & 0o077 == 0
    assert stat.S_IMODE(secure.run.stat().st_mode) == 0o700
