"""The durable alert outbox: SQLite in WAL mode, written before any delivery.

Every alert and escalation is committed here (``put``) before a sink sees it, so a crash,
a SIGKILL or a power cut after ``put`` returns cannot lose it (``synchronous=FULL``: the
commit is on disk when ``put`` returns). Each configured sink has its own delivery row per
alert: delivered time, attempts, the next retry time (wall clock, so backoff carries across
restarts) and the last error. Acknowledgements (a caregiver pressed "acknowledge") are
recorded in their own table.

Tables::

    alerts(seq INTEGER PRIMARY KEY, alert_id TEXT UNIQUE, kind, created_s, payload JSON)
    deliveries(seq, sink, attempts, next_try_s, delivered_s, last_error)  PK (seq, sink)
    acks(alert_id PRIMARY KEY, acked_s, by)

``put`` is idempotent on ``alert_id``: the same alert submitted twice is stored once. The
outbox is safe to share between threads (one connection behind a lock).
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from emfall.errors import OutboxError

__all__ = ["AlertOutbox", "PendingDelivery"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS alerts (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    alert_id TEXT NOT NULL UNIQUE,
    kind TEXT NOT NULL,
    created_s REAL NOT NULL,
    payload TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS deliveries (
    seq INTEGER NOT NULL REFERENCES alerts(seq),
    sink TEXT NOT NULL,
    attempts INTEGER NOT NULL DEFAULT 0,
    next_try_s REAL NOT NULL,
    delivered_s REAL,
    last_error TEXT,
    PRIMARY KEY (seq, sink)
);
CREATE INDEX IF NOT EXISTS deliveries_pending ON deliveries (sink, delivered_s, seq);
CREATE TABLE IF NOT EXISTS acks (
    alert_id TEXT PRIMARY KEY,
    acked_s REAL NOT NULL,
    by TEXT NOT NULL
);
"""


@dataclass(frozen=True, slots=True)
class PendingDelivery:
    """One undelivered (alert, sink) pair, oldest first."""

    seq: int
    alert_id: str
    sink: str
    attempts: int
    next_try_s: float
    payload: dict[str, Any]


