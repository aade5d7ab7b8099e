"""Parameter schemas (`tcx.params`) and their use by `Module`: no processes, no bus.

A parameter set at start (`--set`) or at run time (`srv/params {set: ...}`) is checked against the
module's declaration before anything is stored: a wrong type, a value out of range or not among
the choices is refused with a reason naming the parameter, the value and what is expected, and a
refused request changes nothing — not even the valid names in the same call.
"""

from __future__ import annotations

import copy
import importlib
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tcx.module import Module, parse_params
from tcx.params import MAP, Param, defaults, describe, schema_of, spec_of, system_map, validate

ROOT = Path(__file__).resolve().parents[3]


class FakeBus:
    """Just what `Module.__init__` and the service handlers touch: no zenoh session."""

    loop = None

    def on(self, *_args: Any, **_kwargs: Any) -> None:
        """Nothing is ever delivered here."""

    def on_direct(self, *_args: Any, **_kwargs: Any) -> None:
        """The sim clock subscribes to `rhino/clock`; nothing is ever delivered here."""


class Demo(Module):
    """A module with one parameter of every kind a declaration can have."""

    NAME = "demo"
    PARAMS = {
        "max_speed": Param(0.9, min=0.0, max=1.5, doc="m/s ceiling"),
        "rate": 10,
        "mode": Param("auto", choices=("auto", "office", "hallway")),
        "robot": Param("rhino", pattern=r"[a-z]+"),
        "enabled": True,
        "critical": ["localization", "colli"],
        "pose": Param(None, type=list, item=float, length=3, doc="[x, y, theta]"),
        "scenario": Param(None, type=str),
        "seed": Param(0, min=0, nullable=True),
        "clock": "12:00",
    }

    def on_params_changed(self, names: set[str]) -> None:
        """A subclass check that refuses after the schema accepted (like the capture server's)."""
        if self.params["rate"] > 50:
            raise ValueError("rate above 50 needs a restart")


def demo(params: dict[str, Any] | None = None) -> Demo:
    return Demo(FakeBus(), params)  # the constructor only reads bus.loop and subscribes the clock


# ---------------------------------------------------------------------- single values
def test_a_plain_default_declares_its_type():
    p = Param(10)
    assert p.type is int and p.check(12) == 12
    for bad in ("12", 12.5, True, None, [12]):
        with pytest.raises(ValueError, match="expected an integer"):
            p.check(bad)
    assert Param("x").check("y") == "y" and Param(True).check(False) is False
    with pytest.raises(ValueError, match="expected true or false, got 1"):
        Param(True).check(1)


def test_numbers_coerce_ints_and_refuse_bools_nan_and_infinity():
    p = Param(0.9, min=0.0, max=1.5)
    assert p.check(1) == 1.0 and isinstance(p.check(1), float)
    for bad in (True, False, math.nan, math.inf, -math.inf, "1.0", 10**400):
        with pytest.raises(ValueError, match=r"expected a number in \[0, 1.5\]"):
            p.check(bad)
    assert Param(3).check(4.0) == 4 and isinstance(Param(3).check(4.0), int)
    with pytest.raises(ValueError):
        Param(3).check(math.nan)


def test_ranges_are_inclusive_and_the_reason_names_what_is_expected():
    p = Param(0.5, min=0.1, max=1.0)
    assert p.check(0.1) == 0.1 and p.check(1.0) == 1.0
    with pytest.raises(ValueError, match=r"^expected a number in \[0.1, 1\], got 1.01$"):
        p.check(1.01)
    with pytest.raises(ValueError, match=r"expected an integer >= 0, got -1"):
        Param(0, min=0).check(-1)
    # a bound is shown with enough digits to tell it from a value just above it
    assert "1.570796327" in Param(1.0, max=math.pi / 2).expected()


def test_choices_patterns_and_nullable():
    mode = Param("auto", choices=("auto", "office"))
    assert mode.check("office") == "office"
    with pytest.raises(ValueError, match="expected one of 'auto', 'office', got 'fast'"):
        mode.check("fast")
    robot = Param("rhino", pattern=r"[a-z]+")
    with pytest.raises(ValueError, match="matching"):
        robot.check("rhino\n")  # matched in full, not up to a newline
    assert Param(None, type=str).check(None) is None and Param(None, type=str).nullable
    assert Param(0, nullable=True).check(None) is None
    with pytest.raises(ValueError, match="got None"):
        Param(0).check(None)


