"""Recorded data as an evaluation dataset: your own radar recordings with fall labels.

A recorded dataset is a directory of recordings, each with a label::

    DIR/
      labels.csv                    optional: one row per recording (columns below)
      kitchen-fall-01.mcap          an emfall recording (``emfall record``)
      kitchen-fall-01.mcap.label.json   its label sidecar (when not in labels.csv)
      bedroom-sit-03.bin            a TI visualizer capture (.bin / .dat, raw UART bytes)
      bedroom-sit-03.bin.label.json
      hall-walk-07.npz              points per frame (NPZ layout, ``recorded_formats``)
      hall-walk-08.csv              points per frame (CSV layout, ``recorded_formats``)

A label (``<file>.label.json`` next to the recording, or a row of ``labels.csv`` whose
``file`` column names it)::

    {"label": "fall",              # "fall" or "non_fall" (required)
     "activity": "forward",        # what happened (default: the label)
     "fall_time_s": 4.2,           # impact time, seconds from the recording's first frame
     "scenario_type": "normal",    # normal / low_visibility / occlusion / anything (grouping)
     "subject_id": "P1", "room_id": "kitchen",
     "window_s": [2.7, 5.7]}       # the analysis window, s from the first frame (default:
                                   # 3 s around fall_time_s for falls, the whole recording
                                   # otherwise)

Recordings are read with ``emfall.io.replay.open_source`` (MCAP and raw TI captures; the TI
capture's frame period comes from the label's ``frame_period_s``, else the capture's CPU-cycle
time, else the config's ``radar.frame_period_s``) or
``emfall.eval.recorded_formats`` (NPZ, CSV). Robot poses come from ``/robot/odom`` in an MCAP
or ``T_WR`` in an NPZ; a recording without them is a fixed radar (identity pose).

:class:`RecordedDataset` behaves like the simulator's ``SimDataset`` (``len``, indexing,
``sequences`` of ``SequenceInfo``, ``select``) and each :class:`RecordedSequence` like its
``Sequence`` (``info``, ``timestamp_s``, ``radar_frames()``, ``robot_states()``, ``drop``),
so the same evaluation code runs on both. Recordings carry no per-point truth: methods that
need it (oracle tracks) do not apply.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.errors import DatasetError, EmfallError
from emfall.eval.recorded_formats import read_csv_frames, read_npz_frames
from emfall.sim.scenes.dataset import OBJECT_DTYPE, SequenceInfo
from emfall.types import RadarFrame, RobotState

__all__ = [
    "LABEL_SUFFIX",
    "RECORDING_SUFFIXES",
    "RecordedDataset",
    "RecordedSequence",
    "SequenceLabel",
    "load_recorded",
    "parse_label",
]

#: Sidecar suffix appended to the recording's file name.
LABEL_SUFFIX = ".label.json"
#: Recording file types a recorded dataset may hold.
RECORDING_SUFFIXES = (".mcap", ".bin", ".dat", ".npz", ".csv")
_LABELS = ("fall", "non_fall")
_DEFAULT_WINDOW_S = 3.0
#: Seconds before the impact labelled as the drop phase (training on recordings).
DROP_BEFORE_IMPACT_S = 0.5


@dataclass(frozen=True, slots=True)
class SequenceLabel:
    """The label of one recording (module docstring)."""

    label: str
    activity: str
    fall_time_s: float | None = None
    scenario_type: str = "recorded"
    subject_id: str = "unknown"
    room_id: str = "unknown"
    window_s: tuple[float, float] | None = None
    frame_period_s: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def is_fall(self) -> bool:
        """True for a fall recording."""
        return self.label == "fall"


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise DatasetError(f"{where}: {key} must be a finite number; got {value!r}")
    return float(value)


def parse_label(entry: dict[str, Any], where: str) -> SequenceLabel:
    """A :class:`SequenceLabel` from a sidecar dict or ``labels.csv`` row.

    Raises
    ------
    DatasetError
        Naming ``where`` (the sidecar or the CSV line) and the bad key.
    """
    label = entry.get("label")
    if label not in _LABELS:
        raise DatasetError(f"{where}: label must be one of {', '.join(_LABELS)}; got {label!r}")
    fall_time = entry.get("fall_time_s")
    fall_time_s = None if fall_time in (None, "") else _number(where, "fall_time_s", fall_time)
    window = entry.get("window_s")
    window_s: tuple[float, float] | None = None
    if window not in (None, ""):
        if not isinstance(window, list | tuple) or len(window) != 2:
            raise DatasetError(f"{where}: window_s must be [start, end]; got {window!r}")
        lo, hi = (_number(where, "window_s", v) for v in window)
        if not hi > lo:
            raise DatasetError(f"{where}: window_s must end after it starts; got {window!r}")
        window_s = (lo, hi)
    period = entry.get("frame_period_s")
    frame_period_s = None if period in (None, "") else _number(where, "frame_period_s", period)
    if frame_period_s is not None and frame_period_s <= 0:
        raise DatasetError(f"{where}: frame_period_s must be > 0; got {frame_period_s}")
    known = {"file", "label", "activity", "fall_time_s", "scenario_type", "subject_id",
             "room_id", "window_s", "frame_period_s"}  # fmt: skip
    return SequenceLabel(
        label=str(label),
        activity=str(entry.get("activity") or label),
        fall_time_s=fall_time_s,
        scenario_type=str(entry.get("scenario_type") or "recorded"),
        subject_id=str(entry.get("subject_id") or "unknown"),
        room_id=str(entry.get("room_id") or "unknown"),
        window_s=window_s,
        frame_period_s=frame_period_s,
        extra={k: v for k, v in entry.items() if k not in known},
    )


def _read_labels_csv(path: Path) -> dict[str, SequenceLabel]:
    out: dict[str, SequenceLabel] = {}
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        if not reader.fieldnames or "file" not in reader.fieldnames:
            raise DatasetError(f"{path} line 1: needs a 'file' column and a 'label' column")
        for line, row in enumerate(reader, start=2):
            entry: dict[str, Any] = {k: (v or "").strip() for k, v in row.items() if k}
            where = f"{path} line {line}"
            for key in ("fall_time_s", "frame_period_s"):
                if entry.get(key):
                    entry[key] = _csv_float(where, key, entry[key])
            lo, hi = entry.pop("window_start_s", ""), entry.pop("window_end_s", "")
            if lo or hi:
                entry["window_s"] = [
                    _csv_float(where, "window_start_s", lo),
                    _csv_float(where, "window_end_s", hi),
                ]
            out[entry["file"]] = parse_label(entry, where)
    return out


def _csv_float(where: str, key: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise DatasetError(f"{where}: {key} must be a number; got {text!r}") from None


class RecordedSequence:
    """One labelled recording, read into memory (arrays read-only)."""

    def __init__(
        self,
        info: SequenceInfo,
        label: SequenceLabel,
        frames: list[RadarFrame],
        robot_states: list[RobotState],
        t0_s: float,
    ) -> None:
        self.info = info
        self.label = label
        self.frames = tuple(frames)
        self._states = tuple(robot_states)
        self.t0_s = t0_s
        ts = np.array([f.timestamp_s for f in frames], dtype=np.float64)
        ts.flags.writeable = False
        self._t = ts
        objects = np.zeros(0, dtype=OBJECT_DTYPE)
        objects.flags.writeable = False
        #: The simulator's per-frame truth arrays a recording can fill: none (no objects).
        self.arrays: dict[str, NDArray[Any]] = {"objects": objects, "timestamp_s": ts}

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def timestamp_s(self) -> NDArray[np.float64]:
        """``(F,)`` frame times (s) on the recording's clock."""
        return self._t

    @property
    def drop(self) -> NDArray[np.bool_]:
        """``(F,)`` frames in the :data:`DROP_BEFORE_IMPACT_S` before the labelled impact
        (all False without a fall time): an approximation of the drop phase for training."""
        t_imp = self.info.meta.get("fall", {}).get("t_impact_s")
        if t_imp is None:
            return np.zeros(len(self), dtype=bool)
        drop = (self._t >= t_imp - DROP_BEFORE_IMPACT_S) & (self._t <= t_imp)
        return np.asarray(drop, dtype=bool)

    def radar_frames(self) -> Iterator[RadarFrame]:
        """The recorded frames (sensor frame)."""
        return iter(self.frames)

    def robot_states(self, *, odometry: bool = True) -> Iterator[RobotState]:
        """One robot state per frame: the last recorded pose at or before the frame's time
        (the first pose before that; the identity for a fixed radar)."""
        del odometry  # recordings only have what was recorded
        return iter(self._states)


