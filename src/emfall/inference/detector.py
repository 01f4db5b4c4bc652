"""Online fall detection: one ``FallEvent`` per fall, long-lie alarms, get-ups, lost tracks.

``FallDetector.update(tracks, t)`` runs once per frame on ``Pipeline.step``'s tracks:

1. Features (``features.TrackFeatureState``) and the drop probability (``mlp.DropMLP``, numpy)
   of every track that has been human once (tentative tracks wait). Only a frame in which
   the track is human can open a drop (so a pet never does), but a pending candidate and a
   fallen person stay followed when the non-human filter changes its mind about a sparse,
   still cloud on the floor.
2. Drop episodes: consecutive frames with ``D(t) = 1`` (``p >= mlp.threshold``; with the drop
   stage off, ``Δh < -|τ_Δh|``; OR the physical drop trigger, ``rule.physical_drop``: ``h_avg``
   fell by ``physical_drop_fraction`` of the track's standing height within
   ``physical_drop_window_s`` and ends below ``physical_low_fraction`` of it) with gaps up to
   ``rule.episode_gap_s``. When an episode
   closes, its last ``D = 1`` frame is ``t_f``, a candidate.
3. At ``t_f + rule.verification_s`` the three-stage rule (``rule.decide``) judges the
   candidate from the track's recent history; a track deleted meanwhile keeps its last
   values (no rise seen), so a still person that vanished from the cloud is still judged.
4. A confirmed fall emits ``kind="fall"`` once and puts the person in the *fallen* state:
   no further fall events for them until they get up (a human track within
   ``alarm.reacquire_radius_m`` of the fall position whose recent average height stays above
   ``alarm.get_up_height_m`` in every frame with points, at least five of them, over
   ``alarm.get_up_hold_s``), which also cancels a pending long
   lie. ``alarm.long_lie_s`` after the drop a still-fallen person raises ``kind="long_lie"``
   once, whether or not their track still exists: a lost track near the floor does not drop
   the alarm; a human track appearing within ``alarm.reacquire_radius_m`` of the fall
   position continues them (a get-up there cancels); a track that drifts farther away (onto
   a pet, say) no longer speaks for them. A second track confirming a fall within that
   radius of a fallen person is the same fall (no second event).

Track-only mode: tracks with ``source == "radar"`` (TI's on-chip tracker, TLV 1010/1012,
points possibly absent) use the centre-height features (``features`` module, ``mode="track"``)
and the model named ``"track"`` (columns ``h_avg, Δh, Δz``); the width test is off for them.

Evidence in every fall event: ``p_drop`` (the episode's peak), ``H_avg``, ``W_max``, ``R_h``,
the stage indicators ``D``, ``z1``, ``z2``, the post-window frame counts and
``latency_s = t_confirmed - t_drop`` (the detector's own delay; the evaluation measures the
latency from the simulated impact).
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from emfall.config import InferenceConfig
from emfall.errors import ConfigError
from emfall.inference.features import FeatureMode, SlidingP90, TrackFeatureState
from emfall.inference.mlp import DropMLP, load_models
from emfall.inference.rule import (
    StageValues,
    decide,
    descent_time,
    drop_span,
    drop_span_value,
    edge_floor,
    fov_edge_height,
    post_fall_values,
    settled_height,
    standing_height,
)
from emfall.types import FallEvent, Track

__all__ = ["DEFAULT_MODEL", "FallDetector", "default_model_path", "load_detector_models"]

F64 = NDArray[np.float64]

#: A get-up needs at least this many frames with points, all of them high, over the hold
#: time: a single high reading followed by silence, or a pet's noisy points passing by,
#: must not cancel a fall.
_GET_UP_MIN_FRAMES = 5

#: File name of the model shipped inside the package (``emfall/data``).
DEFAULT_MODEL = "fall_mlp.safetensors"


def default_model_path() -> Path:
    """Path of the shipped model file."""
    return Path(str(resources.files("emfall") / "data" / DEFAULT_MODEL))


def load_detector_models(model_path: str = "") -> dict[str, DropMLP]:
    """The ``points`` and ``track`` models from ``model_path`` (empty = the shipped model)."""
    path = Path(model_path) if model_path else default_model_path()
    models, _meta = load_models(path)
    if "points" not in models:
        raise ConfigError(f"model file {path} holds no 'points' model; got {sorted(models)}")
    return models


@dataclass(slots=True)
class _Candidate:
    t_f: float
    p_peak: float
    position: F64
    H_avg: float
    physical: bool = False
    drop_m: float = 0.0
    t_start: float = float("nan")


@dataclass(slots=True)
class _TrackState:
    features: TrackFeatureState
    mode: FeatureMode
    # per frame: t, Δh, h̄ (carried), w_xy (carried), fresh, p
    hist: deque[tuple[float, float, float, float, bool, float]] = field(default_factory=deque)
    position: F64 = field(default_factory=lambda: np.zeros(3))
    ep_open: bool = False
    ep_last_t: float = 0.0
    ep_peak: float = 0.0
    ep_position: F64 = field(default_factory=lambda: np.zeros(3))
    ep_first_t: float = 0.0
    ep_physical: bool = False
    phys_prev: bool = False
    ep_drop_m: float = 0.0
    # per frame: t, h_avg, fresh (the physical drop trigger, z1's drop and the standing height)
    heights: deque[tuple[float, float, bool]] = field(default_factory=deque)
    # h_avg of the frames with points, by standing window (s): the standing height online
    standing: dict[float, SlidingP90] = field(default_factory=dict)
    # per frame with evidence: t, the heights of its points (track-only: the updated centre)
    points_z: deque[tuple[float, F64]] = field(default_factory=deque)
    candidates: list[_Candidate] = field(default_factory=list)
    alive: bool = True
    probability: float = 0.0
    last_update_z: float = float("nan")
    # since when the track has been human without a break (NaN: not human now)
    human_since: float = float("nan")


@dataclass(slots=True)
class _Fallen:
    track_id: int
    t_drop: float
    t_confirmed: float
    position: F64
    last_evidence_t: float
    up_since: float | None = None
    up_frames: int = 0
    long_lie_fired: bool = False


class FallDetector:
    """The online inference stage (see the module docstring).

    Parameters
    ----------
    config
        The ``[inference]`` section.
    models
        ``{"points": DropMLP, "track": DropMLP}``; the ``track`` model is needed only for
        track-only input.
    """

    def __init__(self, config: InferenceConfig, models: Mapping[str, DropMLP]) -> None:
        self.config = config
        self.models = dict(models)
        self._states: dict[int, _TrackState] = {}
        self._fallen: list[_Fallen] = []
        rule = config.rule
        self._keep_s = rule.pre_window_s + rule.episode_gap_s + rule.verification_s + 1.0
        windows = [rule.standing_window_s]
        windows += [m.standing_window_s for m in models.values() if getattr(m, "normalised", False)]
        self._heights_keep_s = max(windows) + self._keep_s
        self._threshold = config.mlp.threshold
        #: Every judged candidate: ``(track_id, t_f, score, fall, stage values)``.
        self.judged: list[tuple[int, float, float, bool, StageValues]] = []
        #: Largest drop probability seen since the last reset.
        self.max_probability = 0.0
        #: A fixed radar's position (world x, y, z), down-tilt and half elevation field of
        #: view (deg), for the field-of-view floor (``rule.fov_edge_height``); None: unknown
        #: (a moving platform), no floor.
        self.fixed_radar: tuple[tuple[float, float, float], float, float] | None = None

    @classmethod
    def from_config(cls, config: InferenceConfig) -> FallDetector:
        """A detector with the models named by ``config.mlp.model_path`` (or the shipped one)."""
        return cls(config, load_detector_models(config.mlp.model_path))

    def set_fixed_radar(
        self,
        position: tuple[float, float, float] | None,
        tilt_deg: float = 0.0,
        fov_deg: float = 20.0,
    ) -> None:
        """Where a fixed radar sits (world frame) for the field-of-view floor; None = unknown."""
        self.fixed_radar = None if position is None else (position, tilt_deg, fov_deg)

    def reset(self) -> None:
        """Forget every track, candidate and fallen person."""
        self._states.clear()
        self._fallen.clear()
        self.judged.clear()
        self.max_probability = 0.0

    @property
    def probabilities(self) -> dict[int, float]:
        """This frame's drop probability of every followed track."""
        return {tid: st.probability for tid, st in self._states.items() if st.alive}

    @property
    def fallen_track_ids(self) -> tuple[int, ...]:
        """Track ids of the people currently in the fallen state."""
        return tuple(f.track_id for f in self._fallen)

    # ------------------------------------------------------------------ the frame

    def update(self, tracks: Sequence[Track], timestamp_s: float) -> tuple[FallEvent, ...]:
        """Take one frame's tracks (``Pipeline.step``'s) and return the events it raises."""
        t = float(timestamp_s)
        events: list[FallEvent] = []
        seen: set[int] = set()
        for tr in tracks:
            st = self._states.get(tr.track_id)
            if st is None:
                if not tr.is_human or tr.status in ("tentative", "deleted"):
                    continue
                mode: FeatureMode = "track" if tr.source == "radar" else "points"
                if mode not in self.models:
                    continue
                st = _TrackState(TrackFeatureState(self.config.features, mode), mode)
                self._states[tr.track_id] = st
                self._reacquire(tr)
            if tr.status == "deleted":
                continue
            seen.add(tr.track_id)
            self._observe(st, tr, t)
        for tid, st in list(self._states.items()):
            if tid not in seen:
                self._coast(st, t)
            events.extend(self._judge(tid, st, t))
            if not st.alive and not st.candidates and not st.ep_open:
                del self._states[tid]
        events.extend(self._alarms(t, seen))
        return tuple(events)

    def _observe(self, st: _TrackState, tr: Track, t: float) -> None:
        f = st.features.update(tr)
        self._record_height(st, t)
        model = self.models[st.mode]
        rule = self.config.rule
        rule_standing = self._standing(st, t, rule.standing_window_s, rule.standing_min_m)
        if not model.normalised:
            p = model.predict_one(f)
        elif (model.standing_window_s, model.standing_min_m) == (
            rule.standing_window_s,
            rule.standing_min_m,
        ):
            p = model.predict_one(f, rule_standing)
        else:
            standing = self._standing(st, t, model.standing_window_s, model.standing_min_m)
            p = model.predict_one(f, standing)
        st.probability = p
        if p > self.max_probability:
            self.max_probability = p
        st.alive = True
        fresh = st.features.height_age_s == 0.0
        if tr.time_since_update_s == 0.0 and (fresh or st.mode == "track"):
            st.last_update_z = float(tr.state[2])
        fh = st.features.last_frame_height
        if fh != fh:
            fh = float(f[0])
        if not fresh and st.last_update_z == st.last_update_z:
            # No point this frame: the lower of the last frame's mean height and the centre
            # height at the track's last update ("the coasting track's last height").
            fh = min(fh, st.last_update_z)
        st.hist.append((t, float(f[1]), fh, float(f[3]), fresh, p))
        if st.mode == "points":
            if tr.points.shape[0]:
                st.points_z.append((t, np.asarray(tr.points["z"], dtype=np.float64)))
        elif tr.time_since_update_s == 0.0:
            st.points_z.append((t, np.array([float(tr.state[2])])))
        self._trim(st, t)
        st.position = np.asarray(tr.state[:3], dtype=np.float64)
        fallen = self._fallen_of(tr.track_id)
        if fallen is not None:
            st.ep_open = False
            alarm = self.config.alarm
            away = float(np.hypot(*(st.position[:2] - fallen.position[:2])))
            if away > alarm.reacquire_radius_m:
                return  # the track drifted to something else: it no longer speaks for them
            fallen.last_evidence_t = t
            if not fresh:
                return
            if tr.is_human and st.features.h_avg > alarm.get_up_height_m:
                if fallen.up_since is None:
                    fallen.up_since, fallen.up_frames = t, 0
                fallen.up_frames += 1
                held = t - fallen.up_since >= alarm.get_up_hold_s
                if held and fallen.up_frames >= _GET_UP_MIN_FRAMES:
                    self._fallen.remove(fallen)  # got up: alarm cancelled, can fall again
            else:
                fallen.up_since = None
            return
        d = p >= self._threshold if rule.use_drop else float(f[1]) < -rule.tau_dh_m
        drop_m = self._physical_drop(st, t, rule_standing) if rule.physical_drop else 0.0
        # only the frame where the condition starts counts: the trailing 1.5 s in which it
        # still holds must not stretch the episode (and t_f) past the descent
        physical = drop_m > 0.0 and not st.phys_prev
        st.phys_prev = drop_m > 0.0
        if not tr.is_human:
            st.human_since = float("nan")
        elif st.human_since != st.human_since:
            st.human_since = t
        human = tr.is_human and t - st.human_since >= rule.min_human_s
        if (d or physical) and human:
            if not st.ep_open:
                st.ep_open, st.ep_peak = True, 0.0
                st.ep_physical, st.ep_drop_m = False, 0.0
                st.ep_first_t = t
            st.ep_last_t = t
            st.ep_position = st.position
            st.ep_peak = max(st.ep_peak, p if rule.use_drop else 1.0)
            st.ep_physical = st.ep_physical or physical
            st.ep_drop_m = max(st.ep_drop_m, drop_m if physical else 0.0)

    def _record_height(self, st: _TrackState, t: float) -> None:
        """Keep this frame's ``h_avg`` (the standing height, the physical trigger, z1)."""
        h_now = st.features.h_avg
        if h_now != h_now:
            return
        hs = st.heights
        fresh = st.features.height_age_s == 0.0
        hs.append((t, h_now, fresh))
        if fresh:
            for window in st.standing.values():
                window.push(t, h_now)
        # the standing height before a candidate's episode is read at its judgement
        while hs and hs[0][0] < t - self._heights_keep_s:
            hs.popleft()

    @staticmethod
    def _standing(st: _TrackState, t: float, window_s: float, floor_m: float) -> float:
        """The track's standing height now (``features.standing_series`` online): the 90th
        percentile of ``h_avg`` over the frames with points in ``[t - window_s, t]``, at
        least ``floor_m``."""
        window = st.standing.get(window_s)
        if window is None:  # first use: fill from the height history
            window = st.standing[window_s] = SlidingP90(window_s)
            for tt, h, fr in st.heights:
                if fr:
                    window.push(tt, h)
        value = window.value(t)
        return value if value >= floor_m else floor_m  # NaN: none in the window

    def _physical_drop(self, st: _TrackState, t: float, ref: float) -> float:
        """The drop (m) when ``h_avg`` (frames with points only) fell by
        ``physical_drop_fraction`` of the standing height within ``physical_drop_window_s``
        and now lies below ``physical_low_fraction`` of it; 0 otherwise."""
        rule = self.config.rule
        fresh = st.features.height_age_s == 0.0
        h_now = st.features.h_avg
        if h_now != h_now or not st.heights or st.heights[-1][0] != t or not fresh:
            return 0.0
        # The descent must be seen: both ends are frames with points. A jump of h_avg across
        # a silence (a still sitter who vanished, then one low ghost point) is no descent.
        since = t - rule.physical_drop_window_s
        recent = max(h for (tt, h, fr) in st.heights if tt >= since and fr)
        drop = recent - h_now
        if drop >= rule.physical_drop_fraction * ref and h_now <= rule.physical_low_fraction * ref:
            return drop
        return 0.0

    def _coast(self, st: _TrackState, t: float) -> None:
        """A frame without the track: carry its last values (no rise seen)."""
        st.alive = False
        if st.hist:
            _t, dh, fh, w, _fresh, _p = st.hist[-1]
            st.hist.append((t, dh, fh, w, False, 0.0))
            self._trim(st, t)

    def _trim(self, st: _TrackState, t: float) -> None:
        while st.hist and st.hist[0][0] < t - self._keep_s:
            st.hist.popleft()
        while st.points_z and st.points_z[0][0] < t - self._keep_s:
            st.points_z.popleft()

    def _drop_span(self, st: _TrackState, cand: _Candidate, lag: float) -> float:
        """z1's drop: the largest fall of ``h_avg`` (frames with points) within
        ``physical_drop_window_s`` for window ends anywhere in the candidate's episode."""
        rows = [(tt, h) for (tt, h, fr) in st.heights if fr]
        if len(rows) < 2:
            return 0.0
        a = np.array(rows, dtype=np.float64)
        t_from = cand.t_start if cand.t_start == cand.t_start else cand.t_f
        rule = self.config.rule
        window = rule.physical_drop_window_s
        return drop_span(
            a[:, 0], a[:, 1], t_from, cand.t_f + lag, window, min_start=rule.drop_min_start_m
        )

    def _settled(
        self, st: _TrackState, cand: _Candidate, t: float, fallback: float, vanished: bool
    ) -> float:
        """The settled post-drop height (``rule.settled_height``) at time ``t``."""
        rule = self.config.rule
        if st.points_z:
            tz = np.concatenate([np.full(z.shape[0], tt) for tt, z in st.points_z])
            z = np.concatenate([z for _tt, z in st.points_z])
        else:
            tz = z = np.zeros(0)
        return settled_height(
            tz, z, cand.t_f, t, rule.settle_window_s, rule.settle_min_points, fallback, vanished
        )

    def _descent(
        self, st: _TrackState, cand: _Candidate, values: StageValues, t: float
    ) -> StageValues:
        """``values`` with the standing height before the episode and the descent time
        (``rule.standing_height``, ``rule.descent_time``) filled in when needed."""
        rule = self.config.rule
        if rule.settle_relative_max >= 1.0 and rule.max_descent_s <= 0.0:
            return values
        rows = [(tt, h) for (tt, h, fr) in st.heights if fr]
        if len(rows) < 2:
            return values
        a = np.array(rows, dtype=np.float64)
        ts, hs = a[:, 0], a[:, 1]
        t_start = cand.t_start if cand.t_start == cand.t_start else cand.t_f
        standing = standing_height(ts, hs, t_start, rule.standing_window_s, rule.standing_min_m)
        low = values.settled_m
        if low != low:
            post = hs[(ts > cand.t_f) & (ts <= t)]
            low = float(np.percentile(post, 10.0)) if post.shape[0] else float("nan")
        descent = float("nan")
        if rule.max_descent_s > 0.0 and standing == standing and low == low:
            t_from = t_start - rule.physical_drop_window_s
            descent = descent_time(ts, hs, t_from, t, standing, low)
        return dataclasses.replace(values, standing_m=standing, descent_s=descent)

    def _arrays(self, st: _TrackState) -> tuple[F64, F64, F64, F64, NDArray[np.bool_]]:
        h = np.array([r[:4] for r in st.hist], dtype=np.float64).reshape(-1, 4)
        fresh = np.array([r[4] for r in st.hist], dtype=bool)
        return h[:, 0], h[:, 1], h[:, 2], h[:, 3], fresh

    def _judge(self, tid: int, st: _TrackState, t: float) -> list[FallEvent]:
        rule = self.config.rule
        if st.ep_open and t - st.ep_last_t > rule.episode_gap_s:
            st.ep_open = False
            st.candidates.append(
                _Candidate(
                    st.ep_last_t,
                    st.ep_peak,
                    st.ep_position,
                    0.0,
                    st.ep_physical,
                    st.ep_drop_m,
                    st.ep_first_t,
                )
            )
        events: list[FallEvent] = []
        lag = self.config.features.height_window_s
        for cand in list(st.candidates):
            wait = rule.verification_s if rule.use_post_fall else lag
            if t < cand.t_f + max(wait, lag):
                continue
            st.candidates.remove(cand)
            ts, dh, fh, w, fresh = self._arrays(st)
            # h_avg pools the last W_h seconds, so the Δh that spans the drop arrives up to
            # W_h after the drop frames: the "k frames before the drop" are read on the
            # features' clock, i.e. the pre-window ends W_h after t_f.
            # Optionally the window may end anywhere in the episode (rule.drop_span_value).
            t_from = cand.t_start if rule.pre_fall_over_episode else cand.t_f
            cand.H_avg = drop_span_value(ts, dh, t_from + lag, cand.t_f + lag, rule.pre_window_s)
            edge = float("nan")
            if self.fixed_radar is not None and rule.fov_edge_margin_m > 0.0:
                pos, tilt, fov = self.fixed_radar
                edge = fov_edge_height(pos, tilt, fov, cand.position)
            h_down = max(
                rule.height_threshold_m,
                edge_floor(StageValues(0.0, 0.0, 0.0, 0.0, edge_m=edge), rule),
            )
            w_max, r_h, n_post, n_fresh = post_fall_values(
                ts,
                fh,
                w,
                fresh,
                cand.t_f,
                rule.verification_s,
                h_down,
                max(rule.silent_down_below_m, h_down),
                rule.fresh_check_min_frames,
            )
            fallback = float(fh[-1]) if fh.shape[0] else float("nan")
            span = self._drop_span(st, cand, lag) if rule.pre_fall_on_drop else 0.0
            vanished = 0.0 < rule.settle_vanish_drop_m <= max(span, cand.drop_m)
            values = StageValues(
                cand.p_peak,
                cand.H_avg,
                w_max,
                r_h,
                n_post,
                n_fresh,
                physical=cand.physical,
                drop_m=cand.drop_m,
                drop_span_m=span,
                settled_m=self._settled(st, cand, t, fallback, vanished)
                if rule.use_settled
                else float("nan"),
                edge_m=edge,
            )
            values = self._descent(st, cand, values, t)
            verdict = decide(
                values, rule, drop_threshold=self._threshold, width_available=st.mode == "points"
            )
            if len(self.judged) < 10000:
                self.judged.append((tid, cand.t_f, verdict.score, verdict.fall, values))
            if not verdict.fall or self._fallen_of(tid) is not None:
                continue
            position = cand.position
            if self._near_fallen(position) is not None:
                continue  # another track of the same fallen person
            st.candidates.clear()
            self._fallen.append(_Fallen(tid, cand.t_f, t, position, t))
            events.append(
                FallEvent(
                    track_id=tid,
                    t_drop_s=cand.t_f,
                    t_confirmed_s=t,
                    position=position,
                    score=verdict.score,
                    evidence={
                        "p_drop": values.p_drop,
                        "H_avg": values.H_avg,
                        "W_max": values.W_max,
                        "R_h": values.R_h,
                        "D": float(verdict.d),
                        "z1": float(verdict.z1),
                        "z2": float(verdict.z2),
                        "post_frames": float(n_post),
                        "post_fresh_frames": float(n_fresh),
                        "latency_s": t - cand.t_f,
                        "physical": float(values.physical),
                        "drop_m": values.drop_m,
                        "drop_span_m": values.drop_span_m,
                        "settled_m": values.settled_m,
                        "standing_m": values.standing_m,
                        "descent_s": values.descent_s,
                        "edge_m": values.edge_m,
                        "track_only": float(st.mode == "track"),
                    },
                    kind="fall",
                )
            )
            break
        return events

    def _alarms(self, t: float, seen: set[int]) -> list[FallEvent]:
        alarm = self.config.alarm
        events: list[FallEvent] = []
        for fallen in list(self._fallen):
            tracked = fallen.track_id in seen
            if not fallen.long_lie_fired and t - fallen.t_drop >= alarm.long_lie_s:
                fallen.long_lie_fired = True
                events.append(
                    FallEvent(
                        track_id=fallen.track_id,
                        t_drop_s=fallen.t_drop,
                        t_confirmed_s=t,
                        position=fallen.position,
                        score=1.0,
                        evidence={
                            "down_s": t - fallen.t_drop,
                            "tracked": float(tracked),
                            "last_seen_age_s": t - fallen.last_evidence_t,
                        },
                        kind="long_lie",
                    )
                )
            if not tracked and t - fallen.last_evidence_t > alarm.lost_keep_s:
                self._fallen.remove(fallen)
        return events

    # ------------------------------------------------------------------ fallen people

    def _fallen_of(self, track_id: int) -> _Fallen | None:
        for f in self._fallen:
            if f.track_id == track_id:
                return f
        return None

    def _near_fallen(self, position: F64) -> _Fallen | None:
        r = self.config.alarm.reacquire_radius_m
        for f in self._fallen:
            if float(np.hypot(*(f.position[:2] - position[:2]))) <= r:
                return f
        return None

    def _reacquire(self, tr: Track) -> None:
        """A new human track near a fallen person whose track is gone continues them."""
        live = {tid for tid, st in self._states.items() if st.alive and tid != tr.track_id}
        pos = np.asarray(tr.state[:3], dtype=np.float64)
        for f in self._fallen:
            if f.track_id in live:
                continue
            if float(np.hypot(*(f.position[:2] - pos[:2]))) <= self.config.alarm.reacquire_radius_m:
                f.track_id = tr.track_id
                return