def test_lists_are_checked_element_wise():
    critical = Param(["localization", "colli"], pattern=r"[a-z_]+")
    assert critical.item is str and critical.check(("colli",)) == ["colli"]
    for bad in ("colli", ["colli", 3], ["Colli"], [None]):
        with pytest.raises(ValueError, match="a list of strings"):
            critical.check(bad)
    pose = Param(None, type=list, item=float, length=3)
    assert pose.check([1, 2.5, 0]) == [1.0, 2.5, 0.0] and pose.check(None) is None
    with pytest.raises(ValueError, match="null or a list of 3 numbers"):
        pose.check([1.0, 2.0])
    with pytest.raises(ValueError):
        pose.check([1.0, 2.0, math.nan])


def test_declarations_that_cannot_be_checked_are_programming_errors():
    with pytest.raises(TypeError, match="default is None"):
        schema_of({"speed": None})
    with pytest.raises(TypeError, match="its own declaration"):
        Param(2.0, max=1.0)
    with pytest.raises(TypeError, match="unsupported"):
        Param({"a": 1})
    with pytest.raises(TypeError, match="item type"):
        Param([])
    with pytest.raises(TypeError, match="min/max"):
        Param("x", min=0)


# ---------------------------------------------------------------------- mappings
def test_validate_is_all_or_nothing_and_names_every_problem():
    schema = schema_of(Demo.PARAMS)
    assert validate(schema, {"max_speed": 1, "rate": 20}) == {"max_speed": 1.0, "rate": 20}
    with pytest.raises(ValueError) as exc:
        validate(schema, {"max_speed": "fast", "rate": 20, "mode": "fast"})
    reason = str(exc.value)
    assert "max_speed: expected a number in [0, 1.5], got 'fast'" in reason
    assert "mode: expected one of 'auto', 'office', 'hallway', got 'fast'" in reason and "rate" not in reason
    with pytest.raises(ValueError, match=r"unknown parameters \['max_sped'\]"):
        validate(schema, {"max_sped": 1.0, "rate": 20})
    with pytest.raises(ValueError, match="unknown parameters"):
        validate(schema, {3: 1, ("x",): 2})  # names that are not even strings (msgpack allows them)


def test_defaults_are_plain_values_and_lists_are_copies():
    values = defaults(Demo.PARAMS)
    assert values["max_speed"] == 0.9 and values["rate"] == 10 and values["pose"] is None
    values["critical"].append("x")
    assert defaults(Demo.PARAMS)["critical"] == ["localization", "colli"]


# ---------------------------------------------------------------------- Module
def test_start_parameters_are_checked_in_the_constructor():
    assert demo({"max_speed": 1, "pose": [1, 2, 3]}).params["max_speed"] == 1.0
    with pytest.raises(ValueError, match=r"^demo: max_speed: expected a number in \[0, 1.5\], got 'fast'$"):
        demo({"max_speed": "fast"})
    with pytest.raises(ValueError, match=r"demo: unknown parameters \['speed'\]"):
        demo({"speed": 1.0})


def test_a_refused_set_changes_nothing():
    m = demo()
    before = dict(m.params)
    with pytest.raises(ValueError, match="max_speed"):
        m._params_service({"set": {"rate": 20, "max_speed": "fast"}})
    assert m.params == before
    with pytest.raises(ValueError, match="needs a restart"):  # refused by the subclass after the schema
        m._params_service({"set": {"rate": 60, "max_speed": 1.2}})
    assert m.params == before
    answer = m._params_service({"set": {"rate": 20, "max_speed": 1}})
    assert answer["rate"] == 20 and answer["max_speed"] == 1.0 and isinstance(m.params["max_speed"], float)
    with pytest.raises(ValueError, match="'set' must be a map"):
        m._params_service({"set": ["rate", 20]})


