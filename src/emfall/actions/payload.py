"""The alert message every sink delivers: one JSON object per alert or escalation.

``alert_payload`` turns an :class:`emfall.types.Action` into a plain dict (schema
``emfall.alert/1``, documented in docs/runtime.md). ``alert_id`` is the de-duplication key:
delivery is at-least-once, so a receiver may see the same alert twice and must keep the
first. ``time`` is the wall-clock time with its time zone (for the person reading it);
``t_source_s`` the source's monotonic timestamp (for matching against recordings).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
from typing import Any

import numpy as np

from emfall.types import Action

__all__ = ["ALERT_KINDS", "SCHEMA", "alert_payload", "encode_payload", "fallback_alert_id"]

#: Action kinds that go through the outbox (durable, retried, acknowledged).
ALERT_KINDS: tuple[str, ...] = ("alert", "escalate")
SCHEMA = "emfall.alert/1"


def fallback_alert_id(action: Action, *, site: str, device: str) -> str:
    """A stable id for an alert that came without one (the same action gives the same id)."""
    key = f"{site}/{device}/{action.kind}/{action.track_id}/{action.timestamp_s:.3f}"
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def alert_payload(
    action: Action, *, site: str, device: str, wall_time_s: float, session: str = ""
) -> dict[str, Any]:
    """The JSON-ready message of ``action`` (an ``alert`` or ``escalate``).

    Parameters
    ----------
    action
        The decision stage's output.
    site, device
        Where it comes from (also the MQTT topic levels).
    wall_time_s
        Seconds since the Unix epoch when the alert was raised (``time.time()``).
    session
        The run's id (``emfall run`` sets its start time). The decision stage's ids are
        stable within a recording (``fall-<track>-<t_drop ms>``) and repeat after a restart
        or on another device; the global ``alert_id`` is ``<site>:<device>:<session>:<id>``
        so those never collide, while a re-sent alert (from the outbox) keeps its id.
    """
    event_id = action.alert_id or fallback_alert_id(action, site=site, device=device)
    prefix = f"{site}:{device}:{session}:" if session else ""
    alert_id = prefix + event_id
    annotates = None if action.annotates is None else prefix + action.annotates
    position = None if action.position is None else [round(float(v), 3) for v in action.position]
    evidence = {
        str(k): (float(v) if np.isfinite(float(v)) else None) for k, v in action.evidence.items()
    }
    when = dt.datetime.fromtimestamp(wall_time_s, tz=dt.UTC).astimezone()
    return {
        "schema": SCHEMA,
        "alert_id": alert_id,
        "event_id": event_id,
        "kind": action.kind,
        "message": action.message,
        "site": site,
        "device": device,
        "track_id": action.track_id,
        "time": when.isoformat(timespec="milliseconds"),
        "wall_time_s": round(wall_time_s, 3),
        "t_source_s": round(float(action.timestamp_s), 3),
        "position_m": position,
        "evidence": evidence,
        "policy": action.policy,
        "fallback": action.fallback,
        "annotates": annotates,
    }


def encode_payload(payload: dict[str, Any]) -> bytes:
    """UTF-8 JSON with sorted keys (the bytes a webhook signature covers)."""
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()
