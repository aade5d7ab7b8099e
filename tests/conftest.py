"""Shared fixtures: an isolated router port, run and data directory for the whole test session."""

from __future__ import annotations

import os

import pytest

from tests.support import BusThread, free_port, rhino, spawn, terminate


@pytest.fixture(scope="session", autouse=True)
def isolated_bus(tmp_path_factory: pytest.TempPathFactory):
    """Every test session talks on its own router port, run directory and data directory (no plan
    the developer's robot learned changes a test's run); a system a failed test left running is
    stopped at the end, so no processes outlive the session."""
    os.environ["RHINO_ROUTER"] = f"tcp/127.0.0.1:{free_port()}"
    os.environ["RHINO_RUN_DIR"] = str(tmp_path_factory.mktemp("run"))
    os.environ["RHINO_DATA_DIR"] = str(tmp_path_factory.mktemp("data"))
    os.environ["RHINO_SMTP_PORT"] = str(free_port())  # the mail stub of this session's `rhino up`
    os.environ.setdefault("RHINO_LOG_LEVEL", "WARNING")
    yield
    rhino("down")


@pytest.fixture(scope="module")
def router():
    """A loopback router process, for tests that start single modules by hand."""
    proc = spawn("-m", "tcx.router")
    yield proc
    terminate(proc)


@pytest.fixture()
def test_bus():
    tb = BusThread()
    yield tb.bus
    tb.close()


@pytest.fixture(scope="module")
def system():
    """The whole functional layer under supervisord (`rhino up`), torn down with `rhino down`."""
    up = rhino("up", "--speed", "10", "--timeout", "30")
    if up.returncode != 0:
        rhino("down")
        pytest.fail(f"rhino up failed:\n{up.stderr}")
    yield up
    rhino("down")
