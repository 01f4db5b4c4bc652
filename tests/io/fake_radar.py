"""A fake TI radar on two pseudo-terminals, for ``emfall.io.serial`` tests.

Each port is an ``os.openpty`` pair: the test (the "radar") holds the master, pyserial opens
the slave through a stable symlink (like udev's ``/dev/serial/by-id`` links), so the code
under test uses real pyserial on real ttys. ``unplug()`` closes the masters (reads on the
slave then fail with EIO, as a pulled USB-UART does) and removes the symlinks; ``replug()``
makes new pseudo-terminals and points the symlinks at them.

The CLI side runs a thread that answers every line like TI's CLI: it echoes the line, then
answers ``Done`` (or the configured reply, e.g. ``Error -1``; or nothing for "mute"
commands), then prints the ``mmwDemo:/>`` prompt.
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import tty
from pathlib import Path

import numpy as np

from emfall.io.ti import encode_frame
from emfall.types import POINT_DTYPE, RadarFrame

PROMPT = b"mmwDemo:/>"


class _Pty:
    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        # Raw before pyserial opens the slave: no echo, no CR/LF translation of frame bytes.
        tty.setraw(self.slave)
        self.name = os.ttyname(self.slave)

    def close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


class FakeRadar:
    """Two pseudo-terminal ports, ``cli_path`` and ``data_path`` (symlinks under ``root``).

    Parameters
    ----------
    root
        Directory for the port symlinks (e.g. pytest's ``tmp_path``).
    replies
        Command → answer line instead of ``Done`` (e.g. ``{"profileCfg": "Error -1"}``).
    mute
        Commands that get no answer at all (to provoke a timeout).
    """

    def __init__(
        self,
        root: Path,
        *,
        replies: dict[str, str] | None = None,
        mute: frozenset[str] = frozenset(),
    ) -> None:
        self.cli_path = str(root / "ttyRadarCli")
        self.data_path = str(root / "ttyRadarData")
        self.replies = dict(replies or {})
        self.mute = mute
        self.received: list[str] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._cli: _Pty | None = None
        self._data: _Pty | None = None
        self._thread: threading.Thread | None = None
        self.replug()

    # -------------------------------------------------------------- plugging

    def replug(self) -> None:
        """New pseudo-terminals behind the same symlinks (the radar comes back)."""
        self._cli, self._data = _Pty(), _Pty()
        for link, pty in ((self.cli_path, self._cli), (self.data_path, self._data)):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(link)
            os.symlink(pty.name, link)
        self._stop.clear()
        self._thread = threading.Thread(target=self._serve_cli, args=(self._cli,), daemon=True)
        self._thread.start()

    def unplug(self) -> None:
        """Close both masters and remove the symlinks (the USB cable is pulled)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        for link in (self.cli_path, self.data_path):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(link)
        for pty in (self._cli, self._data):
            if pty is not None:
                pty.close()
        self._cli = self._data = None

    def close(self) -> None:
        self.unplug()

    @property
    def plugged(self) -> bool:
        return self._data is not None

    # -------------------------------------------------------------- data side

    def send(self, data: bytes) -> None:
        """Write bytes on the data port (the radar streaming)."""
        if self._data is None:
            raise RuntimeError("fake radar is unplugged")
        view = memoryview(data)
        while view:
            n = os.write(self._data.master, view)
            view = view[n:]

    def commands(self) -> list[str]:
        with self._lock:
            return list(self.received)

    # -------------------------------------------------------------- CLI side

    def _serve_cli(self, pty: _Pty) -> None:
        buffer = b""
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([pty.master], [], [], 0.02)
                if not ready:
                    continue
                buffer += os.read(pty.master, 4096)
            except OSError:
                return
            while b"\n" in buffer:
                raw, buffer = buffer.split(b"\n", 1)
                line = raw.decode("ascii", "replace").strip()
                if not line:
                    continue
                with self._lock:
                    self.received.append(line)
                command = line.split()[0]
                if command in self.mute:
                    continue
                reply = self.replies.get(command, "Done")
                with contextlib.suppress(OSError):
                    os.write(pty.master, raw.strip() + b"\r\n" + reply.encode() + b"\r\n" + PROMPT)


def make_frame(frame_number: int, num_points: int) -> RadarFrame:
    """A RadarFrame with ``num_points`` points in front of the radar."""
    points = np.zeros(num_points, dtype=POINT_DTYPE)
    points["x"] = np.linspace(-1.0, 1.0, num_points)
    points["y"] = 2.0
    points["z"] = 0.5
    points["doppler"] = 0.25
    points["snr"] = 15.0
    points["noise"] = 30.0
    points["track_id"] = -1
    return RadarFrame(frame_number=frame_number, timestamp_s=0.0, points=points)


def frame_bytes(frame_number: int, num_points: int = 5, demo: str = "oob") -> bytes:
    """One encoded TI UART frame (out-of-box by default: released without latency)."""
    return encode_frame(make_frame(frame_number, num_points), demo=demo)
