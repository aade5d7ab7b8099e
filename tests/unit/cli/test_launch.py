"""`rhino up` refuses to start over processes an earlier run left behind; `rhino down` stops them."""

from __future__ import annotations

from tests.support import hold_pid_file, rhino


def test_up_refuses_over_an_orphan_and_down_stops_it(tmp_path):
    orphan = hold_pid_file(tmp_path, "localization")
    try:
        up = rhino("up", env={"RHINO_RUN_DIR": str(tmp_path)})
        assert up.returncode == 1 and f"localization (pid {orphan.pid})" in up.stderr
        down = rhino("down", env={"RHINO_RUN_DIR": str(tmp_path)})
        assert down.returncode == 0 and "orphans" in down.stderr, down.stderr
        assert orphan.wait(5) is not None
    finally:
        orphan.kill()
        orphan.wait()