def test_describe_answers_the_schema_with_the_current_values():
    m = demo({"max_speed": 1.2})
    schema = m._params_service({"describe": True})
    assert schema["max_speed"] == {
        "type": "number",
        "expected": "a number in [0, 1.5]",
        "nullable": False,
        "min": 0.0,
        "max": 1.5,
        "doc": "m/s ceiling",
        "default": 0.9,
        "value": 1.2,
    }
    assert schema["mode"]["choices"] == ["auto", "office", "hallway"]
    assert schema["pose"]["type"] == "list of number" and schema["pose"]["length"] == 3
    assert schema == describe(m.param_schema, m.params)
    assert m._params_service({"set": {"rate": 11}, "describe": True})["rate"]["value"] == 11
    with pytest.raises(ValueError, match="describe"):
        m._params_service({"describe": "yes"})


def test_restore_refuses_a_config_that_is_not_a_map():
    from modules.sonar_server.node import SonarServer  # its restore reads config.get

    m = SonarServer(FakeBus())
    for config in ([1, 2], "enabled", 3, None):
        with pytest.raises(ValueError, match="config must be a map"):
            m._restore_service({"config": config})
    with pytest.raises(ValueError, match="config must be a map"):
        m._restore_service({})
    assert m._restore_service({"config": {"enabled": False}}) is True and m.params["enabled"] is False


json_like = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats()
    | st.text(max_size=8)
    | st.sampled_from(["auto", "office", "rhino", "12:00", "colli"]),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8,
)
names = st.sampled_from(sorted(Demo.PARAMS)) | st.text(max_size=8)


@settings(max_examples=400, deadline=None)
@given(st.dictionaries(names, json_like, max_size=4))
def test_arbitrary_values_are_stored_checked_or_refused_without_a_trace(updates):
    m = demo()
    before = copy.deepcopy(m.params)
    try:
        answer = m._params_service({"set": updates})
    except ValueError:
        assert m.params == before
        return
    assert answer == m.params
    for name, value in m.params.items():
        assert m.param_schema[name].check(value) == value  # whatever is stored satisfies its declaration
    for name in updates:
        assert m.params[name] == updates[name] or list(updates[name]) == m.params[name]


@settings(max_examples=200, deadline=None)
@given(st.one_of(json_like, st.dictionaries(st.sampled_from(["set", "describe"]), json_like, max_size=2)))
def test_arbitrary_requests_to_base_server_never_fail_otherwise(args):
    from modules.base_server.node import BaseServer

    m = BaseServer(FakeBus())
    before = dict(m.params)
    try:
        m._params_service(args)
    except ValueError:
        assert m.params == before
    assert 0.0 <= m.params["max_speed"] <= 0.95 and isinstance(m.params["max_speed"], float)


# ---------------------------------------------------------------------- parse_params
def test_parse_params_keeps_the_text_of_string_parameters():
    assert parse_params(["clock=12:00", "rate=12", "critical=[a, b]"], Demo.PARAMS) == {
        "clock": "12:00",
        "rate": 12,
        "critical": ["a", "b"],
    }
    assert parse_params(["scenario=/tmp/123", "robot=true"], Demo.PARAMS) == {
        "scenario": "/tmp/123",
        "robot": "true",
    }
    # empty text: None for a nullable parameter (no scenario, no seed), "" for a plain string
    assert parse_params(["scenario=", "seed=", "clock="], Demo.PARAMS) == {
        "scenario": None,
        "seed": None,
        "clock": "",
    }
    with pytest.raises(SystemExit, match="not a YAML value"):
        parse_params(["critical=[a, b"], Demo.PARAMS)
    assert spec_of(None) is None and spec_of(3).type is int


# ---------------------------------------------------------------------- every module's declarations
MODULE_CLASSES = [
    "modules.map_server.node:MapServer",
    "modules.base_server.node:BaseServer",
    "modules.laser_server.node:LaserServer",
    "modules.sonar_server.node:SonarServer",
    "modules.camera_server.node:CameraServer",
    "modules.pantilt_server.node:PanTiltServer",
    "modules.buttons_server.node:ButtonsServer",
    "modules.speech_server.node:SpeechServer",
    "modules.mail_stub.node:MailStub",
    "modules.email_server.node:EmailServer",
    "modules.nl_server.node:NlServer",
    "modules.localization.node:Localization",
    "modules.door_estimator.node:DoorEstimatorNode",
    "modules.planner.node:PlannerNode",
    "modules.colli.node:Colli",
    "modules.active_localization.node:ActiveLocalization",
    "modules.recipe.capture.node:CaptureServer",
    "modules.recipe.processing.node:ProcessingServer",
    "modules.hli.node:Hli",
    "world.node:WorldNode",
    "src_agent.node:SrcAgent",
]


