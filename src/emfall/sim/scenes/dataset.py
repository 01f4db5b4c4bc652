"""EM-Fall-Home-sim: the simulated counterpart of the paper's EM-Fall-Home dataset.

On-disk format (``format = "emfall-home-sim/1"``), one directory::

    DIR/
      manifest.json          every sequence: ids, class, scenario, subject, room, event times
      DATASET.md             this description, written next to the data
      sequences/<id>.npz     one uncompressed NumPy archive per sequence (np.load, no pickle)
      mcap/<id>.mcap         optional (``--format npz,mcap``): the same frames as MCAP

Arrays in ``sequences/<id>.npz`` (F frames, P points in all, M object rows):

=================  ======================  ==================================================
key                shape, dtype            meaning
=================  ======================  ==================================================
points             (P,) POINT_DTYPE        all frames' points, sensor frame {S}, concatenated
labels             (P,) LABEL_DTYPE        per-point truth: object id, ObjectKind, BodyPart
frame_offsets      (F+1,) int64            frame i's points are points[off[i]:off[i+1]]
frame_number       (F,) int64              radar frame counter
timestamp_s        (F,) float64            seconds from the sequence start
objects            (M,) OBJECT_DTYPE       per frame and object: activity, fall phase, centre,
                                           velocity, top height, heading (world frame {W})
activity_vocab     (A,) str                names of the ``objects["activity"]`` codes
T_WR               (F, 4, 4) float64       true robot pose (robot {R} → world {W})
T_WR_odom          (F, 4, 4) float64       odometry pose (with drift), what a robot would know
T_WS               (F, 4, 4) float64       true sensor pose incl. gait bob (sensor {S} → {W})
twist              (F, 3) float32          robot planar twist vx, vy (m/s, {R}), wz (rad/s)
camera_visible     (F,) bool               would an RGB camera see the scene
fall_phase         (F,) uint8              main subject's phase, index into vocab.fall_phase
drop               (F,) bool               main subject in the "drop" phase (MLP positives)
=================  ======================  ==================================================

Splits must keep subjects apart: every sequence names its ``subject_id`` and ``room_id``.
Every manifest entry also records its radar ``setup`` (``platform`` robot or fixed,
``height_m``, ``tilt_deg``, ``frame_period_s``, firmware ``profile`` 3dpt or minor_motion;
drawn from the mix in ``generator.setup_mix``, see ``emfall.sim.scenes.setups``) and, for
falls, ``fall.style`` (normal, controlled: a 1.5–2 s descent, or against_furniture, with
``ends_against`` naming the furniture).
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from collections.abc import Iterator
from collections.abc import Sequence as Seq
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.errors import DatasetError
from emfall.sim.scenes.truth import FALL_PHASES, LABEL_DTYPE, FrameTruth, ObjectTruth, SimFrame
from emfall.types import POINT_DTYPE, RadarFrame, RobotState

__all__ = [
    "DATASET_FORMAT",
    "OBJECT_DTYPE",
    "Sequence",
    "SequenceInfo",
    "SimDataset",
    "frames_to_arrays",
    "load",
    "write_sequence",
]

DATASET_FORMAT = "emfall-home-sim/1"

#: Per (frame, object) truth rows. ``kind`` 0 = person, 1 = pet; ``activity`` and
#: ``fall_phase`` index the manifest's vocabularies.
OBJECT_DTYPE = np.dtype(
    [
        ("frame", "<i4"),
        ("object_id", "<i4"),
        ("kind", "u1"),
        ("activity", "u1"),
        ("fall_phase", "u1"),
        ("cx", "<f4"),
        ("cy", "<f4"),
        ("cz", "<f4"),
        ("vx", "<f4"),
        ("vy", "<f4"),
        ("vz", "<f4"),
        ("top_z", "<f4"),
        ("heading", "<f4"),
    ]
)

_KINDS = ("person", "pet")
_REQUIRED_KEYS = (
    "points",
    "labels",
    "frame_offsets",
    "frame_number",
    "timestamp_s",
    "objects",
    "T_WR",
    "T_WR_odom",
    "T_WS",
    "twist",
    "camera_visible",
    "fall_phase",
    "drop",
    "activity_vocab",
)


def frames_to_arrays(
    frames: Seq[SimFrame],
    activity_vocab: list[str],
    *,
    main_object_id: int = 0,
    odom: Seq[RobotState] | None = None,
    sensor_poses: Seq[NDArray[np.float64]] | None = None,
) -> dict[str, NDArray[Any]]:
    """Pack simulated frames into the arrays of one sequence file.

    ``activity_vocab`` grows in place when a new activity name appears.
    """
    n = len(frames)
    counts = np.array([f.frame.num_points for f in frames], dtype=np.int64)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    points = (
        np.concatenate([f.frame.points for f in frames]) if n else np.zeros(0, dtype=POINT_DTYPE)
    )
    labels = np.concatenate([f.labels for f in frames]) if n else np.zeros(0, dtype=LABEL_DTYPE)
    phase_index = {p: i for i, p in enumerate(FALL_PHASES)}

    rows: list[tuple[Any, ...]] = []
    main_phase = np.zeros(n, dtype=np.uint8)
    for i, f in enumerate(frames):
        for o in f.truth.objects:
            if o.activity not in activity_vocab:
                activity_vocab.append(o.activity)
            ph = phase_index[o.fall_phase]
            if o.object_id == main_object_id:
                main_phase[i] = ph
            rows.append(
                (
                    i,
                    o.object_id,
                    _KINDS.index(o.kind),
                    activity_vocab.index(o.activity),
                    ph,
                    *o.centre,
                    *o.velocity,
                    o.top_z,
                    o.heading_rad,
                )
            )
    objects = np.array(rows, dtype=OBJECT_DTYPE) if rows else np.zeros(0, OBJECT_DTYPE)
    T_WR = np.array([np.asarray(f.truth.robot.T_WR) for f in frames]).reshape(n, 4, 4)
    odom_T = (
        np.array([np.asarray(s.T_WR) for s in odom]).reshape(n, 4, 4) if odom is not None else T_WR
    )
    T_WS = (
        np.array([np.asarray(p) for p in sensor_poses]).reshape(n, 4, 4)
        if sensor_poses is not None
        else T_WR
    )
    twist = np.array(
        [[f.truth.robot.vx, f.truth.robot.vy, f.truth.robot.wz] for f in frames], dtype=np.float32
    ).reshape(n, 3)
    return {
        "points": points,
        "labels": labels,
        "frame_offsets": offsets,
        "frame_number": np.array([f.frame.frame_number for f in frames], dtype=np.int64),
        "timestamp_s": np.array([f.frame.timestamp_s for f in frames], dtype=np.float64),
        "objects": objects,
        "T_WR": T_WR.astype(np.float64),
        "T_WR_odom": odom_T.astype(np.float64),
        "T_WS": T_WS.astype(np.float64),
        "twist": twist,
        "camera_visible": np.array([f.truth.camera_visible for f in frames], dtype=bool),
        "fall_phase": main_phase,
        "drop": main_phase == phase_index["drop"],
        "activity_vocab": np.array(activity_vocab, dtype=np.str_),
    }


def write_sequence(path: Path, arrays: dict[str, NDArray[Any]]) -> None:
    """Write one sequence archive atomically (a crash never leaves half a file)."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        np.savez(fh, **arrays)  # type: ignore[arg-type]
    os.replace(tmp, path)


