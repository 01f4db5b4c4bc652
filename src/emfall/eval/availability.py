"""Cross-modality availability per scene family (the paper's S1–S8 comparison, issue 11 §5b).

The paper compares the radar with an RGB-D camera (YOLO-Pose and the same temporal head) and
a 2-D LiDAR (DR-SPAAM). We have neither sensor, so this module does not detect anything with
them: it reports the *availability* side, meaning which fall events each modality could
observe, with geometric visibility models computed from the dataset's manifest. The report
labels the camera and LiDAR rows as such.

All three sensors ride on the same robot, at the radar's pose (``radar_xy_yaw``) when the fall
happens (``event_xy``):

- **camera** (D455-like): the scene is lit (``dark`` false: the dataset's
  ``camera_visible``); the person is inside the horizontal field of view (87°) and the depth
  range (0.4–6 m); and the line of sight from the camera (at the mount height) to the lying
  body's keypoints (0.1–0.4 m above the floor) clears the occluder, if the scene has one, for
  at least half of them. The occluder is taken at the middle of the simulator's 0.5–0.9 m in
  front of the person, with its kind's height: sofa back 0.9 m, cabinet 1.0 m, curtain 2.0 m.
- **2-D LiDAR** (leg detector): a scan plane at 0.3 m must reach the standing person's legs
  before the fall (within 0.1–25 m, a 270° field of view). Any occluder of the dataset
  stands on the floor and rises above 0.3 m, so it blocks the legs; light does not matter.
  Other furniture is not modelled, which is generous to both the camera and the LiDAR.
- **radar**: our pipeline's detection. It is the share of the family's fall sequences that
  EM-Fall detected, pooled over the protocol's test sets.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "OCCLUDER_HEIGHT_M",
    "FamilyAvailability",
    "availability_markdown",
    "availability_table",
    "camera_sees_fall",
    "lidar_sees_legs",
    "radar_verdicts",
]

#: Heights of the simulator's occluders (``emfall.sim.scenes.sequences.occluder_between``).
OCCLUDER_HEIGHT_M: dict[str, float] = {"sofa_back": 0.9, "cabinet": 1.0, "curtain": 2.0}
#: Distance of the occluder in front of the person (the middle of the simulator's draw).
OCCLUDER_AHEAD_M = 0.7
CAMERA_HFOV_DEG = 87.0
CAMERA_RANGE_M = (0.4, 6.0)
LYING_KEYPOINTS_M = (0.1, 0.18, 0.25, 0.32, 0.4)
LIDAR_PLANE_M = 0.3
LIDAR_RANGE_M = (0.1, 25.0)
LIDAR_FOV_DEG = 270.0


def _bearing_ok(sensor_xyyaw: Sequence[float], target_xy: Sequence[float], fov_deg: float) -> bool:
    dx, dy = target_xy[0] - sensor_xyyaw[0], target_xy[1] - sensor_xyyaw[1]
    off = math.atan2(dy, dx) - sensor_xyyaw[2]
    off = math.atan2(math.sin(off), math.cos(off))
    return abs(math.degrees(off)) <= fov_deg / 2


def _clears(sensor_h: float, point_h: float, range_m: float, occluder: str | None) -> bool:
    """Does the sight line from the sensor to a body point pass over the occluder?"""
    if occluder is None:
        return True
    ahead = min(OCCLUDER_AHEAD_M, 0.6 * range_m)  # as the simulator places it
    height = point_h + (sensor_h - point_h) * ahead / max(range_m, 1e-6)
    return height > OCCLUDER_HEIGHT_M.get(occluder, 1.0)


def camera_sees_fall(
    *, dark: bool, sensor_xyyaw: Sequence[float], sensor_h: float, event_xy: Sequence[float],
    occluder: str | None,
) -> bool:  # fmt: skip
    """The camera model of the module docstring."""
    if dark:
        return False
    r = math.dist(sensor_xyyaw[:2], event_xy[:2])
    if not CAMERA_RANGE_M[0] <= r <= CAMERA_RANGE_M[1]:
        return False
    if not _bearing_ok(sensor_xyyaw, event_xy, CAMERA_HFOV_DEG):
        return False
    seen = sum(_clears(sensor_h, h, r, occluder) for h in LYING_KEYPOINTS_M)
    return seen >= len(LYING_KEYPOINTS_M) / 2


def lidar_sees_legs(
    *, sensor_xyyaw: Sequence[float], event_xy: Sequence[float], occluder: str | None
) -> bool:
    """The 2-D LiDAR model of the module docstring."""
    r = math.dist(sensor_xyyaw[:2], event_xy[:2])
    if not LIDAR_RANGE_M[0] <= r <= LIDAR_RANGE_M[1]:
        return False
    if not _bearing_ok(sensor_xyyaw, event_xy, LIDAR_FOV_DEG):
        return False
    return _clears(LIDAR_PLANE_M, LIDAR_PLANE_M, r, occluder)


@dataclass(frozen=True, slots=True)
class FamilyAvailability:
    """Per scene family: fall sequences, and how many each modality could observe."""

    family: str
    falls: int
    camera: int
    lidar: int
    radar_tested: int
    radar_detected: int


def availability_table(
    infos: Sequence[Any], radar_detected: Mapping[str, Sequence[bool]]
) -> list[FamilyAvailability]:
    """``infos``: the dataset's ``SequenceInfo`` values (fall ones are used);
    ``radar_detected``: per ``seq_id`` EM-Fall's verdicts on it over every test set."""
    rows: dict[str, list[int]] = {}
    for info in infos:
        if not info.is_fall:
            continue
        meta = info.meta
        pose = meta.get("radar_xy_yaw")
        event = meta.get("event_xy")
        if pose is None or event is None:
            continue
        setup = meta.get("setup") or {}
        h = float(setup.get("height_m", 1.0))
        occ = meta.get("occluder")
        dark = bool(meta.get("dark", False))
        r = rows.setdefault(info.scene, [0, 0, 0, 0, 0])
        r[0] += 1
        r[1] += camera_sees_fall(
            dark=dark, sensor_xyyaw=pose, sensor_h=h, event_xy=event, occluder=occ
        )
        r[2] += lidar_sees_legs(sensor_xyyaw=pose, event_xy=event, occluder=occ)
        verdicts = radar_detected.get(info.seq_id, ())
        r[3] += len(verdicts)
        r[4] += int(sum(verdicts))
    return [FamilyAvailability(f, *rows[f]) for f in sorted(rows)]