def module_class(path: str) -> type[Module]:
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


@pytest.mark.parametrize("path", MODULE_CLASSES)
def test_every_module_declares_a_checkable_schema(path):
    declared = module_class(path).PARAMS
    schema = schema_of(declared)
    assert validate(schema, defaults(declared)) == defaults(declared)


def _scenario_clocks() -> list[str]:
    from world.scenario import load_scenario

    return [load_scenario(p).clock_of_day(0)[:5] for p in sorted((ROOT / "scenarios").glob("*.yaml"))]


# What the repository sets: deploy/supervisord.conf (`rhino up` with and without --speed,
# --scenario, --seed), the capture server's `_spawn`, tests/recipe's start_capture, bench/recipe.py.
USED = [
    ("world.node:WorldNode", ["speed=", "scenario=", "seed="]),
    ("world.node:WorldNode", ["speed=10", f"scenario={ROOT / 'scenarios/fig-1-3-b.yaml'}", "seed=3"]),
    ("world.node:WorldNode", ["speed=0.5", "seed=0"]),
    ("src_agent.node:SrcAgent", ["clock=12:00", "adaptive=true"]),
    ("src_agent.node:SrcAgent", ["clock=09:30", "adaptive=false"]),
    ("modules.recipe.capture.node:CaptureServer", ["servers=[ip1, ip2]", "hang_timeout=2.5"]),
    ("modules.recipe.capture.node:CaptureServer", ["servers=[ip1]"]),
    (
        "modules.recipe.processing.node:ProcessingServer",
        ["name=ip2", "store=rhino_recipe_4242", f"slot_bytes={640 * 480 * 3}", "parent=4242"],
    ),
    ("modules.localization.node:Localization", ["initial_pose=[17.0, 12.1, 1.5708]"]),
]


@pytest.mark.parametrize(("path", "pairs"), USED)
def test_the_values_the_repository_sets_are_valid(path, pairs):
    cls = module_class(path)
    validate(schema_of(cls.PARAMS), parse_params(pairs, cls.PARAMS))


def test_every_scenarios_clock_of_day_is_a_valid_clock():
    from src_agent.node import SrcAgent

    schema = schema_of(SrcAgent.PARAMS)
    for clock in _scenario_clocks():
        validate(schema, parse_params([f"clock={clock}"], SrcAgent.PARAMS))


def test_run_time_sets_the_tests_make_are_valid():
    from modules.recipe.capture.node import CaptureServer
    from modules.sonar_server.node import SonarServer

    validate(schema_of(CaptureServer.PARAMS), {"hang_timeout": 2.5})
    validate(schema_of(SonarServer.PARAMS), {"enabled": False})


# ---------------------------------------------------------------------- the system's map
class MapReader(Module):
    """A module that reads the map: its `map` parameter is the shared `MAP` declaration."""

    NAME = "map_reader"
    PARAMS = {"map": MAP, "rate": 10}


def test_the_shared_map_parameter_starts_from_rhino_map(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("RHINO_MAP", raising=False)
    assert MapReader(FakeBus()).params["map"] == "a-wing" and system_map() == "a-wing"
    monkeypatch.setenv("RHINO_MAP", "museum")
    assert MapReader(FakeBus()).params["map"] == "museum" and system_map() == "museum"
    assert MapReader(FakeBus(), {"map": "a-wing"}).params["map"] == "a-wing"  # --set wins
    assert describe(schema_of(MapReader.PARAMS), {"map": "museum"})["map"]["env"] == "RHINO_MAP"
    monkeypatch.setenv("RHINO_MAP", "")  # empty: not set
    assert MapReader(FakeBus()).params["map"] == "a-wing"
    monkeypatch.setenv("RHINO_MAP", "../etc/passwd")
    with pytest.raises(ValueError, match=r"^map_reader: map: RHINO_MAP: expected a string matching"):
        MapReader(FakeBus())
    with pytest.raises(TypeError, match="string parameters only"):
        Param(3, env="RHINO_RATE")
