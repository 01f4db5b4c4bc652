"""Non-human filter (paper §III-C): stacked height and point count, threshold and voting.

Each frame that brings a track points, the track's recent points give the paper's two cues:
the estimated height and the number of points. The height is read twice, because elevation
noise (8° at 3 m is ±0.4 m) spreads a 0.45 m dog's points up to 1 m: the robust top of body
(a high percentile of world ``z``) must reach ``min_height_m`` AND the median ``z`` must reach
``min_median_m``.

Sparse clouds (a real 3D People Tracking cloud holds about one point of a person per frame):
the points are stacked back in time until the stack holds enough of them (the tracker's
``human_stack_points`` within ``human_stack_max_s``), and a stack with fewer than
``min_points`` points casts **no vote** (it abstains) rather than a "not human" vote: too
few points say nothing about what the target is. Each vote may carry its own thresholds,
lowered where the radar cannot see the top of a standing body (a truncated vertical field
of view: :func:`visible_band`), never below ``floor_height_m`` / ``floor_median_m``, which
stay above the tallest pet (0.6 m, radar-facts §3).

The verdict is the share of human votes over the last ``window_s`` against ``share``, with
at least ``min_votes`` votes in the window. History (beyond the paper's rule): once a track
has held the human verdict for ``latch_s`` (abstentions do not break it, a "not human"
verdict does) it keeps it, because a person who lies down or falls is low and sparse
afterwards — exactly what a pet looks like. A pet never gets there: it is never tall for a
whole voting window.
"""

from __future__ import annotations

import math
from collections import deque

__all__ = ["HumanVoter", "visible_band"]


def visible_band(
    sensor_z_m: float, tilt_down_deg: float, half_fov_deg: float, range_m: float
) -> tuple[float, float]:
    """World heights ``(low, high)`` (m) inside the vertical field of view at ``range_m``.

    ``sensor_z_m`` is the antenna height above the floor, ``tilt_down_deg`` the boresight's
    down-tilt, ``half_fov_deg`` the half elevation field of view (``fovCfg``, ±20° by
    default) and ``range_m`` the horizontal distance from the antenna. Angles are clamped to
    ±80° so the band stays finite.
    """
    up = math.radians(max(-80.0, min(80.0, half_fov_deg - tilt_down_deg)))
    down = math.radians(max(-80.0, min(80.0, half_fov_deg + tilt_down_deg)))
    r = max(0.0, range_m)
    return sensor_z_m - r * math.tan(down), sensor_z_m + r * math.tan(up)


class HumanVoter:
    """Temporal voting of one track.

    Parameters
    ----------
    min_height_m, min_median_m
        Default thresholds of one vote (top-of-body height, median height, m).
    min_points
        Fewest stacked points for a vote; fewer points abstain.
    window_s
        Voting window (s).
    share
        Share of human votes in the window that makes the verdict human.
    latch_s
        Seconds of human verdict after which the verdict is kept for good.
    min_votes
        Fewest votes in the window for a human verdict.
    """

    __slots__ = (
        "_human_since",
        "_votes",
        "_yes",
        "last_vote",
        "last_yes_s",
        "latch_s",
        "latched",
        "min_height_m",
        "min_median_m",
        "min_points",
        "min_votes",
        "share",
        "window_s",
    )

    def __init__(
        self,
        min_height_m: float,
        min_median_m: float,
        min_points: int,
        window_s: float,
        share: float,
        latch_s: float,
        min_votes: int = 1,
    ) -> None:
        self.min_height_m = min_height_m
        self.min_median_m = min_median_m
        self.min_points = min_points
        self.window_s = window_s
        self.share = share
        self.latch_s = latch_s
        self.min_votes = max(1, min_votes)
        self._votes: deque[tuple[float, bool]] = deque()
        self._yes = 0
        self._human_since: float | None = None
        self.latched = False
        self.last_vote = False
        self.last_yes_s = -math.inf

    def vote(
        self,
        t_s: float,
        height_m: float,
        median_m: float,
        num_points: int,
        min_height_m: float | None = None,
        min_median_m: float | None = None,
    ) -> bool:
        """Record one frame's cues (an abstention below ``min_points``); the verdict after.

        ``min_height_m`` / ``min_median_m`` override the default thresholds for this vote.
        """
        self._expire(t_s)
        if num_points < self.min_points or not (
            math.isfinite(height_m) and math.isfinite(median_m)
        ):
            return self._verdict(t_s, voted=False)
        h_thr = self.min_height_m if min_height_m is None else min_height_m
        m_thr = self.min_median_m if min_median_m is None else min_median_m
        v = bool(height_m >= h_thr and median_m >= m_thr)
        self._votes.append((t_s, v))
        self._yes += v
        self.last_vote = v
        if v:
            self.last_yes_s = t_s
        return self._verdict(t_s, voted=True)

    def _expire(self, t_s: float) -> None:
        cutoff = t_s - self.window_s
        votes = self._votes
        while votes and votes[0][0] < cutoff:
            _, old = votes.popleft()
            self._yes -= old

    def _human_now(self) -> bool:
        n = len(self._votes)
        return n >= self.min_votes and self._yes > 0 and self._yes >= self.share * n

    def _verdict(self, t_s: float, voted: bool) -> bool:
        human = self._human_now()
        if human:
            if self._human_since is None:
                self._human_since = t_s
            if t_s - self._human_since >= self.latch_s:
                self.latched = True
        elif voted or not self._votes:
            # a "not human" verdict (or no evidence left at all) restarts the latch clock;
            # an abstention with votes still in the window does not
            self._human_since = None
        return human or self.latched

    def restart(self) -> None:
        """Restart the latch clock (not once latched): the human verdict has to hold
        ``latch_s`` again from the next vote."""
        if not self.latched:
            self._human_since = None

    def held_s(self, t_s: float) -> float:
        """Seconds the current human verdict has held at ``t_s`` (``inf`` once latched,
        ``-inf`` without a human verdict now)."""
        if self.latched:
            return math.inf
        if self._human_since is None or not self._human_now():
            return -math.inf
        return t_s - self._human_since

    @property
    def is_human(self) -> bool:
        """The verdict now (no new vote)."""
        return self.latched or self._human_now()
