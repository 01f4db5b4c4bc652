"""The emfall error hierarchy.

Every subclass also subclasses the natural built-in, so callers that catch ``ValueError``
or ``OSError`` keep working. Messages say what, where, what was expected and what came.
The CLI turns any ``EmfallError`` into one line on stderr and exit code 2.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "DatasetError",
    "DeliveryError",
    "DeviceNotConnectedError",
    "EmfallError",
    "FileFormatError",
    "FrameDecodeError",
    "OutboxError",
    "RadarConfigError",
    "RadarPortError",
    "RecordingError",
]


class EmfallError(Exception):
    """Base class of every expected emfall failure."""


class ConfigError(EmfallError, ValueError):
    """A configuration key or value is unknown or out of range."""


class FrameDecodeError(EmfallError, ValueError):
    """A TI UART frame is inconsistent.

    Parameters
    ----------
    reason
        What is wrong, e.g. ``"TLV 1020 declares 960 bytes past the frame end"``.
    offset
        Byte offset in the frame where the problem was found.
    """

    def __init__(self, reason: str, offset: int) -> None:
        super().__init__(f"{reason} (at byte {offset})")
        self.reason = reason
        self.offset = offset


class FileFormatError(EmfallError, ValueError):
    """A file exists but is not in the expected format."""


class DatasetError(EmfallError, ValueError):
    """A dataset directory is missing files or is inconsistent with its manifest."""


class RadarConfigError(EmfallError, ValueError):
    """A TI ``.cfg`` file is malformed, or the radar answered a line with ``Error``."""


class DeviceNotConnectedError(EmfallError, ConnectionError):
    """A device was used before ``connect()`` or after it went away."""


class RadarPortError(EmfallError, OSError):
    """A serial port is missing, busy, or not permitted."""


class RecordingError(EmfallError, OSError):
    """A recording file cannot be created or written (missing folder, permission, disk full)."""


class DeliveryError(EmfallError, ConnectionError):
    """An alert sink could not deliver (broker down, HTTP error, timeout); it is retried."""


class OutboxError(EmfallError, OSError):
    """The alert outbox file cannot be opened or written."""
