"""The six per-track features of the drop detector (paper Sec. III-C, eq. 6).

``f_t = [h_avg, Δh, Δz, w_xy, n_pt, ℓ_z]`` for one human track at frame time ``t``, computed
from the track's own points (world frame {W}, heights above the floor) and its state. Every
window is a duration in seconds, so the features mean the same at 55 ms and at 100 ms frames.
A window ``(t - W, t]`` holds the frames whose timestamp lies in it, the current one included.

Definitions (``W_h`` = ``height_window_s``, ``W_Δ`` = ``delta_window_s``, ``W_e`` =
``extent_window_s``, ``W_n`` = ``count_window_s``; ``c(t)`` the track centre ``state[:3]``):

``h_avg`` (m)
    Mean world ``z`` of all points of the frames in ``(t - W_h, t]``. When that window holds
    no point the previous frame's value is carried (its age grows, see ``height_age_s``);
    before the track's first point it is the centre height ``c_z(t)``.
``Δh`` (m)
    ``h_avg(t) - h_avg(t_ref)``, ``t_ref`` the latest frame time ``<= t - W_Δ`` (the track's
    first frame while it is younger than ``W_Δ``). Negative when the body goes down.
``Δz`` (m)
    ``c_z(t) - c_z(t_ref)``: the vertical displacement of the tracked centre over the same span.
``w_xy`` (m)
    Planar extent ``hypot(max ox - min ox, max oy - min oy)`` of the points in
    ``(t - W_e, t]``, each point taken relative to the track centre of its own frame (so a
    walking person is not smeared by the walk). Needs at least two points in the window;
    otherwise the previous value is carried (0 before the first pair).
``n_pt`` (1)
    Normalised point count: points per frame in ``(t - W_h, t]`` divided by points per frame in
    ``(t - W_n, t]``. 1 = as dense as usual for this target on this radar, so the same model
    works on a 1-5 point IWRL6432 cloud and a 20 point AOP cloud. 0 when the long window holds
    no point (never a division by zero).
``ℓ_z`` (m)
    Vertical extent ``max z - min z`` of the points in ``(t - W_e, t]``; carried like ``w_xy``.

Track-only mode (``mode="track"``, TI's on-chip tracks without points): each frame in which
the track was updated contributes one "point", the centre ``c(t)``, so ``h_avg`` is the
smoothed centre height, ``Δh``/``Δz`` are defined as above and ``w_xy``, ``ℓ_z`` are 0 and
``n_pt`` reflects the update rate. Models for that mode use the first three columns only
(``TRACK_COLUMNS``).

Two implementations give the same numbers (a test checks it): ``extract_features``
vectorised over one track's whole life (training) and ``TrackFeatureState`` updated frame by
frame (the online loop).
"""

from __future__ import annotations

import math
from bisect import bisect_left, insort
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from emfall.config import FeatureConfig
from emfall.types import Track

__all__ = [
    "FEATURE_NAMES",
    "POINT_COLUMNS",
    "TRACK_COLUMNS",
    "FeatureMode",
    "SlidingP90",
    "TrackFeatureState",
    "TrackSeries",
    "extract_features",
    "series_from_tracks",
    "standing_series",
]

F64 = NDArray[np.float64]
FeatureMode = Literal["points", "track"]

#: Column names of a feature row, in order (paper eq. 6).
FEATURE_NAMES: tuple[str, ...] = ("h_avg", "dh", "dz", "w_xy", "n_pt", "l_z")
#: Columns the points-mode model reads.
POINT_COLUMNS: tuple[int, ...] = (0, 1, 2, 3, 4, 5)
#: Columns the track-only model reads (no points: no extents, no density).
TRACK_COLUMNS: tuple[int, ...] = (0, 1, 2)


@dataclass(frozen=True, slots=True, eq=False)
class TrackSeries:
    """One track's life as arrays (input of ``extract_features``).

    Parameters
    ----------
    t
        ``(F,)`` frame times (s), increasing.
    centre
        ``(F, 3)`` track centre in {W} (m).
    offsets
        ``(F + 1,)`` frame ``i``'s points are rows ``offsets[i]:offsets[i + 1]`` of ``xyz``.
    xyz
        ``(P, 3)`` the track's points in {W} (m).
    """

    t: F64
    centre: F64
    offsets: NDArray[np.int64]
    xyz: F64


