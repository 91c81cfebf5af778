"""Eye–head statistics that compare synthetic participants with the real recordings.

One definition serves the calibration test and the report (docs/synthetic.md), so that the numbers
in the table are the numbers the test pins:
- eye-in-head eccentricity: angle of the combined eye direction normalize(L + R) from the head's
  forward axis, rows with both eyes open;
- eye disparity: the angle between the two eyes' directions (vergence plus each eye's tracker
  calibration error, which dominates at these distances);
- head angular speed: on the ~90 Hz head rows (the head column repeats between Unity frames),
  the angle between the head 2 frames before and after, over the time between them (a 44 ms
  central difference, which keeps the tracker's frame-to-frame jitter from dominating);
- head still: the fraction of head rows slower than `STILL_DEG_S`;
- head share: gaze in the world is head ∘ eye; for gaze at eccentricity g (from the world forward
  axis, as a [pitch, yaw] vector) with the head at h, the share is (h · g) / |g|², binned by |g|
  (a position-based version of the head contribution to gaze shifts);
- blinks: runs of rows with either eye closed (exact zeros), runs closer than `BLINK_MERGE_ROWS`
  merged, counted when at least `BLINK_MIN_ROWS` long (shorter ones are tracker dropouts); the
  blink fraction counts every closed row.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.gaze.resample import head_change_mask
from app.gaze.trial import Trial
from app.geometry import angle_between, head_rotation, normalize, pitch_yaw

STILL_DEG_S = 5.0
SPEED_HALF_WINDOW = 2  # head rows on each side of the central difference
BLINK_MERGE_ROWS = 3
BLINK_MIN_ROWS = 4
SHARE_BINS_DEG = (15.0, 25.0, 35.0, 50.0, 70.0)  # gaze eccentricity bin edges for the head share
MIN_TRIAL_S = 30.0  # shorter recordings (the 5-7 s pilot trials) are left out of the real reference


def _share_keys() -> list[str]:
    edges = SHARE_BINS_DEG
    return [f"head_share_{edges[i]:.0f}_{edges[i + 1]:.0f}" for i in range(len(edges) - 1)]


SHARE_KEYS = tuple(_share_keys())
# Table order; the labels and units are for the report.
STATISTICS: dict[str, str] = {
    "eye_eccentricity_median": "eye-in-head eccentricity, median (deg)",
    "eye_eccentricity_p90": "eye-in-head eccentricity, p90 (deg)",
    "eye_disparity_median": "angle between the two eyes, median (deg)",
    "head_speed_median": "head angular speed, median (deg/s)",
    "head_speed_p90": "head angular speed, p90 (deg/s)",
    "head_still_fraction": f"head still (< {STILL_DEG_S:.0f} deg/s), fraction of time",
    **{
        key: f"head share of gaze, gaze eccentricity {key.split('_')[2]}-{key.split('_')[3]} deg"
        for key in SHARE_KEYS
    },
    "blink_rate": "blink rate (per minute)",
    "blink_fraction": "blink fraction (rows with an eye closed)",
    "one_eye_fraction": "closed rows with only one eye closed",
}


@dataclass(frozen=True)
class GazeSamples:
    """The per-row quantities behind the statistics, pooled over trials (for tables and figures)."""

    eye_eccentricity: np.ndarray  # deg, rows with both eyes open
    eye_disparity: np.ndarray  # deg between left and right eye, same rows
    head_speed: np.ndarray  # deg/s, head rows
    gaze_eccentricity: np.ndarray  # deg, rows with both eyes open
    head_share: np.ndarray  # same rows
    minutes: float
    blinks: int
    rows: int
    closed_rows: int
    one_eye_rows: int


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the True runs of a bool array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def count_blinks(closed: np.ndarray) -> int:
    """Blinks in a row mask of "either eye closed" (see the module docstring)."""
    starts, ends = _runs(closed)
    if starts.size == 0:
        return 0
    first = np.flatnonzero(
        np.concatenate([[True], starts[1:] - ends[:-1] > BLINK_MERGE_ROWS])
    )  # merge close runs
    return int(np.sum(np.maximum.reduceat(ends, first) - starts[first] >= BLINK_MIN_ROWS))


def _head_speed(trial: Trial) -> np.ndarray:
    rows = head_change_mask(trial.head)
    rows[0] = True
    head, t = trial.head[rows], trial.t_ms[rows] / 1000.0
    k = SPEED_HALF_WINDOW
    if head.shape[0] <= 2 * k:
        return np.zeros(0)
    dt = t[2 * k :] - t[: -2 * k]
    return np.degrees(angle_between(head[2 * k :], head[: -2 * k])) / dt


def gaze_samples(trials: Iterable[Trial]) -> GazeSamples:
    """Pool the per-row quantities of `trials`."""
    ecc, disparity, speed, gecc, share = [], [], [], [], []
    minutes = 0.0
    blinks = rows = closed_rows = one_eye = 0
    for trial in trials:
        n = len(trial)
        if n < 2:
            continue
        open_ = trial.valid_left & trial.valid_right
        closed = ~open_
        rows += n
        closed_rows += int(closed.sum())
        one_eye = one_eye + int(np.sum(trial.valid_left ^ trial.valid_right))
        blinks += count_blinks(closed)
        minutes += (trial.t_ms[-1] - trial.t_ms[0]) / 60_000.0
        eye = normalize(trial.eye_left[open_] + trial.eye_right[open_])
        ecc.append(np.degrees(angle_between(eye, np.array([0.0, 0.0, 1.0]))))
        disparity.append(np.degrees(angle_between(trial.eye_left[open_], trial.eye_right[open_])))
        world = np.einsum("nij,nj->ni", head_rotation(trial.head[open_]), eye)
        g = pitch_yaw(world)
        h = pitch_yaw(trial.head[open_])
        g2 = np.sum(g * g, axis=1)
        gecc.append(np.degrees(np.sqrt(g2)))
        share.append(np.sum(h * g, axis=1) / np.maximum(g2, 1e-12))
        speed.append(_head_speed(trial))
    cat = lambda parts: np.concatenate(parts) if parts else np.zeros(0)  # noqa: E731
    return GazeSamples(
        eye_eccentricity=cat(ecc),
        eye_disparity=cat(disparity),
        head_speed=cat(speed),
        gaze_eccentricity=cat(gecc),
        head_share=cat(share),
        minutes=minutes,
        blinks=blinks,
        rows=rows,
        closed_rows=closed_rows,
        one_eye_rows=one_eye,
    )


def statistics_of(s: GazeSamples) -> dict[str, float]:
    """The `STATISTICS` of pooled samples (NaN where there is nothing to measure)."""

    def pct(x: np.ndarray, q: float) -> float:
        return float(np.percentile(x, q)) if x.size else float("nan")

    out = {
        "eye_eccentricity_median": pct(s.eye_eccentricity, 50),
        "eye_eccentricity_p90": pct(s.eye_eccentricity, 90),
        "eye_disparity_median": pct(s.eye_disparity, 50),
        "head_speed_median": pct(s.head_speed, 50),
        "head_speed_p90": pct(s.head_speed, 90),
        "head_still_fraction": float(np.mean(s.head_speed < STILL_DEG_S))
        if s.head_speed.size
        else float("nan"),
    }
    edges = SHARE_BINS_DEG
    for i, key in enumerate(SHARE_KEYS):
        inside = (s.gaze_eccentricity >= edges[i]) & (s.gaze_eccentricity < edges[i + 1])
        out[key] = float(np.median(s.head_share[inside])) if inside.sum() >= 50 else float("nan")
    out["blink_rate"] = float(s.blinks / s.minutes) if s.minutes > 0 else float("nan")
    out["blink_fraction"] = s.closed_rows / s.rows if s.rows else float("nan")
    out["one_eye_fraction"] = s.one_eye_rows / s.closed_rows if s.closed_rows else float("nan")
    return out


def gaze_statistics(trials: Iterable[Trial]) -> dict[str, float]:
    """Eye–head statistics of `trials`, pooled over rows (longer trials weigh more).

    Returns:
        {key: value} for every key of `STATISTICS`.
    """
    return statistics_of(gaze_samples(trials))


def by_participant(trials: Iterable[Trial]) -> dict[str, list[Trial]]:
    """Trials grouped by participant (input order kept)."""
    groups: dict[str, list[Trial]] = defaultdict(list)
    for trial in trials:
        groups[trial.participant].append(trial)
    return dict(groups)


def reference_trials(trials: Iterable[Trial]) -> list[Trial]:
    """The real trials used as the reference: full task trials (not the short pilot recordings)."""
    return [t for t in trials if len(t) > 1 and (t.t_ms[-1] - t.t_ms[0]) / 1000.0 >= MIN_TRIAL_S]


def participant_ranges(trials: Sequence[Trial]) -> dict[str, tuple[float, float]]:
    """{statistic: (min, max)} over participants of each participant's pooled statistics."""
    per = [gaze_statistics(group) for group in by_participant(trials).values()]
    return {
        key: (float(np.nanmin([p[key] for p in per])), float(np.nanmax([p[key] for p in per])))
        for key in STATISTICS
    }