def availability_markdown(
    rows: Sequence[FamilyAvailability], descriptions: Mapping[str, str]
) -> str:
    """The report section."""

    def pct(a: int, b: int) -> str:
        return f"{100.0 * a / b:.0f}%" if b else "—"

    lines = [
        "",
        "## Cross-modality availability per scene family (paper S1–S8)",
        "",
        "Share of the fall events each modality could observe. **Camera and 2-D LiDAR rows are "
        "geometric visibility models, not detectors** (we have neither sensor): camera = lit "
        "scene, person in an 87° / 0.4–6 m field of view, lying body over the occluder; LiDAR "
        "= a 0.3-m scan plane reaching the legs before the fall (occluders block it, light "
        "does not); furniture other than the scene's occluder is not modelled "
        "(`emfall.eval.availability`). Radar = EM-Fall's detection rate on the family's fall "
        "sequences over the protocol's test sets (our pipeline, not a model).",
        "",
        "| Family | scene | fall sequences | camera (visibility model) | 2-D LiDAR "
        "(visibility model) | radar (EM-Fall detected) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.family} | {descriptions.get(r.family, '')} | {r.falls} | "
            f"{pct(r.camera, r.falls)} | {pct(r.lidar, r.falls)} | "
            f"{pct(r.radar_detected, r.radar_tested)} ({r.radar_detected}/{r.radar_tested}) |"
        )
    total = [sum(getattr(r, k) for r in rows) for k in ("falls", "camera", "lidar")]
    det = sum(r.radar_detected for r in rows)
    tested = sum(r.radar_tested for r in rows)
    lines.append(
        f"| all | | {total[0]} | {pct(total[1], total[0])} | {pct(total[2], total[0])} | "
        f"{pct(det, tested)} ({det}/{tested}) |"
    )
    return "\n".join(lines) + "\n"


def radar_verdicts(outcome_lists: Sequence[Sequence[Any]]) -> dict[str, list[bool]]:
    """Per ``seq_id``, every verdict (``SequenceOutcome.predicted``) in the given lists."""
    out: dict[str, list[bool]] = {}
    for outs in outcome_lists:
        for o in outs:
            out.setdefault(o.seq_id, []).append(bool(o.predicted))
    return out
