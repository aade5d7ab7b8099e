"""The authenticated, authorised bus on real zenoh (issue #20, docs/security.md).

A real zenoh router (in this process, `zenoh.open(router_config(...))`) listens on a free TLS
port of 127.0.0.1 with certificates made for the test; real client sessions connect to it.
Positive cases wait for zenoh's matching status; a negative case waits for a legitimate
control message sent after the refused one, plus a short bounded wait.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh

from tcx import certs, keys
from tcx.security import client_config, router_config
from tests.support import free_port, wait_until

SETTLE = 0.3  # s a refused message gets to arrive anyway, after the control message arrived
ROUTE = 3.0  # s at most for a route that must come up
HW_CMD = keys.HW_BASE_CMD
POSE = "rhino/localization/pose"
PASSWORDS = {"robot-host": "r0b0t-pw", "station-host": "st4tion-pw", "alice": "0perator-pw"}


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Path:
    where = tmp_path_factory.mktemp("pki") / "certs"
    certs.init_certs(where)
    return where


@pytest.fixture(scope="module")
def secure_router(pki: Path) -> Iterator[str]:
    endpoint = f"tls/127.0.0.1:{free_port()}"
    router = zenoh.open(router_config(endpoint, pki, "robot"))
    yield endpoint
    router.close()


@pytest.fixture(scope="module")
def usrpwd_router(pki: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    users = certs.write_users(tmp_path_factory.mktemp("users") / "users", PASSWORDS)
    endpoint = f"tls/127.0.0.1:{free_port()}"
    router = zenoh.open(
        router_config(endpoint, pki, "robot", users_file=users, usernames={"operator": ["alice"]})
    )
    yield endpoint
    router.close()


@pytest.fixture()
def connect(pki: Path) -> Iterator[Callable[..., zenoh.Session]]:
    """Open a client session of a role (closed after the test)."""
    sessions: list[zenoh.Session] = []

    def open_client(
        endpoint: str, role: str, config: zenoh.Config | None = None, **auth: str
    ) -> zenoh.Session:
        session = zenoh.open(config or client_config(endpoint, pki, role, **auth))
        sessions.append(session)
        return session

    yield open_client
    for session in reversed(sessions):
        session.close()


class Inbox:
    """A subscriber that keeps the payloads it received."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.got: list[bytes] = []
        self._lock = threading.Lock()
        self.sub = session.declare_subscriber(key, self._take)

    def _take(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.got.append(sample.payload.to_bytes())

    def wait_for(self, payload: bytes, timeout: float = ROUTE) -> list[bytes]:
        wait_until(lambda: payload in self.got, timeout, f"{payload!r} on the subscriber")
        time.sleep(SETTLE)
        with self._lock:
            return list(self.got)


def _matching(entity: Any, timeout: float = ROUTE) -> None:
    wait_until(lambda: entity.matching_status.matching, timeout, "zenoh's matching status")


def _refused(open_session: Callable[[], Any]) -> str:
    t0 = time.monotonic()
    with pytest.raises(zenoh.ZError) as exc:
        open_session()
    assert time.monotonic() - t0 < 2.0
    return str(exc.value)


def test_a_robot_client_publishes_the_base_command_and_a_station_client_receives_it(
    secure_router: str, connect: Callable[..., zenoh.Session]
) -> None:
    robot, station = connect(secure_router, "robot"), connect(secure_router, "station")
    inbox = Inbox(station, HW_CMD)
    pub = robot.declare_publisher(HW_CMD)
    _matching(pub)
    pub.put(b"v=0.3")
    assert inbox.wait_for(b"v=0.3") == [b"v=0.3"]


def test_a_client_without_a_certificate_is_refused(
    secure_router: str, pki: Path, connect: Callable[..., zenoh.Session]
) -> None:
    tls_only = {"root_ca_certificate": str(pki / "ca.pem")}  # it trusts the router; shows no certificate
    config = zenoh.Config.from_json5(
        json.dumps(
            {
                "mode": "client",
                "connect": {"endpoints": [secure_router]},
                "transport": {"link": {"tls": tls_only}},
            }
        )
    )
    assert "Unable to connect" in _refused(lambda: connect(secure_router, "anonymous", config))
    plain = zenoh.Config.from_json5(
        json.dumps({"mode": "client", "connect": {"endpoints": [secure_router.replace("tls/", "tcp/")]}})
    )
    _refused(lambda: connect(secure_router, "anonymous", plain))  # plain TCP on the TLS port


def test_a_client_with_a_certificate_of_another_ca_is_refused(
    secure_router: str, pki: Path, tmp_path: Path, connect: Callable[..., zenoh.Session]
) -> None:
    rogue = tmp_path / "rogue"
    certs.init_certs(rogue, roles=("robot",))  # a robot certificate, but not from our CA
    config = client_config(secure_router, rogue, "robot")
    config.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(pki / "ca.pem")))
    _refused(lambda: connect(secure_router, "robot", config))


