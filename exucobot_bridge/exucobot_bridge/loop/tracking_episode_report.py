"""Node side of the streamer's over-limit episodes: a log line for the times the command left
a reference livelier than the limits (over_limit_policy 'pursue', 'rejoin' or 'track'), not only a
counter.

The loop keeps totals in the state record (episodes over, their time off the reference in all,
the farthest any went) and the last episode's duration and offset; the node reads them at its
status rate. Totals, not only the last episode: an episode that ends between two reads is
still counted, and its time too. `TrackingEpisodeReport.take` turns a rise of the count into
one info line, at most once per `min_interval_s` (a model that keeps asking for more than the
limits is one line a second, counting all). Time comes in as seconds of any monotonic clock.
"""

from __future__ import annotations

from dataclasses import dataclass

from exucobot_bridge.errors import ConfigError


@dataclass(frozen=True)
class EpisodeTotals:
    """What the loop's record says about the episodes: `finished` over so far, their
    `time_off_s` in all and the `farthest_m` any went; the last one's `last_duration_s` and
    `last_offset_m` (its largest distance from the reference)."""

    finished: int
    time_off_s: float
    farthest_m: float
    last_duration_s: float
    last_offset_m: float


class TrackingEpisodeReport:
    def __init__(self, min_interval_s: float = 1.0) -> None:
        if not min_interval_s >= 0.0:
            raise ConfigError(f"tracking episode report interval must be >= 0 s, got "
                              f"{min_interval_s}")
        self.min_interval_s = min_interval_s
        self._reported = EpisodeTotals(0, 0.0, 0.0, 0.0, 0.0)
        self._last_line_s: float | None = None

    def take(self, totals: EpisodeTotals, now_s: float) -> str | None:
        """The line to log now, or None (no episode over since the last line, or the
        interval runs)."""
        new = totals.finished - self._reported.finished
        if new <= 0:
            return None
        if self._last_line_s is not None and now_s - self._last_line_s < self.min_interval_s:
            return None
        off_s = totals.time_off_s - self._reported.time_off_s
        self._reported, self._last_line_s = totals, now_s
        if new == 1:
            what = (f"the command left it for {totals.last_duration_s:.3f} s, by up to "
                    f"{totals.last_offset_m * 1e3:.1f} mm, and is back on it")
        else:
            what = (f"{new} episodes since the last report, {off_s:.3f} s off it in all, the "
                    f"last {totals.last_duration_s:.3f} s by up to "
                    f"{totals.last_offset_m * 1e3:.1f} mm; back on it")
        return (f"the reference asked for more than the robot's limits allow: {what} "
                f"({totals.finished} in total, the farthest {totals.farthest_m * 1e3:.1f} mm)")
