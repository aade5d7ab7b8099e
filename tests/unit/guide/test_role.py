"""The SRC's role: the office courier unless `role=guide` or RHINO_SRC_ROLE say the tour guide."""

from __future__ import annotations

import pytest

from src_agent import node
from tcx.module import parse_params
from tcx.params import schema_of, validate


def test_the_role_defaults_to_the_courier_and_follows_rhino_src_role(monkeypatch):
    role = node.SrcAgent.PARAMS["role"]
    monkeypatch.delenv("RHINO_SRC_ROLE", raising=False)
    assert role.start_value() == "courier"
    monkeypatch.setenv("RHINO_SRC_ROLE", "guide")
    assert role.start_value() == "guide"
    monkeypatch.setenv("RHINO_SRC_ROLE", "juggler")  # not a role: refused, naming the variable
    with pytest.raises(ValueError, match="RHINO_SRC_ROLE"):
        role.start_value()


def test_the_role_parameter_admits_the_two_roles():
    schema = schema_of(node.SrcAgent.PARAMS)
    assert validate(schema, parse_params(["role=guide"], node.SrcAgent.PARAMS))["role"] == "guide"
    with pytest.raises(ValueError, match="role"):
        validate(schema, parse_params(["role=juggler"], node.SrcAgent.PARAMS))
