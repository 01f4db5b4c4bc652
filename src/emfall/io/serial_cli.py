"""The radar's CLI port protocol: send one line, wait for ``Done``, raise on ``Error``.

The radar echoes each command, may print a prompt (``mmwDemo:/>``) and informational lines,
and ends its answer with ``Done`` or ``Error ...`` (or ``'x' is not recognized as a CLI
command``). :meth:`emfall.io.serial.SerialRadar.send_command` uses :func:`send_cli_command`.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from emfall.errors import RadarConfigError, RadarPortError
from emfall.io.serial_ports import READ_SIZE_MAX, SerialPort

__all__ = ["send_cli_command"]

_PROMPT_RE = re.compile(r"^\S*:/>\s*")
_NOT_RECOGNIZED_RE = re.compile(r"'([^']*)' is not recognized as a CLI command")


def send_cli_command(
    port: SerialPort,
    buffer: bytearray,
    text: str,
    *,
    where: str,
    port_name: str | None,
    timeout_s: float,
    clock: Callable[[], float],
) -> list[str]:
    """Send ``text`` on the CLI ``port`` and wait for ``Done``; return the answer lines before it.

    Parameters
    ----------
    port
        The open CLI port.
    buffer
        Bytes read from ``port`` but not yet consumed; updated in place, so what follows
        ``Done`` (or an error line) is kept for the next command.
    text
        The command, e.g. ``"sensorStop"`` (no newline).
    where
        How to name the line in errors.
    port_name
        The CLI port's path, for errors.
    timeout_s
        How long to wait for ``Done`` (s, on ``clock``).
    clock
        Monotonic clock (s).

    Raises
    ------
    RadarConfigError
        The radar answered ``Error ...`` or did not recognise the command.
    RadarPortError
        No ``Done`` within ``timeout_s``, or the port failed.
    """
    command = text.split()[0] if text.split() else text
    try:
        port.write(text.encode("ascii", "replace") + b"\n")
    except OSError as exc:
        raise RadarPortError(f"writing {where} to CLI port {port_name} failed: {exc}") from None
    deadline = clock() + timeout_s
    answer: list[str] = []
    while True:
        while b"\n" in buffer:
            end = buffer.index(b"\n")
            raw = bytes(buffer[:end])
            del buffer[: end + 1]
            reply = _PROMPT_RE.sub("", raw.decode("ascii", "replace").strip()).strip()
            if not reply or reply == text.strip():
                continue  # blank line, or the radar echoing the command
            if reply == "Done":
                return answer
            not_recognized = _NOT_RECOGNIZED_RE.search(reply)
            if reply.lower().startswith("error") or (
                not_recognized is not None
                and not_recognized.group(1).strip() in (command, text.strip())
            ):
                raise RadarConfigError(f"radar answered {reply!r} to {where}: {text}")
            answer.append(reply)
        if clock() > deadline:
            raise RadarPortError(
                f"radar did not answer {where} ({text!r}) within {timeout_s} s on CLI port "
                f"{port_name}; is it the CLI port, and is the radar powered and flashed?"
            )
        try:
            buffer += port.read(max(1, min(port.in_waiting, READ_SIZE_MAX)))
        except OSError as exc:
            raise RadarPortError(
                f"reading the answer to {where} from CLI port {port_name} failed: {exc}"
            ) from None
