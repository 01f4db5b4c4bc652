"""The LLM's reply: its JSON schema, the prompt template, and validation against the input.

The model must answer with one JSON object (constrained decoding enforces the shape, see
:data:`REPLY_SCHEMA`)::

    {"decision": "alert", "track_id": 3, "position_m": [2.6, -1.1], "distance_m": 2.8,
     "t_drop_s": 12.34, "cmd_vel": null, "subgoal_xy": null,
     "message": "Person 3 fell at (2.60, -1.10) m ..."}

Validation (:func:`validate_reply`) accepts a reply only when the decision is in the allowed
set AND equals the rule policy's decision (the LLM may phrase, never overrule), every number
the input holds is repeated within ``tolerance``, and the message is present. Anything else is
a :class:`ReplyError` naming the first problem.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from emfall.decision.rule import rule_kind
from emfall.decision.state import DecisionInput
from emfall.errors import EmfallError
from emfall.types import ACTION_KINDS, ActionKind

__all__ = [
    "BRANCHED_REPLY_SCHEMA",
    "COMPACT_FIELDS",
    "COMPACT_REPLY_SCHEMA",
    "REPLY_SCHEMA",
    "SYSTEM_PROMPT",
    "LlmReply",
    "ReplyError",
    "compact_system_prompt",
    "compact_user_prompt",
    "expected_numbers",
    "number_errors",
    "parse_compact_reply",
    "parse_reply",
    "user_prompt",
    "validate_compact_reply",
    "validate_reply",
]

#: Longest message accepted (characters).
MAX_MESSAGE_CHARS = 600
#: Longest message the constrained decoder lets a model write (characters).
MESSAGE_CAP_CHARS = 100

_NUM_OR_NULL: dict[str, Any] = {"type": ["number", "null"]}


def _vec_or_null(n: int) -> dict[str, Any]:
    return {
        "anyOf": [
            {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n},
            {"type": "null"},
        ]
    }


#: JSON Schema of the reply (used for llama.cpp's grammar and the servers' ``response_format``).
REPLY_SCHEMA: dict[str, Any] = {
    "type": "object",
    "additionalProperties": False,
    "required": [
        "decision",
        "track_id",
        "position_m",
        "distance_m",
        "t_drop_s",
        "cmd_vel",
        "subgoal_xy",
        "message",
    ],
    "properties": {
        "decision": {"type": "string", "enum": list(ACTION_KINDS)},
        "track_id": {"type": ["integer", "null"]},
        "position_m": _vec_or_null(2),
        "distance_m": _NUM_OR_NULL,
        "t_drop_s": _NUM_OR_NULL,
        "cmd_vel": _vec_or_null(3),
        "subgoal_xy": _vec_or_null(2),
        # A short cap: llama.cpp expands maxLength into nested rules (600 passes its depth
        # limit of 256), and a small model otherwise rambles until max_tokens.
        "message": {"type": "string", "minLength": 1, "maxLength": MESSAGE_CAP_CHARS},
    },
}


def _branch(
    decisions: list[str], null: tuple[str, ...], required: tuple[str, ...]
) -> dict[str, Any]:
    props: dict[str, Any] = dict(REPLY_SCHEMA["properties"])
    props["decision"] = {"type": "string", "enum": decisions}
    for key in null:
        props[key] = {"type": "null"}
    for key in required:  # not null in this branch
        spec = props[key]
        if "anyOf" in spec:
            props[key] = next(a for a in spec["anyOf"] if a.get("type") != "null")
        elif isinstance(spec.get("type"), list):
            props[key] = {"type": next(t for t in spec["type"] if t != "null")}
    return {**REPLY_SCHEMA, "properties": props}


#: The same reply, one branch per decision (``anyOf``): what the input makes null for that
#: decision is null in its branch (an alert carries no planner command, a follow no drop
#: time). Every reply it allows is valid under :data:`REPLY_SCHEMA` (all keys present); the
#: local backend's grammar uses it, so a small model cannot mix the decisions' fields. The
#: servers get :data:`REPLY_SCHEMA` (OpenAI's strict mode wants an object at the root).
BRANCHED_REPLY_SCHEMA: dict[str, Any] = {
    "anyOf": [
        _branch(["alert", "escalate"], ("cmd_vel", "subgoal_xy"),
                ("track_id", "position_m", "t_drop_s")),
        _branch(["follow"], ("t_drop_s",), ("track_id", "position_m")),
        _branch(["idle"], ("t_drop_s", "cmd_vel", "subgoal_xy"), ()),
    ]
}  # fmt: skip


#: The zero-shot prompt template (paper §III-D: an LLM conditioned on a predefined template).
#: Kept short: it is evaluated once per model load (llama.cpp reuses the cached prefix of the
#: prompt on every later call), but every token of it is attended to on every reply token.
SYSTEM_PROMPT = """\
You are the decision module of a home robot watching an elderly person with a mmWave radar. \
The input is the robot's state as JSON. Answer with one JSON object.