@dataclass(frozen=True, slots=True)
class SequenceInfo:
    """One manifest entry."""

    seq_id: str
    file: str
    label: str
    activity: str
    scenario_type: str
    scene: str
    subject_id: str
    room_id: str
    n_frames: int
    frame_period_s: float
    event_window_s: tuple[float, float]
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def is_fall(self) -> bool:
        """True for fall sequences."""
        return self.label == "fall"


class Sequence:
    """One loaded sequence: frames, per-frame truth and labels (arrays are read-only)."""

    def __init__(self, info: SequenceInfo, arrays: dict[str, NDArray[Any]]):
        self.info = info
        self.arrays = arrays
        self._activity_vocab = [str(a) for a in arrays["activity_vocab"]]

    def __len__(self) -> int:
        return int(self.arrays["frame_number"].shape[0])

    @property
    def drop(self) -> NDArray[np.bool_]:
        """``(F,)`` drop-phase label of the main subject (the MLP's positives)."""
        return self.arrays["drop"]

    @property
    def timestamp_s(self) -> NDArray[np.float64]:
        """``(F,)`` frame times (s)."""
        return self.arrays["timestamp_s"]

    def frame_points(self, i: int) -> NDArray[np.void]:
        """Points of frame ``i`` (sensor frame)."""
        off = self.arrays["frame_offsets"]
        return self.arrays["points"][off[i] : off[i + 1]]

    def frame_labels(self, i: int) -> NDArray[np.void]:
        """Per-point truth labels of frame ``i``."""
        off = self.arrays["frame_offsets"]
        return self.arrays["labels"][off[i] : off[i + 1]]

    def radar_frames(self) -> Iterator[RadarFrame]:
        """The frames as ``RadarFrame`` values, as a real radar would deliver them."""
        fn, ts = self.arrays["frame_number"], self.arrays["timestamp_s"]
        for i in range(len(self)):
            yield RadarFrame(
                frame_number=int(fn[i]),
                timestamp_s=float(ts[i]),
                points=self.frame_points(i),
                frame_period_s=self.info.frame_period_s,
            )

    def robot_states(self, *, odometry: bool = True) -> Iterator[RobotState]:
        """Per-frame robot states (odometry by default; ``odometry=False`` for truth)."""
        T = self.arrays["T_WR_odom" if odometry else "T_WR"]
        tw, ts = self.arrays["twist"], self.arrays["timestamp_s"]
        for i in range(len(self)):
            yield RobotState(float(ts[i]), T[i], float(tw[i, 0]), float(tw[i, 1]), float(tw[i, 2]))

    def sim_frames(self) -> Iterator[SimFrame]:
        """Frames with their full truth, rebuilt from the archive."""
        objects = self.arrays["objects"]
        by_frame = np.searchsorted(objects["frame"], np.arange(len(self) + 1))
        robots = list(self.robot_states(odometry=False))
        cam = self.arrays["camera_visible"]
        for i, frame in enumerate(self.radar_frames()):
            rows = objects[by_frame[i] : by_frame[i + 1]]
            objs = tuple(
                ObjectTruth(
                    object_id=int(r["object_id"]),
                    kind="person" if r["kind"] == 0 else "pet",
                    activity=self._activity_vocab[int(r["activity"])],
                    fall_phase=FALL_PHASES[int(r["fall_phase"])],
                    centre=np.array([r["cx"], r["cy"], r["cz"]], dtype=np.float64),
                    velocity=np.array([r["vx"], r["vy"], r["vz"]], dtype=np.float64),
                    top_z=float(r["top_z"]),
                    heading_rad=float(r["heading"]),
                )
                for r in rows
            )
            truth = FrameTruth(frame.timestamp_s, objs, robots[i], bool(cam[i]))
            yield SimFrame(frame, truth, self.frame_labels(i))


