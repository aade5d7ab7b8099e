"""`rhino up --map`: which map a system runs on, decided (and refused) before anything starts."""

from __future__ import annotations

import subprocess
import sys

import pytest

from maps.satd import SatdMap
from rhino_cli.launch import select_map
from rhino_cli.paths import ROOT

MUSEUM_SCENARIO = str(ROOT / "scenarios" / "museum-visitors.yaml")
A_WING_SCENARIO = str(ROOT / "scenarios" / "fig-1-3-a.yaml")


def test_the_map_is_the_given_one_else_the_scenarios_else_the_a_wing():
    name, sc = select_map(None, None)
    assert name == "a-wing" and sc.map == "a-wing"
    assert sc.robot.pose == SatdMap.load("a-wing").places["parking"].pose  # where the world puts the robot
    name, sc = select_map("museum", None)
    assert name == "museum" and sc.robot.pose[:2] == (38.2, 12.5)  # the museum's robot_start
    name, sc = select_map(None, MUSEUM_SCENARIO)
    assert name == "museum" and sc.name == "museum-visitors" and sc.visitors is not None
    assert select_map("museum", MUSEUM_SCENARIO)[0] == "museum"
    assert select_map(None, A_WING_SCENARIO)[0] == "a-wing"


def test_an_unknown_map_or_a_scenario_for_another_map_is_refused():
    with pytest.raises(ValueError, match=r"^no map 'nosuchmap' \(known maps: a-wing, museum\)$"):
        select_map("nosuchmap", None)
    with pytest.raises(ValueError, match="the scenario is for map 'museum', not 'a-wing' \\(--map\\)"):
        select_map("a-wing", MUSEUM_SCENARIO)
    with pytest.raises(ValueError, match="the scenario is for map 'a-wing', not 'museum'"):
        select_map("museum", A_WING_SCENARIO)


def test_rhino_up_with_an_unknown_map_says_so_in_one_line_and_starts_nothing(tmp_path):
    env = {"RHINO_RUN_DIR": str(tmp_path / "run"), "PATH": "/usr/bin:/bin"}
    res = subprocess.run(
        [sys.executable, "-m", "rhino_cli.main", "up", "--map", "nosuchmap"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr == "rhino up: no map 'nosuchmap' (known maps: a-wing, museum)\n"
    assert not (tmp_path / "run").exists()