def _align_states(times: NDArray[np.float64], states: list[RobotState]) -> list[RobotState]:
    if not states:
        return [RobotState(float(t), np.eye(4)) for t in times]
    st = np.array([s.timestamp_s for s in states])
    order = np.argsort(st, kind="stable")
    st = st[order]
    k = np.clip(np.searchsorted(st, times, side="right") - 1, 0, len(states) - 1)
    out = []
    for t, j in zip(times, k, strict=True):
        s = states[int(order[j])]
        out.append(RobotState(float(t), s.T_WR, s.vx, s.vy, s.wz))
    return out


def _read_recording(
    path: Path,
    label: SequenceLabel,
    frame_period_s: float | None,
    default_period_s: float | None = None,
) -> tuple[list[RadarFrame], list[RobotState]]:
    suffix = path.suffix.lower()
    if suffix == ".npz":
        frames, poses = read_npz_frames(path)
        states = (
            [RobotState(f.timestamp_s, T) for f, T in zip(frames, poses, strict=True)]
            if poses is not None
            else []
        )
        return frames, states
    if suffix == ".csv":
        return read_csv_frames(path), []
    from emfall.io.replay import open_source
    from emfall.io.replay_mcap import mcap_topics, read_odometry

    period = label.frame_period_s or frame_period_s
    frames = list(open_source(path, frame_period_s=period, default_period_s=default_period_s))
    odom: list[RobotState] = []
    if suffix == ".mcap" and "/robot/odom" in mcap_topics(path):
        odom = list(read_odometry(path))
    return frames, odom


