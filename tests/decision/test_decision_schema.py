"""DecisionInput: JSON round trip, schema version, bad keys named."""

from __future__ import annotations

import json
from typing import Any

import pytest
from decision_fixtures import fall, inp, plan, target
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from emfall.decision import (
    DECISION_INPUT_SCHEMA,
    SCHEMA_VERSION,
    DecisionInput,
    PlanState,
    SchemaError,
    TargetState,
)

CASES = [
    inp(),
    inp(tgt=target(0.7)),
    inp(tgt=target(0.0, height=None)),
    inp(tgt=target(0.7), pl=plan()),
    inp(fl=fall("fall")),
    inp(tgt=target(0.0), fl=fall("long_lie"), pl=PlanState(cmd_vel=(0.0, 0.0, 0.3))),
]


@pytest.mark.parametrize("x", CASES)
def test_round_trip_through_json_text(x: DecisionInput) -> None:
    d = x.to_dict()
    assert d["schema"] == SCHEMA_VERSION
    again = DecisionInput.from_dict(json.loads(json.dumps(d)))
    assert again == x
    assert again.to_dict() == d


def _check_against_schema(value: Any, schema: dict[str, Any]) -> None:
    """A small JSON-Schema checker for the keywords DECISION_INPUT_SCHEMA uses."""
    if "anyOf" in schema:
        errors = []
        for option in schema["anyOf"]:
            try:
                _check_against_schema(value, option)
                return
            except AssertionError as exc:
                errors.append(exc)
        raise AssertionError(errors)
    if "const" in schema:
        assert value == schema["const"]
    if "enum" in schema:
        assert value in schema["enum"]
    kind = schema.get("type")
    if kind == "object":
        assert isinstance(value, dict)
        for key in schema.get("required", []):
            assert key in value, key
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties", True)
        for key, v in value.items():
            if key in props:
                _check_against_schema(v, props[key])
            else:
                assert extra is not False, key
                if isinstance(extra, dict):
                    _check_against_schema(v, extra)
    elif kind == "array":
        assert isinstance(value, list)
        assert schema.get("minItems", 0) <= len(value) <= schema.get("maxItems", 10**9)
        for v in value:
            _check_against_schema(v, schema["items"])
    elif kind == "number":
        assert isinstance(value, int | float)
        assert not isinstance(value, bool)
    elif kind == "integer":
        assert isinstance(value, int)
        assert not isinstance(value, bool)
    elif kind == "string":
        assert isinstance(value, str)
        assert len(value) >= schema.get("minLength", 0)
    elif kind == "boolean":
        assert isinstance(value, bool)
    elif kind == "null":
        assert value is None


@pytest.mark.parametrize("x", CASES)
def test_json_form_obeys_the_published_schema(x: DecisionInput) -> None:
    _check_against_schema(x.to_dict(), DECISION_INPUT_SCHEMA)


def test_schema_checker_rejects_what_it_should() -> None:
    d = inp(tgt=target(0.7)).to_dict()
    d["target"]["posture"] = "dancing"
    with pytest.raises(AssertionError):
        _check_against_schema(d, DECISION_INPUT_SCHEMA)


def test_other_schema_version_is_rejected() -> None:
    d = inp().to_dict()
    d["schema"] = "emfall.decision_input/0"
    with pytest.raises(SchemaError, match=r"key 'schema' must be 'emfall.decision_input/1'"):
        DecisionInput.from_dict(d)


def test_unknown_key_is_named_with_the_allowed_list() -> None:
    d = inp(tgt=target(0.7)).to_dict()
    d["target"]["colour"] = "red"
    with pytest.raises(SchemaError, match=r"unknown DecisionInput key 'target.colour'; allowed:"):
        DecisionInput.from_dict(d)


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (("target", "position_m"), [1.0, 2.0], r"'target.position_m' must be an array of 3"),
        (("target", "speed_mps"), "fast", r"'target.speed_mps' must be a finite number"),
        (("target", "is_human"), 1, r"'target.is_human' must be true or false"),
        (("fall", "kind"), "trip", r"'fall.kind' must be 'fall' or 'long_lie'"),
        (("fall", "event_id"), "", r"'fall.event_id' must be a non-empty string"),
        (("plan", "cmd_vel"), [0.1, None, 0.0], r"'plan.cmd_vel' must hold finite numbers"),
    ],
)
def test_bad_values_are_named(path: tuple[str, str], value: Any, match: str) -> None:
    d = inp(tgt=target(0.7), fl=fall(), pl=plan()).to_dict()
    d[path[0]][path[1]] = value
    with pytest.raises(SchemaError, match=match):
        DecisionInput.from_dict(d)


finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)


@given(
    pos=st.tuples(finite, finite, finite),
    vel=st.tuples(finite, finite, finite),
    height=st.none() | st.floats(min_value=0.0, max_value=3.0),
    t=finite,
)
@example(pos=(0.0, 0.0, 0.0625), vel=(0.0, 0.0, 0.0), height=None, t=0.0)  # half-even rounding
# a loaded CI machine draws slowly: the health check failed the gates at load 11
@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_round_trip_is_stable_under_rounding(
    pos: tuple[float, float, float],
    vel: tuple[float, float, float],
    height: float | None,
    t: float,
) -> None:
    # to_dict rounds to mm; a second round trip changes nothing more
    x = DecisionInput(
        timestamp_s=t,
        target=TargetState(3, pos, vel, abs(vel[0]), height, "unknown", True, 0.5),
    )
    once = DecisionInput.from_dict(x.to_dict()).to_dict()
    assert DecisionInput.from_dict(once).to_dict() == once
    assert once["target"]["position_m"] == pytest.approx(
        list(pos), abs=5e-4 + 1e-9
    )  # half a mm, plus float slack (0.0625 -> 0.062)
