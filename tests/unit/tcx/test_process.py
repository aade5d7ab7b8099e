"""Pid files of a run: which processes of it still run (a recycled pid is not one of them)."""

from __future__ import annotations

import os

from tcx.process import live_pids, pid_dir, remove_pid_file, start_time, write_pid_file
from tests.support import hold_pid_file


def test_a_pid_file_names_a_live_process_until_it_exits(tmp_path):
    child = hold_pid_file(tmp_path, "colli")
    try:
        assert live_pids(tmp_path) == {"colli": child.pid}
        assert oct(os.stat(pid_dir(tmp_path)).st_mode & 0o777) == "0o700"
    finally:
        child.kill()
        child.wait()
    assert live_pids(tmp_path) == {}  # killed: the file is stale, the process gone


def test_a_recycled_pid_is_not_taken_for_the_process_that_wrote_the_file(tmp_path):
    folder = pid_dir(tmp_path)
    folder.mkdir()
    (folder / "planner.pid").write_text(f"{os.getppid()} 1\n")  # a live pid, but another start time
    (folder / "junk.pid").write_text("not a pid\n")
    assert start_time(os.getppid()) != "1" and live_pids(tmp_path) == {}


def test_only_the_owner_removes_its_pid_file(tmp_path):
    path = write_pid_file(tmp_path, "world")
    assert path.read_text().split()[0] == str(os.getpid())
    path.write_text(f"{os.getppid()} -\n")  # a restarted namesake took the name
    remove_pid_file(path)
    assert path.exists()
    path.write_text(f"{os.getpid()} -\n")
    remove_pid_file(path)
    assert not path.exists()