class RecordedDataset:
    """A directory of labelled recordings (module docstring); sequences load on indexing."""

    def __init__(
        self,
        root: Path,
        files: list[Path],
        labels: list[SequenceLabel],
        *,
        frame_period_s: float | None = None,
        default_period_s: float | None = None,
    ) -> None:
        self.root = root
        self.files = files
        self.labels = labels
        self.frame_period_s = frame_period_s
        self.default_period_s = default_period_s
        self.sequences: list[SequenceInfo] = [
            self._info(f, lab) for f, lab in zip(files, labels, strict=True)
        ]

    def _info(self, path: Path, label: SequenceLabel, n_frames: int = 0,
              period: float = 0.0, t0: float = 0.0) -> SequenceInfo:  # fmt: skip
        meta: dict[str, Any] = {"format": path.suffix.lower().lstrip("."), **label.extra}
        if label.fall_time_s is not None:
            meta["fall"] = {"t_impact_s": t0 + label.fall_time_s}
        if label.window_s is not None:
            window = (t0 + label.window_s[0], t0 + label.window_s[1])
        elif label.fall_time_s is not None:
            mid = t0 + label.fall_time_s
            window = (mid - _DEFAULT_WINDOW_S / 2, mid + _DEFAULT_WINDOW_S / 2)
        else:
            window = (t0, math.inf)
        return SequenceInfo(
            seq_id=path.stem if path.suffix else path.name,
            file=str(path.relative_to(self.root)),
            label=label.label,
            activity=label.activity,
            scenario_type=label.scenario_type,
            scene=label.room_id,
            subject_id=label.subject_id,
            room_id=label.room_id,
            n_frames=n_frames,
            frame_period_s=period,
            event_window_s=window,
            meta=meta,
        )

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, index: int) -> RecordedSequence:
        path, label = self.files[index], self.labels[index]
        try:
            frames, states = _read_recording(
                path, label, self.frame_period_s, self.default_period_s
            )
        except EmfallError as exc:
            raise DatasetError(f"recording {path}: {exc}") from exc
        if not frames:
            raise DatasetError(f"recording {path} holds no radar frames")
        times = np.array([f.timestamp_s for f in frames], dtype=np.float64)
        t0 = float(times[0])
        period = float(np.median(np.diff(times))) if times.shape[0] > 1 else 0.0
        info = self._info(path, label, len(frames), period, t0)
        if not math.isfinite(info.event_window_s[1]):
            info = _with_window(info, (t0, float(times[-1]) + period))
        return RecordedSequence(info, label, frames, _align_states(times, states), t0)

    def __iter__(self) -> Iterator[RecordedSequence]:
        for i in range(len(self)):
            yield self[i]

    def select(self, **where: str) -> list[int]:
        """Indices of recordings whose label fields equal ``where`` (e.g. label="fall")."""
        return [
            i
            for i, s in enumerate(self.sequences)
            if all(getattr(s, k) == v for k, v in where.items())
        ]