def series_from_tracks(tracks: Sequence[Track], mode: FeatureMode = "points") -> TrackSeries:
    """Arrays of one track's successive ``Track`` values (one per frame, oldest first).

    In track-only mode each updated frame contributes its centre as the single point.
    """
    n = len(tracks)
    t = np.array([tr.timestamp_s for tr in tracks], dtype=np.float64)
    centre = np.array([tr.state[:3] for tr in tracks], dtype=np.float64).reshape(n, 3)
    chunks: list[F64] = []
    counts = np.zeros(n, dtype=np.int64)
    for i, tr in enumerate(tracks):
        pts = _frame_xyz(tr, mode)
        counts[i] = pts.shape[0]
        chunks.append(pts)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    xyz = np.concatenate(chunks) if chunks else np.zeros((0, 3))
    return TrackSeries(t, centre, offsets, xyz.reshape(-1, 3))


def _frame_xyz(track: Track, mode: FeatureMode) -> F64:
    if mode == "track":
        if track.time_since_update_s == 0.0:
            return np.asarray(track.state[:3], dtype=np.float64).reshape(1, 3)
        return np.zeros((0, 3))
    p = track.points
    if p.shape[0] == 0:
        return np.zeros((0, 3))
    return np.stack([p["x"], p["y"], p["z"]], axis=1).astype(np.float64)


def extract_features(series: TrackSeries, config: FeatureConfig) -> tuple[F64, F64]:
    """The features of every frame of one track, vectorised.

    Returns
    -------
    features
        ``(F, 6)`` rows ``[h_avg, Δh, Δz, w_xy, n_pt, ℓ_z]`` (module docstring).
    height_age_s
        ``(F,)`` seconds since the last frame with a point (the age of ``h_avg``; the time
        since the first frame before any point).
    """
    t, c = series.t, series.centre
    n = t.shape[0]
    if n == 0:
        return np.zeros((0, 6)), np.zeros(0)
    off = series.offsets
    counts = np.diff(off)
    has = counts > 0
    frame_of = np.repeat(np.arange(n), counts)
    z = series.xyz[:, 2]
    ox = series.xyz[:, 0] - c[frame_of, 0]
    oy = series.xyz[:, 1] - c[frame_of, 1]
    sz = np.zeros(n)
    np.add.at(sz, frame_of, z)

    def per_frame(values: F64, reduce: np.ufunc, empty: float) -> F64:
        out = np.full(n, empty)
        reduce.at(out, frame_of, values)
        return out

    zmin, zmax = per_frame(z, np.minimum, np.inf), per_frame(z, np.maximum, -np.inf)
    xmin, xmax = per_frame(ox, np.minimum, np.inf), per_frame(ox, np.maximum, -np.inf)
    ymin, ymax = per_frame(oy, np.minimum, np.inf), per_frame(oy, np.maximum, -np.inf)

    idx = np.arange(n)
    cum_n = np.concatenate([[0], np.cumsum(counts)])
    cum_z = np.concatenate([[0.0], np.cumsum(sz)])

    def start(window_s: float) -> NDArray[np.intp]:
        return np.searchsorted(t, t - window_s, side="right")

    s_h, s_e, s_n = (
        start(config.height_window_s),
        start(config.extent_window_s),
        start(config.count_window_s),
    )
    n_h = cum_n[idx + 1] - cum_n[s_h]
    z_h = cum_z[idx + 1] - cum_z[s_h]
    # h_avg: window mean, carried over empty windows, centre height before the first point.
    fresh = n_h > 0
    h_raw = np.where(fresh, z_h / np.maximum(n_h, 1), np.nan)
    last = np.maximum.accumulate(np.where(fresh, idx, -1))
    h_avg = np.where(last >= 0, h_raw[np.maximum(last, 0)], c[:, 2])

    ref = np.maximum(np.searchsorted(t, t - config.delta_window_s, side="right") - 1, 0)
    dh = h_avg - h_avg[ref]
    dz = c[:, 2] - c[ref, 2]

    # Extents over (t - W_e, t]: combine per-frame minima / maxima lag by lag.
    ext = [zmin.copy(), zmax.copy(), xmin.copy(), xmax.copy(), ymin.copy(), ymax.copy()]
    max_lag = int(np.max(idx - s_e)) if n else 0
    for lag in range(1, max_lag + 1):
        ok = idx - lag >= s_e
        j = idx[ok] - lag
        for k, (src, fn) in enumerate(
            zip((zmin, zmax, xmin, xmax, ymin, ymax), (np.minimum, np.maximum) * 3, strict=True)
        ):
            ext[k][ok] = fn(ext[k][ok], src[j])
    n_e = cum_n[idx + 1] - cum_n[s_e]
    ok_e = n_e >= 2
    w_raw = np.hypot(ext[3] - ext[2], ext[5] - ext[4])
    l_raw = ext[1] - ext[0]
    last_e = np.maximum.accumulate(np.where(ok_e, idx, -1))
    w_xy = np.where(last_e >= 0, np.where(ok_e, w_raw, 0.0)[np.maximum(last_e, 0)], 0.0)
    l_z = np.where(last_e >= 0, np.where(ok_e, l_raw, 0.0)[np.maximum(last_e, 0)], 0.0)

    frames_h = idx + 1 - s_h
    frames_n = idx + 1 - s_n
    n_n = cum_n[idx + 1] - cum_n[s_n]
    rate_l = n_n / frames_n
    n_pt = np.where(n_n > 0, (n_h / frames_h) / np.where(n_n > 0, rate_l, 1.0), 0.0)

    last_pt = np.maximum.accumulate(np.where(has, idx, -1))
    age = np.where(last_pt >= 0, t - t[np.maximum(last_pt, 0)], t - t[0])
    feats = np.stack([h_avg, dh, dz, w_xy, n_pt, l_z], axis=1)
    return feats, age