def widen(
    ranges: dict[str, tuple[float, float]], relative: float, absolute: dict[str, float]
) -> dict[str, tuple[float, float]]:
    """Ranges grown by `relative` of their midpoint plus a per-statistic absolute slack.

    With a handful of real participants the spread is itself uncertain; the margin says how far
    outside it a synthetic population may still count as matching.
    """
    out = {}
    for key, (lo, hi) in ranges.items():
        pad = relative * abs(0.5 * (lo + hi)) + absolute.get(key, 0.0)
        out[key] = (lo - pad, hi + pad)
    return out


def comparison_table(real: Sequence[Trial], synthetic: Sequence[Trial]) -> str:
    """Markdown table: real pooled, real per-participant range, synthetic pooled and range."""
    real_all, syn_all = gaze_statistics(real), gaze_statistics(synthetic)
    real_r, syn_r = participant_ranges(real), participant_ranges(synthetic)
    lines = [
        f"| statistic | real, pooled | real, per participant ({len(by_participant(real))}) "
        f"| synthetic, pooled | synthetic, per participant ({len(by_participant(synthetic))}) |",
        "|---|---|---|---|---|",
    ]
    for key, label in STATISTICS.items():
        lines.append(
            f"| {label} | {_fmt(real_all[key])} | {_fmt(real_r[key][0])} – {_fmt(real_r[key][1])} "
            f"| {_fmt(syn_all[key])} | {_fmt(syn_r[key][0])} – {_fmt(syn_r[key][1])} |"
        )
    return "\n".join(lines)