def test_with_user_password_authentication_a_wrong_password_is_refused(
    usrpwd_router: str, connect: Callable[..., zenoh.Session]
) -> None:
    _refused(lambda: connect(usrpwd_router, "robot", user="robot-host", password="wrong"))
    _refused(lambda: connect(usrpwd_router, "robot"))  # a certificate alone is not enough
    _refused(lambda: connect(usrpwd_router, "robot", user="mallory", password="r0b0t-pw"))
    robot = connect(usrpwd_router, "robot", user="robot-host", password=PASSWORDS["robot-host"])
    station = connect(usrpwd_router, "station", user="station-host", password=PASSWORDS["station-host"])
    inbox = Inbox(station, HW_CMD)
    pub = robot.declare_publisher(HW_CMD)
    _matching(pub)
    pub.put(b"authenticated")
    assert inbox.wait_for(b"authenticated") == [b"authenticated"]


def test_an_operator_certificate_with_a_user_not_of_the_operators_gets_nothing(
    usrpwd_router: str, connect: Callable[..., zenoh.Session]
) -> None:
    """The operator's subject is its certificate's name *and* one of its user names: a valid
    user of another role opens a session that the access control lets do nothing."""
    robot = connect(usrpwd_router, "robot", user="robot-host", password=PASSWORDS["robot-host"])
    alice = connect(usrpwd_router, "operator", user="alice", password=PASSWORDS["alice"])
    impostor = connect(usrpwd_router, "operator", user="station-host", password=PASSWORDS["station-host"])
    watched, stolen = Inbox(alice, POSE), Inbox(impostor, POSE)
    pub = robot.declare_publisher(POSE)
    _matching(pub)
    pub.put(b"pose")
    assert watched.wait_for(b"pose") == [b"pose"] and stolen.got == []


def test_the_operators_base_command_is_denied_but_it_watches_the_pose(
    secure_router: str, connect: Callable[..., zenoh.Session]
) -> None:
    robot, control = connect(secure_router, "robot"), connect(secure_router, "robot")
    operator, station = connect(secure_router, "operator"), connect(secure_router, "station")
    base = Inbox(robot, HW_CMD)
    forged = operator.declare_publisher(HW_CMD)
    legit = control.declare_publisher(HW_CMD)
    _matching(legit)
    assert not forged.matching_status.matching  # the router tells the operator of no subscriber
    forged.put(b"drive!")
    station.put(HW_CMD, b"drive too!")  # the station never drives the hardware
    legit.put(b"control")
    assert base.wait_for(b"control") == [b"control"]

    pose = Inbox(operator, POSE)
    pub = robot.declare_publisher(POSE)
    _matching(pub)
    # the publisher matches once the router has the operator's subscription; the router may
    # still be settling its route to the operator's session then: put until it arrives
    wait_until(lambda: pub.put(b"x=1") or b"x=1" in pose.got, ROUTE, "the pose at the operator", step=0.1)
    token = robot.liveliness().declare_token(keys.alive("colli"))

    def alive() -> list[str]:
        return [str(r.ok.key_expr) for r in operator.liveliness().get(keys.ALIVE_ALL, timeout=1.0) if r.ok]

    wait_until(lambda: alive() == [keys.alive("colli")], ROUTE, "the token seen by the operator")
    token.undeclare()


def test_the_operator_can_not_subscribe_to_the_ground_truth(
    secure_router: str, connect: Callable[..., zenoh.Session]
) -> None:
    world, operator, station = (connect(secure_router, r) for r in ("robot", "operator", "station"))
    peeking = Inbox(operator, keys.WORLD_TRUTH)
    truth = world.declare_publisher(keys.WORLD_TRUTH)
    time.sleep(SETTLE)
    assert not truth.matching_status.matching  # the operator's subscription never reached the router
    everything = Inbox(operator, keys.ALL)  # allowed, but the truth is held back on the way out
    recorder = Inbox(station, keys.WORLD_TRUTH)
    _matching(truth)
    truth.put(b"true pose")
    world.put(POSE, b"believed pose")
    assert recorder.wait_for(b"true pose") == [b"true pose"]
    wait_until(lambda: b"believed pose" in everything.got, ROUTE, "the pose on rhino/**")
    assert peeking.got == [] and everything.got == [b"believed pose"]


def test_the_operator_asks_the_consoles_services_and_no_others(
    secure_router: str, connect: Callable[..., zenoh.Session]
) -> None:
    world, operator = connect(secure_router, "robot"), connect(secure_router, "operator")
    served: list[str] = []

    def serve(query: zenoh.Query) -> None:
        served.append(str(query.key_expr))
        query.reply(query.key_expr, b"ok")

    pause = keys.srv("world", "pause")
    params = keys.srv("base_server", "params")
    queryables = [world.declare_queryable(k, serve) for k in (pause, params)]
    allowed, denied = operator.declare_querier(pause), operator.declare_querier(params)
    _matching(allowed)
    assert [r.ok.payload.to_bytes() for r in allowed.get() if r.ok] == [b"ok"]
    assert not denied.matching_status.matching  # the router does not tell the operator it exists
    assert [r for r in operator.get(params, timeout=0.5) if r.ok] == []
    assert [r for r in operator.get("rhino/**", timeout=0.5) if r.ok] == []  # nor by a wildcard
    assert served == [pause]
    for q in queryables:
        q.undeclare()