def _with_window(info: SequenceInfo, window: tuple[float, float]) -> SequenceInfo:
    from dataclasses import replace

    return replace(info, event_window_s=window)


def load_recorded(
    root: str | Path,
    *,
    frame_period_s: float | None = None,
    default_period_s: float | None = None,
) -> RecordedDataset:
    """Open a directory of labelled recordings (module docstring).

    Parameters
    ----------
    root
        The directory.
    frame_period_s
        Frame period of raw TI captures without one in their label (s); ``None`` = the
        capture's own timing (see ``emfall.io.replay``).
    default_period_s
        Frame period (s) for frames of raw TI captures that carry no CPU-cycle time (3D
        People Tracking) when neither the label nor ``frame_period_s`` gives one: pass the
        config's ``radar.frame_period_s`` (``None`` = the replay's fixed default).

    Raises
    ------
    DatasetError
        Missing directory, no labelled recordings, a label that names a missing file, a
        recording without a label, or a malformed label (one line naming the file).
    """
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"recorded dataset directory {root} not found")
    table: dict[str, SequenceLabel] = {}
    csv_path = root / "labels.csv"
    if csv_path.exists():
        table = _read_labels_csv(csv_path)
        for name in table:
            if not (root / name).is_file():
                raise DatasetError(f"{csv_path} lists {name}, which is not in {root}")
    files: list[Path] = []
    labels: list[SequenceLabel] = []
    for path in sorted(root.rglob("*")):
        if not path.is_file() or path.suffix.lower() not in RECORDING_SUFFIXES:
            continue
        if path == csv_path:
            continue
        rel = str(path.relative_to(root))
        sidecar = path.with_name(path.name + LABEL_SUFFIX)
        if rel in table:
            label = table[rel]
        elif sidecar.exists():
            try:
                entry = json.loads(sidecar.read_text(encoding="utf-8"))
            except (OSError, json.JSONDecodeError) as exc:
                raise DatasetError(f"{sidecar} is not readable JSON: {exc}") from None
            if not isinstance(entry, dict):
                raise DatasetError(f"{sidecar} must hold a JSON object")
            label = parse_label(entry, str(sidecar))
        else:
            raise DatasetError(
                f"recording {path} has no label: add {sidecar.name} or a row in labels.csv"
            )
        files.append(path)
        labels.append(label)
    if not files:
        raise DatasetError(
            f"{root} holds no recordings ({', '.join(RECORDING_SUFFIXES)}) with labels"
        )
    return RecordedDataset(
        root, files, labels, frame_period_s=frame_period_s, default_period_s=default_period_s
    )
