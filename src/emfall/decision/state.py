"""The structured state abstraction of paper §III-D: what a decision policy sees.

One :class:`DecisionInput` is built per subject and decision step: for every ``FallEvent`` of
the step (the fallen person), and otherwise for the person being watched (the planner's
leader, else the most confident human track). It holds the fused target state, the
target–robot relative distance and velocity, the planner outputs (commanded velocity,
subgoal) when a planner runs, the fall event if any, and the time.

The JSON form (:meth:`DecisionInput.to_dict`, :data:`DECISION_INPUT_SCHEMA`) is versioned by
``schema``; prompts, logs and tests all use it. Positions are in the world frame {W} (m),
velocities in {W} (m/s) except ``PlanState.cmd_vel``, which is the robot command in {R}.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from emfall.errors import EmfallError

__all__ = [
    "DECISION_INPUT_SCHEMA",
    "SCHEMA_VERSION",
    "DecisionInput",
    "FallInfo",
    "PlanState",
    "Posture",
    "SchemaError",
    "TargetState",
]

#: The ``schema`` string of the JSON form; bump the number on any incompatible change.
SCHEMA_VERSION = "emfall.decision_input/1"

Posture = Literal["upright", "low", "lying", "unknown"]
POSTURES: tuple[Posture, ...] = ("upright", "low", "lying", "unknown")


class SchemaError(EmfallError, ValueError):
    """A JSON object that is not a valid ``DecisionInput`` (names the key and what came)."""


def _r(value: float, digits: int = 3) -> float:
    """Round for the JSON form (mm / mm/s / ms resolution is what the sensor supports)."""
    return round(float(value), digits)


def _vec(value: Any, n: int, key: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise SchemaError(
            f"DecisionInput key '{key}' must be an array of {n} numbers; got {value!r}"
        )
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise SchemaError(f"DecisionInput key '{key}' must hold finite numbers; got {value!r}")
        out.append(float(v))
    return tuple(out)


def _num(data: dict[str, Any], name: str, prefix: str) -> float:
    value = data.get(name)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SchemaError(
            f"DecisionInput key '{prefix}{name}' must be a finite number; got {value!r}"
        )
    return float(value)


def _opt_num(data: dict[str, Any], name: str, prefix: str) -> float | None:
    if data.get(name) is None:
        return None
    return _num(data, name, prefix)


def _table(data: Any, key: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise SchemaError(f"DecisionInput key '{key}' must be an object; got {data!r}")
    return data


def _check_keys(data: dict[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise SchemaError(
            f"unknown DecisionInput key '{prefix}{unknown[0]}'; allowed: {', '.join(allowed)}"
        )


@dataclass(frozen=True, slots=True)
class TargetState:
    """The fused state of one tracked person (world frame {W}).

    ``speed_mps`` is the planar speed; ``height_m`` the top-of-body height above the floor
    (NaN → ``None`` in JSON when never measured); ``posture`` is read from the height
    (see ``RulePolicy``'s thresholds, :func:`posture_of`).
    """

    track_id: int
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    speed_mps: float
    height_m: float | None
    posture: Posture
    is_human: bool
    confidence: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "track_id": self.track_id,
            "position_m": [_r(v) for v in self.position_m],
            "velocity_mps": [_r(v) for v in self.velocity_mps],
            "speed_mps": _r(self.speed_mps),
            "height_m": None if self.height_m is None else _r(self.height_m),
            "posture": self.posture,
            "is_human": self.is_human,
            "confidence": _r(self.confidence),
        }

    @classmethod
    def from_dict(cls, data: Any, prefix: str = "target.") -> TargetState:
        d = _table(data, prefix.rstrip("."))
        _check_keys(d, _TARGET_KEYS, prefix)
        posture = d.get("posture")
        if posture not in POSTURES:
            raise SchemaError(
                f"DecisionInput key '{prefix}posture' must be one of {POSTURES}; got {posture!r}"
            )
        if not isinstance(d.get("is_human"), bool):
            raise SchemaError(f"DecisionInput key '{prefix}is_human' must be true or false")
        tid = d.get("track_id")
        if isinstance(tid, bool) or not isinstance(tid, int):
            raise SchemaError(
                f"DecisionInput key '{prefix}track_id' must be an integer; got {tid!r}"
            )
        pos = _vec(d.get("position_m"), 3, prefix + "position_m")
        vel = _vec(d.get("velocity_mps"), 3, prefix + "velocity_mps")
        return cls(
            track_id=tid,
            position_m=(pos[0], pos[1], pos[2]),
            velocity_mps=(vel[0], vel[1], vel[2]),
            speed_mps=_num(d, "speed_mps", prefix),
            height_m=_opt_num(d, "height_m", prefix),
            posture=posture,
            is_human=d["is_human"],
            confidence=_num(d, "confidence", prefix),
        )


_TARGET_KEYS = (
    "track_id",
    "position_m",
    "velocity_mps",
    "speed_mps",
    "height_m",
    "posture",
    "is_human",
    "confidence",
)


@dataclass(frozen=True, slots=True)
class PlanState:
    """The people-as-planner outputs (paper §III-B) of the latest control step.

    ``cmd_vel`` is the commanded planar velocity ``(vx, vy, wz)`` in the robot frame {R}
    (m/s, m/s, rad/s); ``subgoal_xy`` the planner's goal in {W} (m), ``None`` when it has none
    (idle or scanning); ``mode`` the controller's mode name.
    """

    cmd_vel: tuple[float, float, float]
    subgoal_xy: tuple[float, float] | None = None
    mode: str = "follow"
    leader_id: int | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "cmd_vel": [_r(v) for v in self.cmd_vel],
            "subgoal_xy": None if self.subgoal_xy is None else [_r(v) for v in self.subgoal_xy],
            "mode": self.mode,
            "leader_id": self.leader_id,
        }

    @classmethod
    def from_dict(cls, data: Any, prefix: str = "plan.") -> PlanState:
        d = _table(data, prefix.rstrip("."))
        _check_keys(d, ("cmd_vel", "subgoal_xy", "mode", "leader_id"), prefix)
        cmd = _vec(d.get("cmd_vel"), 3, prefix + "cmd_vel")
        sub = d.get("subgoal_xy")
        subgoal = None if sub is None else _vec(sub, 2, prefix + "subgoal_xy")
        mode = d.get("mode", "follow")
        if not isinstance(mode, str):
            raise SchemaError(f"DecisionInput key '{prefix}mode' must be a string; got {mode!r}")
        leader = d.get("leader_id")
        if leader is not None and (isinstance(leader, bool) or not isinstance(leader, int)):
            raise SchemaError(f"DecisionInput key '{prefix}leader_id' must be an integer or null")
        return cls(
            cmd_vel=(cmd[0], cmd[1], cmd[2]),
            subgoal_xy=None if subgoal is None else (subgoal[0], subgoal[1]),
            mode=mode,
            leader_id=leader,
        )


@dataclass(frozen=True, slots=True)
class FallInfo:
    """The ``FallEvent`` a decision answers (``emfall.types.FallEvent``, JSON-friendly).

    ``event_id`` is the stable id of the event (the alert's ``alert_id``); ``evidence`` the
    stage values of the three-stage rule (``H_avg``, ``W_max``, ``R_h``, drop probability).
    """

    event_id: str
    kind: Literal["fall", "long_lie"]
    track_id: int
    t_drop_s: float
    t_confirmed_s: float
    position_m: tuple[float, float, float]
    score: float
    evidence: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "event_id": self.event_id,
            "kind": self.kind,
            "track_id": self.track_id,
            "t_drop_s": _r(self.t_drop_s),
            "t_confirmed_s": _r(self.t_confirmed_s),
            "position_m": [_r(v) for v in self.position_m],
            "score": _r(self.score),
            "evidence": {k: _r(v) for k, v in sorted(self.evidence.items()) if math.isfinite(v)},
        }

    @classmethod
    def from_dict(cls, data: Any, prefix: str = "fall.") -> FallInfo:
        d = _table(data, prefix.rstrip("."))
        _check_keys(d, _FALL_KEYS, prefix)
        kind = d.get("kind")
        if kind not in ("fall", "long_lie"):
            raise SchemaError(
                f"DecisionInput key '{prefix}kind' must be 'fall' or 'long_lie'; got {kind!r}"
            )
        eid = d.get("event_id")
        if not isinstance(eid, str) or not eid:
            raise SchemaError(f"DecisionInput key '{prefix}event_id' must be a non-empty string")
        tid = d.get("track_id")
        if isinstance(tid, bool) or not isinstance(tid, int):
            raise SchemaError(
                f"DecisionInput key '{prefix}track_id' must be an integer; got {tid!r}"
            )
        ev = _table(d.get("evidence", {}), prefix + "evidence")
        evidence = {str(k): _num(ev, k, prefix + "evidence.") for k in ev}
        pos = _vec(d.get("position_m"), 3, prefix + "position_m")
        return cls(
            event_id=eid,
            kind=kind,
            track_id=tid,
            t_drop_s=_num(d, "t_drop_s", prefix),
            t_confirmed_s=_num(d, "t_confirmed_s", prefix),
            position_m=(pos[0], pos[1], pos[2]),
            score=_num(d, "score", prefix),
            evidence=evidence,
        )


_FALL_KEYS = (
    "event_id",
    "kind",
    "track_id",
    "t_drop_s",
    "t_confirmed_s",
    "position_m",
    "score",
    "evidence",
)


@dataclass(frozen=True, slots=True)
class DecisionInput:
    """Everything one decision is made from (paper §III-D), see the module docstring.

    Parameters
    ----------
    timestamp_s
        Time of the decision step (the frame's clock, s).
    target
        The person the decision is about; ``None`` when nobody is tracked.
    distance_m
        Planar target–robot distance (m); ``None`` without a target.
    relative_velocity_mps
        Target velocity minus robot velocity, planar, in {W} (m/s); ``None`` without a target.
    closing_speed_mps
        Rate at which the distance shrinks (m/s, positive = getting closer); ``None`` without
        a target.
    plan
        The planner outputs of the latest control step; ``None`` when no planner runs.
    fall
        The fall event this decision answers; ``None`` when there is none.
    """

    timestamp_s: float
    target: TargetState | None = None
    distance_m: float | None = None
    relative_velocity_mps: tuple[float, float] | None = None
    closing_speed_mps: float | None = None
    plan: PlanState | None = None
    fall: FallInfo | None = None

    def to_dict(self) -> dict[str, Any]:
        """The versioned JSON form (``schema`` = :data:`SCHEMA_VERSION`)."""
        rel = self.relative_velocity_mps
        return {
            "schema": SCHEMA_VERSION,
            "timestamp_s": _r(self.timestamp_s),
            "target": None if self.target is None else self.target.to_dict(),
            "distance_m": None if self.distance_m is None else _r(self.distance_m),
            "relative_velocity_mps": None if rel is None else [_r(v) for v in rel],
            "closing_speed_mps": (
                None if self.closing_speed_mps is None else _r(self.closing_speed_mps)
            ),
            "plan": None if self.plan is None else self.plan.to_dict(),
            "fall": None if self.fall is None else self.fall.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: Any) -> DecisionInput:
        """Parse the JSON form; raises :class:`SchemaError` naming the bad key."""
        d = _table(data, "<root>")
        _check_keys(d, _ROOT_KEYS, "")
        if d.get("schema") != SCHEMA_VERSION:
            raise SchemaError(
                f"DecisionInput key 'schema' must be {SCHEMA_VERSION!r}; got {d.get('schema')!r}"
            )
        rel = d.get("relative_velocity_mps")
        relv = None if rel is None else _vec(rel, 2, "relative_velocity_mps")
        return cls(
            timestamp_s=_num(d, "timestamp_s", ""),
            target=None if d.get("target") is None else TargetState.from_dict(d["target"]),
            distance_m=_opt_num(d, "distance_m", ""),
            relative_velocity_mps=None if relv is None else (relv[0], relv[1]),
            closing_speed_mps=_opt_num(d, "closing_speed_mps", ""),
            plan=None if d.get("plan") is None else PlanState.from_dict(d["plan"]),
            fall=None if d.get("fall") is None else FallInfo.from_dict(d["fall"]),
        )


_ROOT_KEYS = (
    "schema",
    "timestamp_s",
    "target",
    "distance_m",
    "relative_velocity_mps",
    "closing_speed_mps",
    "plan",
    "fall",
)

_NUM: dict[str, Any] = {"type": "number"}
_VEC2: dict[str, Any] = {"type": "array", "items": _NUM, "minItems": 2, "maxItems": 2}
_VEC3: dict[str, Any] = {"type": "array", "items": _NUM, "minItems": 3, "maxItems": 3}


def _nullable(schema: dict[str, Any]) -> dict[str, Any]:
    return {"anyOf": [schema, {"type": "null"}]}


#: JSON Schema (draft 2020-12) of :meth:`DecisionInput.to_dict`.
DECISION_INPUT_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": SCHEMA_VERSION,
    "title": "emfall DecisionInput",
    "type": "object",
    "additionalProperties": False,
    "required": list(_ROOT_KEYS),
    "properties": {
        "schema": {"const": SCHEMA_VERSION},
        "timestamp_s": _NUM,
        "target": _nullable(
            {
                "type": "object",
                "additionalProperties": False,
                "required": list(_TARGET_KEYS),
                "properties": {
                    "track_id": {"type": "integer"},
                    "position_m": _VEC3,
                    "velocity_mps": _VEC3,
                    "speed_mps": _NUM,
                    "height_m": _nullable(_NUM),
                    "posture": {"enum": list(POSTURES)},
                    "is_human": {"type": "boolean"},
                    "confidence": _NUM,
                },
            }
        ),
        "distance_m": _nullable(_NUM),
        "relative_velocity_mps": _nullable(_VEC2),
        "closing_speed_mps": _nullable(_NUM),
        "plan": _nullable(
            {
                "type": "object",
                "additionalProperties": False,
                "required": ["cmd_vel", "subgoal_xy", "mode", "leader_id"],
                "properties": {
                    "cmd_vel": _VEC3,
                    "subgoal_xy": _nullable(_VEC2),
                    "mode": {"type": "string"},
                    "leader_id": _nullable({"type": "integer"}),
                },
            }
        ),
        "fall": _nullable(
            {
                "type": "object",
                "additionalProperties": False,
                "required": list(_FALL_KEYS),
                "properties": {
                    "event_id": {"type": "string", "minLength": 1},
                    "kind": {"enum": ["fall", "long_lie"]},
                    "track_id": {"type": "integer"},
                    "t_drop_s": _NUM,
                    "t_confirmed_s": _NUM,
                    "position_m": _VEC3,
                    "score": _NUM,
                    "evidence": {"type": "object", "additionalProperties": _NUM},
                },
            }
        ),
    },
}
