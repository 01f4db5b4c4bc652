"""The three-stage temporal decision (paper Sec. III-C, eqs. 8-11).

A drop candidate at ``t_f`` (the last frame of a drop episode, see ``detector``) is judged
once the verification horizon ``T_v`` has passed, from three pooled values:

``H_avg`` (pre-fall, eq. 10)
    Mean ``Δh`` over the paper's ``k`` frames before the drop, as a duration
    (``pre_window_s``) so it holds at any frame rate, read on the features' clock: ``h_avg``
    pools the last ``W_h`` seconds of points, so the ``Δh`` spanning a drop arrives up to
    ``W_h`` after it; the window is ``[t_f + W_h - pre_window_s, t_f + W_h)`` (the detector
    passes ``t_f + W_h``). When that window holds no frame, the latest ``Δh`` before it.
``W_max`` (post-fall, eq. 8)
    Largest planar extent ``w_xy`` over the post window ``(t_f, t_f + T_v]``. ``w_xy`` is
    carried over empty frames (features module), so a person who goes still and vanishes
    from a 3D People Tracking cloud keeps the extent last measured.
``R_h`` (post-fall, eq. 9)
    Share of post-window frames whose average height ``h̄(t)`` is below ``h_th``. ``h̄(t)`` is
    the mean height of frame ``t``'s points; a frame without points (or a frame after the
    track was lost) counts with the last measured value — the lower of the last frame mean and
    the track centre's height at its last update (the coasting track's last height) — and
    counts as down unless that value is already at standing level
    (``silent_down_below_m``): silence after a drop is the absence of any rise. So the stage
    still decides when few or no points arrive after the drop: a person who got up shows
    high points and lowers ``R_h``.

Fusion (eq. 11): ``z1 = H_avg < -|τ_Δh|``; ``z2 = (W_max > τ_w) ∧ (R_h > τ_r)``;
``ŷ = z1 ∧ z2 ∧ D``. ``D`` is the MLP's ``p ≥ threshold`` OR the detector's physical drop
trigger (``StageValues.physical``); a physical drop also passes z1 on its own measured size
(``drop_m > |τ_Δh|``), the same evidence read directly. With ``min_fresh_frames`` post-drop
frames with points, their share below ``h_th`` caps ``R_h``.

The paper prints ``τ_Δh = -0.5`` inside ``H_avg < -τ_Δh``; taken
literally that is ``H_avg < +0.5`` (true for almost every frame). We read it as intended: a
drop of at least 0.5 m, i.e. ``H_avg < -|τ_Δh|``. Any stage switched off counts as true.

The continuous ``score`` is a soft AND: the smallest of the enabled stages' logistic margins
(each 0.5 exactly at its threshold), so ``score > 0.5`` agrees with ``ŷ``. It ranks sequences
for AUROC / AUPRC.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from emfall.config import RuleConfig

__all__ = [
    "RuleDecision",
    "StageValues",
    "decide",
    "descent_time",
    "drop_span",
    "drop_span_value",
    "edge_floor",
    "fov_edge_height",
    "post_fall_values",
    "pre_fall_value",
    "settled_height",
    "settled_limit",
    "standing_height",
]

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class StageValues:
    """The pooled values of one candidate (the ``FallEvent.evidence``)."""

    p_drop: float
    H_avg: float
    W_max: float
    R_h: float
    post_frames: int = 0
    post_fresh_frames: int = 0
    #: The physical drop trigger fired in the candidate's episode (``detector``).
    physical: bool = False
    #: Its largest drop of ``h_avg`` (m); 0 when it did not fire.
    drop_m: float = 0.0
    #: The largest drop of the smoothed height within ``physical_drop_window_s`` anywhere in
    #: the candidate's drop episode (m; 0 when unknown): the drop that raised the candidate,
    #: read where it happened (``drop_span``).
    drop_span_m: float = 0.0
    #: The settled post-drop height (m above the floor; NaN when unknown): ``settled_height``.
    settled_m: float = float("nan")
    #: The track's standing height before the drop (m; NaN when unknown): ``standing_height``.
    standing_m: float = float("nan")
    #: How long the descent took from 50 % to 20 % of the way down (s; NaN when unknown):
    #: ``descent_time``.
    descent_s: float = float("nan")
    #: The lowest height the radar can report at the candidate's position (m; NaN when
    #: unknown, e.g. a moving platform): ``fov_edge_height``.
    edge_m: float = float("nan")


@dataclass(frozen=True, slots=True)
class RuleDecision:
    """Stage indicators and the fused verdict of one candidate."""

    fall: bool
    d: bool
    z1: bool
    z2: bool
    score: float


def pre_fall_value(t: F64, dh: F64, t_f: float, pre_window_s: float) -> float:
    """``H_avg``: mean ``Δh`` over frames with ``t_f - pre_window_s <= t < t_f`` (eq. 10).

    ``t`` ``(F,)`` increasing frame times, ``dh`` ``(F,)`` their ``Δh``. Falls back to the
    ``Δh`` of the latest frame at or before ``t_f`` when the window is empty.
    """
    sel = (t >= t_f - pre_window_s) & (t < t_f)
    if np.any(sel):
        return float(np.mean(dh[sel]))
    at = np.flatnonzero(t <= t_f)
    return float(dh[at[-1]]) if at.size else 0.0


def drop_span_value(t: F64, dh: F64, t_from: float, t_to: float, pre_window_s: float) -> float:
    """The most negative ``H_avg`` over window ends in ``[t_from, t_to]`` (at least ``t_to``).

    A drop episode spans the whole descent and may end well after it (the detector keeps
    firing while the person lies still), so ``H_avg`` read only at the episode's end can miss
    the drop it confirms; anchoring the window anywhere in the episode reads it where it is.
    """
    ends = [e for e in t[(t >= t_from) & (t <= t_to)]] or [t_to]
    return min(pre_fall_value(t, dh, float(e), pre_window_s) for e in [*ends, t_to])


def drop_span(
    t: F64, h: F64, t_from: float, t_to: float, window_s: float, *, min_start: float = 0.0
) -> float:
    """The largest fall of ``h`` within ``window_s``, for window ends in ``[t_from, t_to]``.

    ``t`` ``(F,)`` increasing times of frames with points and ``h`` ``(F,)`` their smoothed
    height (``h_avg``). For each end ``t_e`` in the range: ``max(h over [t_e - window_s, t_e])
    - h(t_e)``; the largest of those (0 when the range holds no frame). This is the size of the
    descent that raised a candidate, read wherever in its episode it happened, so neither an
    early nor a late episode end misses it. Only descents that start at or above
    ``min_start`` (m) count: a pet jumping off a sofa drops half a metre too, from knee height.
    """
    ends = np.flatnonzero((t >= t_from) & (t <= t_to))
    best = 0.0
    for i in ends:
        lo = int(np.searchsorted(t, t[i] - window_s, side="left"))
        top = float(np.max(h[lo : i + 1]))
        if top < min_start:
            continue
        d = top - float(h[i])
        if d > best:
            best = d
    return best


def settled_height(
    t: F64,
    z: F64,
    t_from: float,
    t_to: float,
    window_s: float,
    min_points: int,
    fallback_m: float,
    vanished: bool = False,
) -> float:
    """The height the body settled at after a drop (m above the floor).

    ``t`` ``(P,)`` and ``z`` ``(P,)``: time and height of every point the track produced
    (oldest first; in track-only mode, of every centre update). The median ``z`` of the
    points in ``(t_to - window_s, t_to]``; when fewer than ``min_points`` arrived there, the
    median of the last ``min_points`` points after ``t_from`` (what the body showed last after
    the drop, pooled over time, never a single frame). With fewer than ``min_points`` points
    after ``t_from`` at all, ``fallback_m`` (the coasting track's last height): silence after
    the drop neither confirms a fall nor vetoes it on its own. With ``vanished`` (the caller
    saw a large descent) and fewer than ``min_points`` points in the late window, NaN: the
    body left the cloud (or the field of view) low after a large drop, the height is unknown
    and the other post-fall evidence decides.
    """
    after = t > t_from
    late = after & (t > t_to - window_s) & (t <= t_to)
    if int(np.count_nonzero(late)) >= max(min_points, 1):
        return float(np.median(z[late]))
    if vanished:
        return float("nan")
    post = z[after & (t <= t_to)]
    if post.shape[0] >= max(min_points, 1):
        return float(np.median(post[-max(min_points, 1) :]))
    return float(fallback_m)


def standing_height(t: F64, h: F64, t_before: float, window_s: float, floor_m: float) -> float:
    """The standing height before ``t_before``: the 90th percentile of ``h`` (smoothed
    height of frames with points, times ``t``) over ``[t_before - window_s, t_before)``, at
    least ``floor_m``; NaN when that window holds no frame."""
    sel = (t >= t_before - window_s) & (t < t_before)
    if not np.any(sel):
        return float("nan")
    return max(float(np.percentile(h[sel], 90.0)), floor_m)


def descent_time(t: F64, h: F64, t_from: float, t_to: float, top_m: float, low_m: float) -> float:
    """Seconds the smoothed height ``h`` (frames with points, times ``t``) took from half way
    between ``top_m`` and ``low_m`` down to 20 % of the way above ``low_m``.

    The bottom is the first frame in ``[t_from, t_to]`` at or below the 20 % level; the top is
    the last frame before it at or above the half-way level (the earliest frame held when none
    is: the descent started before the history, i.e. it is long). Half way, not near the top:
    a walking person's sparse cloud often reads well below their standing height (table D:
    walking p50 1.29 m against standing 1.66 m), and a fall from a seat starts at half height;
    a kneeling person (0.55-0.7 m) is below it, so the pauses of a staged lying down count.
    NaN when the height never reached the 20 % level or the levels make no sense
    (``top_m <= low_m``): the settled test judges those.
    """
    if not (top_m > low_m) or t.shape[0] == 0:
        return float("nan")
    hi = low_m + 0.5 * (top_m - low_m)
    lo = low_m + 0.2 * (top_m - low_m)
    bottom = np.flatnonzero((t >= t_from) & (t <= t_to) & (h <= lo))
    if not bottom.size:
        return float("nan")
    b = int(bottom[0])
    above = np.flatnonzero(h[:b] >= hi)
    start = float(t[above[-1]]) if above.size else float(t[0])
    return float(t[b]) - start


def post_fall_values(
    t: F64,
    frame_height: F64,
    width: F64,
    fresh: NDArray[np.bool_],
    t_f: float,
    horizon_s: float,
    height_threshold_m: float,
    silent_threshold_m: float | None = None,
    min_fresh_frames: int = 0,
) -> tuple[float, float, int, int]:
    """``(W_max, R_h, post frames, post frames with points)`` over ``(t_f, t_f + horizon_s]``.

    ``frame_height`` ``(F,)`` is ``h̄(t)`` carried over empty frames, ``width`` ``(F,)`` the
    carried ``w_xy``, ``fresh`` ``(F,)`` whether the frame had points. A frame without points
    counts as down when its carried height is below ``silent_threshold_m`` (default
    ``height_threshold_m``). With at least ``min_fresh_frames`` frames with points (> 0), the
    share of those frames below ``height_threshold_m`` caps ``R_h``: silence does not outvote
    what the points show (a sitter who goes still and vanishes, a squat that stays at knee
    height). With no frame in the window, the values at ``t_f`` stand in.
    """
    sel = (t > t_f) & (t <= t_f + horizon_s)
    if not np.any(sel):
        at = np.flatnonzero(t <= t_f)
        if not at.size:
            return 0.0, 0.0, 0, 0
        i = at[-1]
        return float(width[i]), float(frame_height[i] < height_threshold_m), 0, 0
    h = frame_height[sel]
    # frames with points: below h_th; frames without: below the "no rise" level
    thr = np.where(
        fresh[sel],
        height_threshold_m,
        height_threshold_m if silent_threshold_m is None else silent_threshold_m,
    )
    r_h = float(np.mean(h < thr))
    seen = fresh[sel]
    if min_fresh_frames > 0 and int(np.sum(seen)) >= min_fresh_frames:
        r_h = min(r_h, float(np.mean(h[seen] < height_threshold_m)))
    return float(np.max(width[sel])), r_h, int(np.count_nonzero(sel)), int(np.sum(fresh[sel]))


def _soft(margin: float, scale: float) -> float:
    x = max(min(margin / scale, 60.0), -60.0)
    return 1.0 / (1.0 + math.exp(-x))


def _logit(p: float) -> float:
    p = min(max(p, 1e-12), 1.0 - 1e-12)
    return math.log(p / (1.0 - p))


def fov_edge_height(
    sensor: tuple[float, float, float], tilt_deg: float, fov_deg: float, xy: F64
) -> float:
    """The lowest height (m above the floor) a fixed radar at ``sensor`` (x, y, z in the
    world frame), tilted down by ``tilt_deg`` with a half elevation field of view of
    ``fov_deg``, can report at horizontal position ``xy``; 0 when it sees the floor there."""
    r = math.hypot(float(xy[0]) - sensor[0], float(xy[1]) - sensor[1])
    angle = math.radians(tilt_deg + fov_deg)
    if angle >= math.pi / 2:
        return 0.0
    return max(0.0, sensor[2] - r * math.tan(angle))


def edge_floor(values: StageValues, config: RuleConfig) -> float:
    """The field-of-view floor's share of the "down" threshold (m; 0 when off or unknown):
    ``min(edge + fov_edge_margin_m, fov_edge_max_m)`` where the radar cannot see the floor."""
    if config.fov_edge_margin_m <= 0.0 or values.edge_m != values.edge_m or values.edge_m <= 0:
        return 0.0
    return min(values.edge_m + config.fov_edge_margin_m, config.fov_edge_max_m)


def settled_limit(values: StageValues, config: RuleConfig) -> float:
    """The height (m) the settled height must lie below: ``h_th``, and
    ``settle_relative_max`` times the standing height when that is known; raised to the
    field-of-view floor (``edge_floor``) where the radar cannot see lower."""
    limit = config.height_threshold_m
    if config.settle_relative_max < 1.0 and values.standing_m == values.standing_m:
        limit = min(limit, config.settle_relative_max * values.standing_m)
    return max(limit, edge_floor(values, config))


def decide(
    values: StageValues,
    config: RuleConfig,
    *,
    drop_threshold: float,
    width_available: bool = True,
) -> RuleDecision:
    """Fuse the stages of one candidate (eq. 11); disabled stages count as true.

    ``width_available=False`` (track-only mode: no points, no extent) drops the width test.
    """
    soft: list[float] = []
    d = True
    if config.use_drop:
        d = values.p_drop >= drop_threshold or values.physical
        s_d = _soft(_logit(values.p_drop) - _logit(drop_threshold), 1.0)
        # a physical drop's margin: its size past |τ_Δh| (> 0.5 whenever it fired)
        soft.append(
            max(s_d, _soft(values.drop_m - config.tau_dh_m, 0.1)) if values.physical else s_d
        )
    z1 = True
    if config.use_pre_fall:
        margin = -values.H_avg - config.tau_dh_m
        # The physical drop measured the descent itself: it is z1's evidence, not a second
        # reading of it on the H_avg window (which a late or early t_f may miss).
        if values.physical:
            margin = max(margin, values.drop_m - config.tau_dh_m)
        # ... but only a drop that led up to t_f (H_avg shows it too): a kneel, a hold and a
        # further descent to the floor is a lying down (drop_span_recent_m; 0 = off)
        h = values.H_avg
        recent = config.drop_span_recent_m <= 0.0 or -h >= config.drop_span_recent_m
        if config.pre_fall_on_drop and recent:
            margin = max(margin, values.drop_span_m - config.tau_dh_m)
        z1 = margin > 0.0
        soft.append(_soft(margin, 0.1))
        if config.max_descent_s > 0.0 and values.descent_s == values.descent_s:
            # a staged, slow descent (a deliberate lying down) is no fall
            z1 = z1 and values.descent_s <= config.max_descent_s
            soft.append(_soft(config.max_descent_s - values.descent_s, 0.2))
    z2 = True
    if config.use_post_fall:
        r_ok = values.R_h > config.tau_r
        soft.append(_soft(values.R_h - config.tau_r, 0.05))
        if config.use_settled and values.settled_m == values.settled_m:
            below = settled_limit(values, config)
            r_ok = r_ok and values.settled_m < below
            soft.append(_soft(below - values.settled_m, 0.05))
        w_ok = True
        if config.use_width and width_available:
            w_ok = values.W_max > config.tau_w_m
            soft.append(_soft(values.W_max - config.tau_w_m, 0.05))
        z2 = r_ok and w_ok
    score = min(soft) if soft else 1.0
    return RuleDecision(fall=d and z1 and z2, d=d, z1=z1, z2=z2, score=score)