def _fmt(x: float) -> str:
    if not np.isfinite(x):
        return "–"
    return f"{x:.3f}" if abs(x) < 1 else f"{x:.1f}"


def plot_distributions(real: Sequence[Trial], synthetic: Sequence[Trial], path: Path) -> Path:
    """Save a PNG comparing the distributions behind the table (matplotlib, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r, s = gaze_samples(real), gaze_samples(synthetic)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    bins = np.linspace(0, 45, 46)
    for data, name in ((r, "real"), (s, "synthetic")):
        axes[0].hist(data.eye_eccentricity, bins=bins, density=True, histtype="step", label=name, lw=1.5)
        speeds = np.clip(data.head_speed, 0.1, 1000)
        axes[1].hist(speeds, bins=np.logspace(-1, 3, 60), density=True, histtype="step", label=name, lw=1.5)
        edges = np.array(SHARE_BINS_DEG)
        mids = 0.5 * (edges[1:] + edges[:-1])
        stats = statistics_of(data)
        axes[2].plot(mids, [stats[k] for k in SHARE_KEYS], "o-", label=name)
    axes[0].set(xlabel="eye-in-head eccentricity (deg)", ylabel="density")
    axes[1].set(xscale="log", xlabel="head angular speed (deg/s)", ylabel="density")
    axes[1].axvline(STILL_DEG_S, color="grey", ls=":", lw=1)
    axes[2].set(xlabel="gaze eccentricity (deg)", ylabel="head share of gaze (median)", ylim=(0, 1.2))
    for ax in axes:
        ax.legend()
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