class AlertOutbox:
    """The SQLite outbox at ``path`` (created with its tables when missing).

    Parameters
    ----------
    path
        Database file; ``":memory:"`` for tests that need no durability.
    clock
        Wall-clock seconds (``time.time``); injectable for tests of the backoff.

    Raises
    ------
    OutboxError
        When the file cannot be opened or is not an emfall outbox.
    """

    def __init__(self, path: str | Path, *, clock: Callable[[], float] = time.time) -> None:
        self.path = str(path)
        self._clock = clock
        self._lock = threading.Lock()
        try:
            self._db = sqlite3.connect(
                self.path, timeout=10.0, isolation_level=None, check_same_thread=False
            )
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.executescript(_SCHEMA)
        except sqlite3.Error as exc:
            raise OutboxError(
                f"cannot open alert outbox {self.path}: {exc}; expected a writable SQLite file"
            ) from None

    # ------------------------------------------------------------------ writing

    def put(
        self, payload: dict[str, Any], sinks: Sequence[str], delivered: Sequence[str] = ()
    ) -> bool:
        """Store an alert for delivery to ``sinks``; return False if ``alert_id`` was known.

        ``delivered``: sinks among ``sinks`` that already have it (an alert delivered
        directly while the outbox could not be written, stored once it can). Committed (on
        disk) when this returns.
        """
        alert_id = str(payload["alert_id"])
        now = self._clock()
        with self._lock:
            try:
                self._db.execute("BEGIN IMMEDIATE")
                cur = self._db.execute(
                    "INSERT OR IGNORE INTO alerts (alert_id, kind, created_s, payload) "
                    "VALUES (?, ?, ?, ?)",
                    (alert_id, str(payload.get("kind", "alert")), now, json.dumps(payload)),
                )
                new = cur.rowcount == 1
                if new:
                    seq = cur.lastrowid
                    self._db.executemany(
                        "INSERT INTO deliveries (seq, sink, next_try_s, delivered_s, attempts) "
                        "VALUES (?, ?, ?, ?, ?)",
                        [
                            (seq, s, now, now if s in delivered else None, int(s in delivered))
                            for s in sinks
                        ],
                    )
                self._db.execute("COMMIT")
            except sqlite3.Error as exc:
                self._rollback()
                raise OutboxError(f"cannot write alert {alert_id} to {self.path}: {exc}") from None
        return new

    def mark_delivered(self, seq: int, sink: str) -> None:
        """Record that ``sink`` delivered alert ``seq``."""
        self._write(
            "UPDATE deliveries SET delivered_s = ?, attempts = attempts + 1, last_error = NULL "
            "WHERE seq = ? AND sink = ?",
            (self._clock(), seq, sink),
        )

    def mark_failed(self, seq: int, sink: str, error: str, retry_in_s: float) -> None:
        """Record a failed attempt; the next one is due ``retry_in_s`` from now."""
        self._write(
            "UPDATE deliveries SET attempts = attempts + 1, next_try_s = ?, last_error = ? "
            "WHERE seq = ? AND sink = ?",
            (self._clock() + retry_in_s, error[:500], seq, sink),
        )

    def record_ack(self, alert_id: str, by: str = "caregiver") -> bool:
        """Record an acknowledgement; False if the alert is unknown or was already acked."""
        with self._lock:
            known = self._db.execute(
                "SELECT 1 FROM alerts WHERE alert_id = ?", (alert_id,)
            ).fetchone()
            if known is None:
                return False
        cur = self._write(
            "INSERT OR IGNORE INTO acks (alert_id, acked_s, by) VALUES (?, ?, ?)",
            (alert_id, self._clock(), by[:100]),
        )
        return cur == 1

    # ------------------------------------------------------------------ reading

    def pending(self, sink: str, limit: int = 100) -> list[PendingDelivery]:
        """Undelivered alerts of ``sink`` in the order they were stored (due or not)."""
        with self._lock:
            rows = self._db.execute(
                "SELECT d.seq, a.alert_id, d.attempts, d.next_try_s, a.payload "
                "FROM deliveries d JOIN alerts a ON a.seq = d.seq "
                "WHERE d.sink = ? AND d.delivered_s IS NULL ORDER BY d.seq LIMIT ?",
                (sink, limit),
            ).fetchall()
        return [
            PendingDelivery(int(seq), str(aid), sink, int(n), float(nt), json.loads(p))
            for seq, aid, n, nt, p in rows
        ]

    def count_pending(self, sink: str | None = None) -> int:
        """Undelivered (alert, sink) pairs, for one sink or all."""
        sql = "SELECT COUNT(*) FROM deliveries WHERE delivered_s IS NULL"
        args: tuple[str, ...] = ()
        if sink is not None:
            sql += " AND sink = ?"
            args = (sink,)
        with self._lock:
            (n,) = self._db.execute(sql, args).fetchone()
        return int(n)

    def alerts(self, limit: int = 50) -> list[dict[str, Any]]:
        """The latest alerts, newest first, each with ``delivered`` (sink → bool) and ``ack``."""
        with self._lock:
            rows = self._db.execute(
                "SELECT a.seq, a.payload, k.acked_s, k.by FROM alerts a "
                "LEFT JOIN acks k ON k.alert_id = a.alert_id ORDER BY a.seq DESC LIMIT ?",
                (limit,),
            ).fetchall()
            out: list[dict[str, Any]] = []
            for seq, payload, acked_s, by in rows:
                sinks = self._db.execute(
                    "SELECT sink, delivered_s IS NOT NULL FROM deliveries WHERE seq = ?", (seq,)
                ).fetchall()
                item = json.loads(payload)
                item["delivered"] = {s: bool(d) for s, d in sinks}
                item["ack"] = None if acked_s is None else {"acked_s": acked_s, "by": by}
                out.append(item)
        return out

    def close(self) -> None:
        """Checkpoint the WAL and close the file."""
        with self._lock:
            # Another process may hold it; the WAL is checkpointed next time then.
            with contextlib.suppress(sqlite3.Error):
                self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            self._db.close()

    # ------------------------------------------------------------------ helpers

    def _write(self, sql: str, args: tuple[Any, ...]) -> int:
        with self._lock:
            try:
                cur = self._db.execute(sql, args)
            except sqlite3.Error as exc:
                raise OutboxError(f"cannot update alert outbox {self.path}: {exc}") from None
            return int(cur.rowcount)

    def _rollback(self) -> None:
        with contextlib.suppress(sqlite3.Error):  # no transaction was open
            self._db.execute("ROLLBACK")
