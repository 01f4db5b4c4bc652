"""The outbox on a full disk: alerts still go out, the failure is reported, nothing is lost.

Two ways to fill the disk, the same scenario:

- ``tmpfs``: the outbox on a 1 MiB tmpfs mounted for the test (needs root and permission to
  mount; skipped otherwise); "full" = a filler file written until ``ENOSPC``, "space back" =
  the filler removed.
- ``rlimit``: in a child process, ``RLIMIT_FSIZE`` set to the outbox files' current size
  (``SIGXFSZ`` ignored, so a write past it fails with ``EFBIG``); "space back" = the limit
  lifted. Runs everywhere on Linux.

Scenario: three alerts stored and delivered; the disk fills; five alerts arrive while one of
the two sinks is also down: each goes out at once through the working sink (one critical log
line each), the outbox error is reported; space returns: the next alert stores the five kept
in memory, the down sink (back up) gets all nine in order from the outbox, the working sink
gets none twice.
"""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import os
import resource
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from emfall.actions import AlertDispatcher, AlertOutbox
from emfall.errors import DeliveryError


class RecordingSink:
    def __init__(self, name: str) -> None:
        self.name = name
        self.down = threading.Event()
        self.got: list[str] = []

    def deliver(self, payload: dict[str, Any]) -> None:
        if self.down.is_set():
            raise DeliveryError("down")
        self.got.append(str(payload["alert_id"]))

    def publish_event(self, event: dict[str, Any]) -> None: ...

    def publish_status(self, status: dict[str, Any]) -> None: ...

    def close(self) -> None: ...


def _p(i: int) -> dict[str, Any]:
    return {"alert_id": f"id{i}", "kind": "alert", "message": "x" * 400}


def scenario(folder: Path, fill: Callable[[], None], free: Callable[[], None]) -> dict[str, Any]:
    """Run the scenario with the outbox in ``folder``; what happened, as plain data."""
    box = AlertOutbox(folder / "outbox.sqlite")
    live, late = RecordingSink("live"), RecordingSink("late")
    d = AlertDispatcher(box, [live, late], retry_initial_s=0.05, retry_max_s=0.2)
    d.start()
    for i in range(3):
        d.submit(_p(i))
    ok_before = d.flush(10.0)
    fill()
    late.down.set()
    t0 = time.perf_counter()
    during = []
    for i in range(3, 8):
        during.append(d.submit(_p(i)))
    direct_ms = (time.perf_counter() - t0) / 5 * 1e3
    live_during = list(live.got)
    error_during = d.outbox_error
    pending_during = d.pending()
    time.sleep(0.3)  # the workers meet the full disk too: nothing may crash or repeat
    free()
    late.down.clear()
    d.submit(_p(8))
    ok_after = d.flush(10.0)
    left = d.close()
    rows = box.count_pending()
    stored = [a["alert_id"] for a in reversed(box.alerts(limit=100))]
    box.close()
    return {
        "ok_before": ok_before,
        "submit_during": during,
        "live_during": live_during,
        "error_during": error_during,
        "pending_during": pending_during,
        "direct_ms": direct_ms,
        "ok_after": ok_after,
        "error_after": d.outbox_error,
        "live": live.got,
        "late": late.got,
        "left": left,
        "rows_pending": rows,
        "stored": stored,
        "outbox_failures": d.outbox_failures,
        "workers_alive": all(t.is_alive() for t in d._threads) if not left else None,
    }


def _check(r: dict[str, Any]) -> None:
    ids = [f"id{i}" for i in range(9)]
    assert r["ok_before"]
    assert r["submit_during"] == [True] * 5
    assert r["error_during"] is not None  # reported while it lasts
    # The working sink had each alert the moment it was raised, although nothing was stored.
    assert r["live_during"] == ids[:8]
    assert r["pending_during"] == 5  # the down sink's five, kept in memory
    assert r["ok_after"]
    assert r["left"] == 0
    assert r["rows_pending"] == 0
    assert r["error_after"] is None
    assert r["live"] == ids  # none twice
    assert r["late"] == ids  # all, in order, from the outbox
    assert r["stored"] == ids  # the outbox resumed and holds every alert
    assert r["outbox_failures"] >= 5


@contextlib.contextmanager
def _tmpfs(where: Path, size: str) -> Iterator[Path]:
    where.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
        capture_output=True,
        text=True,
        check=False,
    )
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {res.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def _filler(folder: Path) -> tuple[Callable[[], None], Callable[[], None]]:
    filler = folder / "filler"

    def fill() -> None:
        fd = os.open(filler, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        try:
            for chunk in (65536, 4096, 512, 1):  # down to the last partial block
                with contextlib.suppress(OSError):
                    while True:
                        os.write(fd, b"\0" * chunk)
        finally:
            os.close(fd)
        with pytest.raises(OSError, match="No space left") as exc:
            (folder / "probe").write_bytes(b"\0" * 4096)
        assert exc.value.errno == errno.ENOSPC

    return fill, lambda: filler.unlink()


def test_outbox_on_a_full_tmpfs(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    with _tmpfs(tmp_path / "fs", "1m") as fs:
        fill, free = _filler(fs)
        with caplog.at_level(logging.CRITICAL, logger="emfall.actions"):
            r = scenario(fs, fill, free)
    _check(r)
    critical = [rec.getMessage() for rec in caplog.records if rec.levelno == logging.CRITICAL]
    for i in range(3, 8):  # one line per alert sent directly, naming it
        assert sum(f"delivering id{i} directly" in m for m in critical) == 1
    assert any("full" in m for m in critical)  # SQLite says "database or disk is full"


def _rlimit_child(folder: str) -> None:
    """Child process of the rlimit variant: prints the scenario's result as JSON."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    path = Path(folder)

    def fill() -> None:
        size = max(f.stat().st_size for f in path.iterdir())
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, hard))

    def free() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))

    logging.disable(logging.CRITICAL)
    print(json.dumps(scenario(path, fill, free)))


def test_outbox_past_a_file_size_limit(tmp_path: Path) -> None:
    res = subprocess.run(
        [sys.executable, __file__, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    _check(json.loads(res.stdout.strip().splitlines()[-1]))


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as _d:
        _rlimit_child(sys.argv[1] if len(sys.argv) > 1 else _d)