def standing_series(
    t: F64, h_avg: F64, fresh: NDArray[np.bool_], window_s: float, floor_m: float
) -> F64:
    """The track's standing height at every frame (the drop detector's normaliser).

    ``s(t_i)`` = the 90th percentile of ``h_avg`` over the frames with points (``fresh``) in
    ``[t_i - window_s, t_i]``, at least ``floor_m`` (``floor_m`` when there is none). The
    online detector computes the same numbers frame by frame from its height history.
    """
    n = t.shape[0]
    out = np.full(n, float(floor_m))
    idx = np.flatnonzero(fresh)
    if not idx.size:
        return out
    tf, hf = t[idx].tolist(), h_avg[idx].tolist()
    lo_idx = np.searchsorted(t[idx], t - window_s, side="left").tolist()
    hi_idx = np.searchsorted(t[idx], t, side="right").tolist()
    window = SlidingP90(window_s)
    pushed = 0
    for i in range(n):
        while pushed < hi_idx[i]:
            window.push(tf[pushed], hf[pushed])
            pushed += 1
        if hi_idx[i] > lo_idx[i]:
            window.drop_before(tf[lo_idx[i]])
            out[i] = max(window.p90(), floor_m)
    return out


class SlidingP90:
    """The 90th percentile of the values pushed within the last ``window_s`` seconds: the
    same float as ``np.percentile(values, 90.0)`` (numpy's default "linear" method), kept in
    a sorted list so a frame costs a bisection instead of a sort (the standing height is
    read every frame of every track).

    Push values in time order; :meth:`value` at ``t`` first forgets those older than
    ``t - window_s``.
    """

    __slots__ = ("_sorted", "_times", "window_s")

    def __init__(self, window_s: float) -> None:
        self.window_s = window_s
        self._times: deque[tuple[float, float]] = deque()
        self._sorted: list[float] = []

    def __len__(self) -> int:
        return len(self._sorted)

    def clear(self) -> None:
        self._times.clear()
        self._sorted.clear()

    def push(self, t: float, value: float) -> None:
        """Add ``value`` seen at ``t`` (not NaN)."""
        self._times.append((t, value))
        insort(self._sorted, value)

    def drop_before(self, since: float) -> None:
        """Forget the values pushed at times ``< since``."""
        q, srt = self._times, self._sorted
        while q and q[0][0] < since:
            del srt[bisect_left(srt, q.popleft()[1])]

    def value(self, t: float) -> float:
        """The 90th percentile of the values pushed in ``[t - window_s, t]``; NaN if none."""
        self.drop_before(t - self.window_s)
        return self.p90()

    def p90(self) -> float:
        """The 90th percentile of the values held now (NaN if none), as numpy computes it:
        virtual index ``(n - 1) * 0.9``, then numpy's two-sided linear interpolation."""
        srt = self._sorted
        n = len(srt)
        if n == 0:
            return math.nan
        v = (n - 1) * 0.9
        if v >= n - 1:
            return srt[-1]
        lo = math.floor(v)
        a, b = srt[lo], srt[lo + 1]
        g = v - lo
        d = b - a
        return b - d * (1 - g) if g >= 0.5 else a + d * g


_INF = math.inf


def _EMPTY_REC(t: float) -> tuple[float, int, float, float, float, float, float, float, float]:
    return (t, 0, 0.0, _INF, -_INF, _INF, -_INF, _INF, -_INF)