class SimDataset:
    """A loaded EM-Fall-Home-sim directory; sequences load lazily on indexing."""

    def __init__(self, root: Path, manifest: dict[str, Any]) -> None:
        self.root = root
        self.manifest = manifest
        try:
            vocab = manifest["vocab"]["activity"]
            entries = manifest["sequences"]
        except (KeyError, TypeError) as exc:
            raise DatasetError(
                f"{root / 'manifest.json'} lacks vocab.activity or sequences: {exc}"
            ) from None
        if not isinstance(vocab, list) or not isinstance(entries, list):
            raise DatasetError(
                f"{root / 'manifest.json'}: vocab.activity and sequences must be lists"
            )
        self.activity_vocab: list[str] = [str(a) for a in vocab]
        self.sequences: list[SequenceInfo] = [_info(e) for e in entries]

    def __len__(self) -> int:
        return len(self.sequences)

    def __getitem__(self, index: int) -> Sequence:
        info = self.sequences[index]
        path = self.root / info.file
        try:
            # the handle is ours, so a damaged archive never leaves the file open
            with path.open("rb") as fh, np.load(fh, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except FileNotFoundError:
            raise DatasetError(f"sequence file {path} listed in the manifest is missing") from None
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise DatasetError(f"sequence file {path} is not a NumPy archive: {exc}") from None
        missing = [k for k in _REQUIRED_KEYS if k not in arrays]
        if missing:
            raise DatasetError(f"sequence file {path} lacks arrays {', '.join(missing)}")
        if arrays["frame_number"].shape[0] != info.n_frames:
            raise DatasetError(
                f"sequence file {path} holds {arrays['frame_number'].shape[0]} frames; "
                f"the manifest says {info.n_frames}"
            )
        for a in arrays.values():
            a.flags.writeable = False
        return Sequence(info, arrays)

    def __iter__(self) -> Iterator[Sequence]:
        for i in range(len(self)):
            yield self[i]

    def select(self, **where: str) -> list[int]:
        """Indices of sequences whose manifest fields equal ``where`` (e.g. label="fall")."""
        return [
            i
            for i, s in enumerate(self.sequences)
            if all(getattr(s, k) == v for k, v in where.items())
        ]


#: The JSON type each manifest field must have (bool is rejected where a number is expected).
_FIELD_TYPES: dict[str, tuple[type, ...]] = {
    "seq_id": (str,),
    "file": (str,),
    "label": (str,),
    "activity": (str,),
    "scenario_type": (str,),
    "scene": (str,),
    "subject_id": (str,),
    "room_id": (str,),
    "n_frames": (int,),
    "frame_period_s": (int, float),
}


def _info(entry: object) -> SequenceInfo:
    if not isinstance(entry, dict):
        raise DatasetError(f"manifest entry {entry!r:.40} is not an object")
    name = entry.get("seq_id", "?")
    known = {f for f in SequenceInfo.__dataclass_fields__ if f != "meta"}
    try:
        kwargs = {k: entry[k] for k in known}
    except KeyError as exc:
        raise DatasetError(f"manifest entry {name} lacks {exc}") from None
    for key, types in _FIELD_TYPES.items():
        value = kwargs[key]
        if isinstance(value, bool) or not isinstance(value, types):
            expected = " or ".join(t.__name__ for t in types)
            raise DatasetError(f"manifest entry {name}: {key} = {value!r:.40}; expected {expected}")
    if kwargs["n_frames"] < 0:
        raise DatasetError(f"manifest entry {name}: n_frames = {kwargs['n_frames']}; expected >= 0")
    window = kwargs["event_window_s"]
    if (
        not isinstance(window, list | tuple)
        or len(window) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in window)
    ):
        raise DatasetError(
            f"manifest entry {name}: event_window_s = {window!r:.40}; expected [start, end] in s"
        )
    kwargs["event_window_s"] = (float(window[0]), float(window[1]))
    return SequenceInfo(**kwargs, meta={k: v for k, v in entry.items() if k not in known})


def load(root: str | Path) -> SimDataset:
    """Open an EM-Fall-Home-sim directory written by ``emfall dataset make``.

    Raises
    ------
    DatasetError
        When the directory or its manifest is missing or not of this format.
    """
    root = Path(root)
    manifest_path = root / "manifest.json"
    if not root.is_dir():
        raise DatasetError(f"dataset directory {root} not found")
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DatasetError(
            f"{manifest_path} not found; expected a directory written by 'emfall dataset make'"
        ) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{manifest_path} is not valid JSON (UTF-8): {exc}") from None
    if not isinstance(manifest, dict):
        raise DatasetError(f"{manifest_path} holds a {type(manifest).__name__}; expected an object")
    if manifest.get("format") != DATASET_FORMAT:
        raise DatasetError(
            f"{manifest_path} has format {manifest.get('format')!r}; expected {DATASET_FORMAT!r}"
        )
    return SimDataset(root, manifest)