decision:
- "alert" if fall.kind is "fall" (the person has fallen);
- "escalate" if fall.kind is "long_lie" (still down);
- "follow" if fall is null, target.is_human is true and target.speed_mps > {moving:.2f};
- "idle" otherwise.

Copy numbers exactly from the input:
- alert/escalate: track_id, position_m, t_drop_s from fall; cmd_vel and subgoal_xy null.
- follow/idle: track_id and position_m from target (null if none); t_drop_s null; for \
follow cmd_vel and subgoal_xy from plan (null if no plan), for idle null.
- distance_m: the input's distance_m.
- message: one short sentence stating the decision and the position."""


def _round2(value: Any) -> Any:
    if isinstance(value, float):
        return round(value, 2)
    if isinstance(value, list):
        return [_round2(v) for v in value]
    if isinstance(value, dict):
        return {k: _round2(v) for k, v in value.items()}
    return value


def user_prompt(inp: DecisionInput) -> str:
    """The user turn: the input's JSON form, cut to what the decision and the reply's numbers
    need (fewer prompt tokens is most of a small local model's latency).

    Numbers are rounded to 2 decimals (cm, cm/s: inside the validation tolerance); positions
    are planar ``[x, y]`` (what the reply repeats); kept: the fall's kind, track id, drop time
    and position; the target's track id, position, speed, posture and ``is_human``; the
    distance; the planner's command and subgoal. Left out: the ``schema`` tag, times other
    than the drop, scores, confidences, heights, velocity vectors, the closing speed and the
    planner's mode and leader (the full form is in the logs, ``DecisionInput.to_dict``).
    """
    d = inp.to_dict()
    fall = d["fall"]
    if fall is not None:
        fall = {
            "kind": fall["kind"],
            "track_id": fall["track_id"],
            "t_drop_s": fall["t_drop_s"],
            "position_m": fall["position_m"][:2],
        }
    target = d["target"]
    if target is not None:
        target = {
            "track_id": target["track_id"],
            "position_m": target["position_m"][:2],
            "speed_mps": target["speed_mps"],
            "posture": target["posture"],
            "is_human": target["is_human"],
        }
    plan = d["plan"]
    if plan is not None:
        plan = {"cmd_vel": plan["cmd_vel"], "subgoal_xy": plan["subgoal_xy"]}
    compact = {"fall": fall, "target": target, "distance_m": d["distance_m"], "plan": plan}
    return json.dumps(_round2(compact), separators=(",", ":"))


class ReplyError(EmfallError, ValueError):
    """A reply that is not valid JSON, breaks the schema or disagrees with the input."""


@dataclass(frozen=True, slots=True)
class LlmReply:
    """A parsed reply (shape checked, not yet compared with the input)."""

    decision: ActionKind
    track_id: int | None
    position_m: tuple[float, ...] | None
    distance_m: float | None
    t_drop_s: float | None
    cmd_vel: tuple[float, ...] | None
    subgoal_xy: tuple[float, ...] | None
    message: str


def _strip_fences(text: str) -> str:
    t = text.strip()
    if t.startswith("```"):
        t = t.strip("`")
        if t.startswith("json"):
            t = t[4:]
    start, end = t.find("{"), t.rfind("}")
    return t[start : end + 1] if start >= 0 and end > start else t


def _opt_vec(d: dict[str, Any], key: str, n: int) -> tuple[float, ...] | None:
    v = d.get(key)
    if v is None:
        return None
    if not isinstance(v, list) or len(v) != n:
        raise ReplyError(f"reply key '{key}' must be an array of {n} numbers or null; got {v!r}")
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise ReplyError(f"reply key '{key}' must hold finite numbers; got {v!r}")
        out.append(float(x))
    return tuple(out)


def _opt_num(d: dict[str, Any], key: str) -> float | None:
    v = d.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ReplyError(f"reply key '{key}' must be a finite number or null; got {v!r}")
    return float(v)


def _reply_object(text: str) -> tuple[dict[str, Any], ActionKind]:
    """The reply's JSON object and its decision (code fences around it tolerated)."""
    try:
        d = json.loads(_strip_fences(text))
    except json.JSONDecodeError as exc:
        raise ReplyError(
            f"reply is not JSON ({exc.msg} at char {exc.pos}): {text[:80]!r}"
        ) from None
    if not isinstance(d, dict):
        raise ReplyError(f"reply must be a JSON object; got {type(d).__name__}")
    decision = d.get("decision")
    if decision not in ACTION_KINDS:
        raise ReplyError(f"reply decision must be one of {ACTION_KINDS}; got {decision!r}")
    return d, decision


def _message(d: dict[str, Any]) -> str:
    """The reply's message: present, not blank, at most ``MAX_MESSAGE_CHARS``."""
    message = d.get("message")
    if not isinstance(message, str) or not message.strip():
        raise ReplyError("reply message is missing or empty")
    if len(message) > MAX_MESSAGE_CHARS:
        raise ReplyError(f"reply message is {len(message)} chars; at most {MAX_MESSAGE_CHARS}")
    return message


def parse_reply(text: str) -> LlmReply:
    """Parse the model's text (tolerates code fences around the object)."""
    d, decision = _reply_object(text)
    tid = d.get("track_id")
    if tid is not None and (isinstance(tid, bool) or not isinstance(tid, int | float)):
        raise ReplyError(f"reply key 'track_id' must be an integer or null; got {tid!r}")
    if isinstance(tid, float):
        if not tid.is_integer():
            raise ReplyError(f"reply key 'track_id' must be an integer or null; got {tid!r}")
        tid = int(tid)
    message = _message(d)
    return LlmReply(
        decision=decision,
        track_id=tid,
        position_m=_opt_vec(d, "position_m", 2),
        distance_m=_opt_num(d, "distance_m"),
        t_drop_s=_opt_num(d, "t_drop_s"),
        cmd_vel=_opt_vec(d, "cmd_vel", 3),
        subgoal_xy=_opt_vec(d, "subgoal_xy", 2),
        message=message.strip(),
    )


def expected_numbers(inp: DecisionInput, moving_speed_mps: float) -> dict[str, Any]:
    """The reply fields the input determines (the reference for numerical accuracy).

    Keys whose value is ``None`` must be null in the reply; the 3-decimal rounding of the JSON
    form is what the model saw, so that is the reference.
    """
    d = inp.to_dict()
    kind = rule_kind(inp, moving_speed_mps)
    fall, target, plan = d["fall"], d["target"], d["plan"]
    out: dict[str, Any] = {"distance_m": d["distance_m"]}
    if kind in ("alert", "escalate"):
        out["track_id"] = fall["track_id"]
        out["position_m"] = fall["position_m"][:2]
        out["t_drop_s"] = fall["t_drop_s"]
        out["cmd_vel"] = None
        out["subgoal_xy"] = None
    else:
        out["track_id"] = None if target is None else target["track_id"]
        out["position_m"] = None if target is None else target["position_m"][:2]
        out["t_drop_s"] = None
        following = kind == "follow" and plan is not None
        out["cmd_vel"] = plan["cmd_vel"] if following else None
        out["subgoal_xy"] = plan["subgoal_xy"] if following else None
    return out


def _close(got: Any, want: Any, tol: float) -> bool:
    if want is None:
        return got is None
    if got is None:
        return False
    if isinstance(want, list):
        return len(got) == len(want) and all(
            abs(g - w) <= tol for g, w in zip(got, want, strict=False)
        )
    return bool(abs(float(got) - float(want)) <= tol)


def number_errors(
    reply: LlmReply,
    inp: DecisionInput,
    moving_speed_mps: float,
    tol: float,
    *,
    fields: tuple[str, ...] | None = None,
) -> list[str]:
    """The reply fields whose numbers disagree with the input (empty: all correct); only
    ``fields`` when given (a compact reply carries the track id and position only)."""
    want = expected_numbers(inp, moving_speed_mps)
    got = {
        "track_id": reply.track_id,
        "position_m": None if reply.position_m is None else list(reply.position_m),
        "distance_m": reply.distance_m,
        "t_drop_s": reply.t_drop_s,
        "cmd_vel": None if reply.cmd_vel is None else list(reply.cmd_vel),
        "subgoal_xy": None if reply.subgoal_xy is None else list(reply.subgoal_xy),
    }
    bad = []
    for key, w in want.items():
        if fields is not None and key not in fields:
            continue
        t = 0.0 if key == "track_id" else tol
        if not _close(got[key], w, t):
            bad.append(f"{key}: got {got[key]!r}, input says {w!r}")
    return bad


def validate_reply(
    text: str, inp: DecisionInput, *, moving_speed_mps: float, tolerance: float
) -> LlmReply:
    """Parse ``text`` and check it against ``inp`` (module docstring); raises ReplyError."""
    reply = parse_reply(text)
    want = rule_kind(inp, moving_speed_mps)
    if reply.decision != want:
        raise ReplyError(f"reply decision {reply.decision!r} disagrees with the input ({want!r})")
    bad = number_errors(reply, inp, moving_speed_mps, tolerance)
    if bad:
        raise ReplyError("reply numbers disagree with the input: " + "; ".join(bad))
    return reply


# --------------------------------------------------------------------------- compact reply
#
# A 135M-parameter model (the shipped SmolLM2) cannot read the JSON state nor write the
# eight-key reply: it copies the first numbers it sees and answers "alert" to everything
# (100 % fallback, measured). The compact form is what such a model can do: the state in one
# sentence of words and numbers, a reply of five keys (the person's id and planar position,
# one short sentence, the decision), examples in the system turn (evaluated once: llama.cpp
# keeps the system turn's KV cache across calls) and a grammar that writes the JSON's
# punctuation itself, so every reply parses. Validation is the same idea as the full
# reply's: the decision must equal the rule's, the id and position must be the input's.

#: Longest message the compact grammar lets a model write (characters).
COMPACT_MESSAGE_CHARS = 70

#: JSON Schema of the compact reply (key order = the order the grammar writes them: the
#: sentence before the decision, so the model has put the state in words before choosing).
COMPACT_REPLY_SCHEMA: dict[str, Any] = {
    "type": "object",
    "additionalProperties": False,
    "required": ["id", "x", "y", "message", "decision"],
    "properties": {
        "id": {"type": ["integer", "null"]},
        "x": _NUM_OR_NULL,
        "y": _NUM_OR_NULL,
        "message": {"type": "string", "minLength": 1, "maxLength": COMPACT_MESSAGE_CHARS},
        "decision": {"type": "string", "enum": list(ACTION_KINDS)},
    },
}

#: The fields of :class:`LlmReply` a compact reply carries (what numerical accuracy checks).
COMPACT_FIELDS: tuple[str, ...] = ("track_id", "position_m")


def _situation(inp: DecisionInput, moving_speed_mps: float) -> tuple[str, int | None, Any]:
    """``(what, track id, planar position)`` of the input: ``what`` is one of ``fall``,
    ``down``, ``walking``, ``still``, ``object``, ``nobody``."""
    if inp.fall is not None:
        what = "fall" if inp.fall.kind == "fall" else "down"
        return what, inp.fall.track_id, inp.fall.position_m[:2]
    t = inp.target
    if t is None:
        return "nobody", None, None
    if not t.is_human:
        return "object", t.track_id, t.position_m[:2]
    return ("walking" if t.speed_mps > moving_speed_mps else "still"), t.track_id, t.position_m[:2]


_SENTENCES = {
    "fall": "Person {i} has fallen at x={x:.2f} y={y:.2f}.",
    "down": "Person {i} is still lying on the floor at x={x:.2f} y={y:.2f}.",
    "walking": "Person {i} is walking at {v:.2f} m/s at x={x:.2f} y={y:.2f}.",
    "still": "Person {i} is standing still at x={x:.2f} y={y:.2f}.",
    "object": "Object {i} (not a person) is at x={x:.2f} y={y:.2f}.",
    "nobody": "Nobody is in view.",
}


def compact_user_prompt(inp: DecisionInput, moving_speed_mps: float) -> str:
    """The state in one sentence (:data:`_SENTENCES`): what the person does, their id, speed
    when walking and planar position, 2 decimals.

    "walking" is said when the rule's moving test holds (human, planar speed above
    ``moving_speed_mps``): the sentence names what the person does, the model still has to
    choose the decision from it (and is measured on that).
    """
    what, tid, xy = _situation(inp, moving_speed_mps)
    if xy is None:
        return _SENTENCES[what]
    speed = inp.target.speed_mps if inp.target is not None else 0.0
    return _SENTENCES[what].format(i=tid, x=float(xy[0]), y=float(xy[1]), v=speed)


#: The example replies' messages: the input sentence's own words, then ": " and the decision
#: word, which the decision that follows repeats (measured: a 135M model maps "...: follow."
#: to "follow" far more reliably than "...; following." to it).
_EXAMPLE_MESSAGES = {
    "fall": ("alert", "Person {i} has fallen at ({x:.2f}, {y:.2f}) m: alert the caregiver."),
    "down": (
        "escalate",
        "Person {i} is still lying on the floor at ({x:.2f}, {y:.2f}) m: escalate.",
    ),
    "walking": ("follow", "Person {i} is walking at ({x:.2f}, {y:.2f}) m: follow."),
    "still": ("idle", "Person {i} is standing still at ({x:.2f}, {y:.2f}) m: idle."),
}

#: The examples of the compact system turn: (situation, id, x, y, speed). Invented values.
#: Their order and wording matter to a 135M model more than their content: it leans to the
#: examples nearest the question and towards "alert". Measured on 20 saved fall + 20 move
#: instances (seed 0) and 12 invented sentences (ids 0-4): the previous list (fall, walking,
#: still, down, ..., ending on a lying person; messages "...; following.") followed 15 % of
#: the walking people; this one (walking first and in every third place, three of each
#: case, ids including 0, the tracker's first id) 100 %, and every fall. A person still
#: lying is still answered "alert" (the rule's "escalate" stands).
_EXAMPLES: tuple[tuple[str, int, float, float, float], ...] = (
    ("walking", 4, 3.10, 2.21, 0.85),
    ("fall", 2, 1.52, -0.70, 0.0),
    ("down", 1, 0.43, 1.90, 0.0),
    ("still", 3, 2.05, 0.37, 0.05),
    ("walking", 0, -0.80, 1.15, 0.62),
    ("down", 6, 2.20, -1.05, 0.0),
    ("fall", 0, 2.90, 3.40, 0.0),
    ("still", 7, 1.20, -1.60, 0.1),
    ("down", 5, 3.30, 0.25, 0.0),
    ("walking", 6, 1.75, 2.60, 1.02),
    ("fall", 3, 0.95, -1.30, 0.0),
)


def compact_system_prompt() -> str:
    """The compact system turn: the decision rule in words, then the examples (each a
    sentence of :func:`compact_user_prompt`'s form and its reply)."""
    lines = [
        'You are a home robot\'s safety module. Decide: a fall -> "alert"; still lying on '
        'the floor -> "escalate"; walking -> "follow"; otherwise "idle". Copy the id, '
        "x and y. Answer in JSON.",
        "Examples:",
    ]
    for what, i, x, y, v in _EXAMPLES:
        decision, msg = _EXAMPLE_MESSAGES[what]
        reply = {"id": i, "x": x, "y": y, "message": msg.format(i=i, x=x, y=y),
                 "decision": decision}  # fmt: skip
        sentence = _SENTENCES[what].format(i=i, x=x, y=y, v=v)
        lines.append(sentence + " => " + json.dumps(reply, separators=(",", ":")))
    return "\n".join(lines)


def parse_compact_reply(text: str) -> LlmReply:
    """Parse a compact reply (:data:`COMPACT_REPLY_SCHEMA`) into an :class:`LlmReply` whose
    other number fields are None."""
    d, decision = _reply_object(text)
    tid = d.get("id")
    if tid is not None and (isinstance(tid, bool) or not isinstance(tid, int)):
        raise ReplyError(f"reply key 'id' must be an integer or null; got {tid!r}")
    x, y = _opt_num(d, "x"), _opt_num(d, "y")
    if (x is None) != (y is None):
        raise ReplyError(f"reply keys 'x' and 'y' must both be numbers or both null; got {x}, {y}")
    message = _message(d)
    return LlmReply(
        decision=decision,
        track_id=tid,
        position_m=None if x is None or y is None else (x, y),
        distance_m=None,
        t_drop_s=None,
        cmd_vel=None,
        subgoal_xy=None,
        message=message.strip(),
    )


def validate_compact_reply(
    text: str, inp: DecisionInput, *, moving_speed_mps: float, tolerance: float
) -> LlmReply:
    """Parse a compact reply and check it against ``inp``: the rule's decision, the input's
    track id and planar position (within ``tolerance``), a message; raises ReplyError."""
    reply = parse_compact_reply(text)
    want = rule_kind(inp, moving_speed_mps)
    if reply.decision != want:
        raise ReplyError(f"reply decision {reply.decision!r} disagrees with the input ({want!r})")
    bad = number_errors(reply, inp, moving_speed_mps, tolerance, fields=COMPACT_FIELDS)
    if bad:
        raise ReplyError("reply numbers disagree with the input: " + "; ".join(bad))
    return reply