class TrackFeatureState:
    """The features of one track, updated frame by frame (same numbers as
    ``extract_features``; constant work per frame, no array allocation beyond the output).

    Parameters
    ----------
    config
        The feature windows.
    mode
        ``"points"`` (the track's points) or ``"track"`` (its centre only; TI on-chip tracks).
    """

    __slots__ = (
        "_dw",
        "_ew",
        "_frames",
        "_hw",
        "_last_e",
        "_long_frames",
        "_long_n",
        "_nw",
        "_refs",
        "first_t",
        "h_avg",
        "height_age_s",
        "last_frame_height",
        "last_point_t",
        "mode",
    )

    def __init__(self, config: FeatureConfig, mode: FeatureMode = "points") -> None:
        self.mode: FeatureMode = mode
        self._hw = config.height_window_s
        self._dw = config.delta_window_s
        self._ew = config.extent_window_s
        self._nw = config.count_window_s
        # per frame: t, n, sum z, zmin, zmax, oxmin, oxmax, oymin, oymax
        self._frames: deque[tuple[float, int, float, float, float, float, float, float, float]]
        self._frames = deque()
        self._refs: deque[tuple[float, float, float]] = deque()  # t, h_avg, c_z
        self._long_n = 0
        self._long_frames = 0
        self._last_e: tuple[float, float] = (0.0, 0.0)
        self.h_avg = float("nan")
        #: Seconds since the last frame with a point.
        self.height_age_s = 0.0
        #: Mean height of the last frame that had points (carried), NaN before any.
        self.last_frame_height = float("nan")
        self.last_point_t = float("nan")
        self.first_t = float("nan")

    def update(self, track: Track) -> NDArray[np.float64]:
        """Take this frame's ``track`` and return its ``(6,)`` feature row."""
        t = float(track.timestamp_s)
        state = track.state
        cx, cy, cz = float(state[0]), float(state[1]), float(state[2])
        if self.first_t != self.first_t:  # NaN: first frame
            self.first_t = t
        if self.mode == "track":
            if track.time_since_update_s == 0.0:
                rec = (t, 1, cz, cz, cz, 0.0, 0.0, 0.0, 0.0)
            else:
                rec = _EMPTY_REC(t)
        else:
            p = track.points
            if p.shape[0]:
                # a handful of points: plain Python beats numpy's per-call overhead
                z = p["z"].tolist()
                ox = p["x"].tolist()
                oy = p["y"].tolist()
                rec = (
                    t,
                    len(z),
                    math.fsum(z),
                    min(z),
                    max(z),
                    min(ox) - cx,
                    max(ox) - cx,
                    min(oy) - cy,
                    max(oy) - cy,
                )
            else:
                rec = _EMPTY_REC(t)
        frames = self._frames
        frames.append(rec)
        self._long_n += rec[1]
        self._long_frames += 1
        thr_n = t - self._nw
        while frames[0][0] <= thr_n:
            old = frames.popleft()
            self._long_n -= old[1]
            self._long_frames -= 1
        if rec[1]:
            self.last_point_t = t
            self.last_frame_height = rec[2] / rec[1]
        # Short windows: walk back from the newest frame.
        thr_h, thr_e = t - self._hw, t - self._ew
        n_h = f_h = n_e = 0
        s_h = 0.0
        zmin = xmin = ymin = _INF
        zmax = xmax = ymax = -_INF
        for i in range(len(frames) - 1, -1, -1):
            fr = frames[i]
            ft = fr[0]
            in_h, in_e = ft > thr_h, ft > thr_e
            if not (in_h or in_e):
                break
            if in_h:
                f_h += 1
                n_h += fr[1]
                s_h += fr[2]
            if in_e and fr[1]:
                n_e += fr[1]
                zmin = min(zmin, fr[3])
                zmax = max(zmax, fr[4])
                xmin = min(xmin, fr[5])
                xmax = max(xmax, fr[6])
                ymin = min(ymin, fr[7])
                ymax = max(ymax, fr[8])
        if n_h:
            self.h_avg = s_h / n_h
        elif self.last_point_t != self.last_point_t:  # no point yet
            self.h_avg = cz
        h = self.h_avg
        self.height_age_s = t - self._age_base()
        refs = self._refs
        refs.append((t, h, cz))
        thr_d = t - self._dw
        while len(refs) >= 2 and refs[1][0] <= thr_d:
            refs.popleft()
        r = refs[0]
        if n_e >= 2:
            self._last_e = (math.hypot(xmax - xmin, ymax - ymin), zmax - zmin)
        w, lz = self._last_e
        n_pt = (n_h / f_h) / (self._long_n / self._long_frames) if self._long_n else 0.0
        return np.array([h, h - r[1], cz - r[2], w, n_pt, lz])

    def _age_base(self) -> float:
        return self.last_point_t if self.last_point_t == self.last_point_t else self.first_t
