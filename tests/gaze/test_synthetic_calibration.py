"""Synthetic participants against the real recordings: every statistic within the real spread.

The reference ranges are computed here from the recordings (per participant, full-length trials),
never copied from a synthetic run; docs/synthetic.md shows the same numbers from the same code.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.gaze.discover import load_all
from app.gaze.synthetic.calibration import (
    STATISTICS,
    by_participant,
    count_blinks,
    gaze_statistics,
    participant_ranges,
    reference_trials,
    widen,
)
from app.gaze.synthetic.generate import draw_participant, generate_trial
from app.gaze.trial import TASKS, Trial

# With three real participants their spread is itself uncertain: allow 10% of the range's midpoint
# plus a small absolute slack (about the noise of a statistic over a few minutes of data).
RELATIVE = 0.10
ABSOLUTE = {
    "eye_eccentricity_median": 1.0,
    "eye_eccentricity_p90": 1.0,
    "eye_disparity_median": 0.2,
    "head_speed_median": 1.0,
    "head_speed_p90": 5.0,
    "head_still_fraction": 0.02,
    "blink_rate": 2.0,
    "blink_fraction": 0.005,
    "one_eye_fraction": 0.03,
}
POPULATION_SEED = 2024
PARTICIPANTS = 4
DURATION_S = 45.0


@pytest.fixture(scope="module")
def real(recordings_dir: Path) -> list[Trial]:
    trials = reference_trials(load_all(recordings_dir))
    assert len(by_participant(trials)) >= 3, "the reference needs the full-length real participants"
    return trials


@pytest.fixture(scope="module")
def synthetic() -> list[Trial]:
    return [
        generate_trial(
            draw_participant(POPULATION_SEED, n),
            task,
            seed=np.random.SeedSequence([POPULATION_SEED, n, i]),
            duration=DURATION_S,
            participant=f"s{n}",
        ).trial
        for n in range(PARTICIPANTS)
        for i, task in enumerate(TASKS)
    ]


def test_synthetic_statistics_fall_within_the_real_per_participant_spread(
    real: list[Trial], synthetic: list[Trial]
) -> None:
    ranges = widen(participant_ranges(real), RELATIVE, ABSOLUTE)
    stats = gaze_statistics(synthetic)
    outside = {
        key: (round(stats[key], 3), tuple(round(b, 3) for b in ranges[key]))
        for key in STATISTICS
        if not ranges[key][0] <= stats[key] <= ranges[key][1]
    }
    assert not outside, f"synthetic statistic (value, allowed range) outside the real spread: {outside}"


def test_synthetic_participants_spread_like_real_ones(real: list[Trial], synthetic: list[Trial]) -> None:
    """Participants differ: the synthetic spread is not degenerate where the real one is wide
    (four synthetic participants span less than three real ones do; docs/synthetic.md has both)."""
    real_r, syn_r = participant_ranges(real), participant_ranges(synthetic)
    for key in ("eye_eccentricity_median", "head_speed_median", "head_share_35_50", "blink_rate"):
        real_width = real_r[key][1] - real_r[key][0]
        assert syn_r[key][1] - syn_r[key][0] > 0.1 * real_width, key


def test_the_real_reference_is_what_the_recordings_say(real: list[Trial]) -> None:
    """Sanity of the statistics on the real data itself (spec B.4-B.5, and the head's 90 Hz rows)."""
    stats = gaze_statistics(real)
    assert 5 < stats["eye_eccentricity_median"] < stats["eye_eccentricity_p90"] < 45
    assert 0 < stats["head_still_fraction"] < 0.5
    assert 0 < stats["blink_fraction"] < 0.2 and 0 < stats["one_eye_fraction"] < 1  # eyes blink independently
    assert 0.3 < stats["head_share_35_50"] < 1.0


def test_count_blinks_merges_close_runs_and_skips_dropouts() -> None:
    closed = np.zeros(100, dtype=bool)
    closed[10:20] = True  # a blink
    closed[22:26] = True  # ... its tail, 2 rows later: the same blink
    closed[40:42] = True  # a 2-row dropout: not a blink
    closed[60:75] = True  # another blink
    assert count_blinks(closed) == 2
    assert count_blinks(np.zeros(5, dtype=bool)) == 0
