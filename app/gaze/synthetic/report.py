"""The calibration report behind docs/synthetic.md: `python -m app.gaze.synthetic.report`.

Prints the real-vs-synthetic tables (all tasks, then pursuit and search apart) and writes the figure
to docs/figures/synthetic_calibration.png.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.config import get_settings
from app.gaze.discover import load_all
from app.gaze.synthetic.calibration import comparison_table, plot_distributions, reference_trials
from app.gaze.synthetic.generate import draw_participant, generate_trial, participant_id
from app.gaze.trial import TASKS, Trial

FIGURE = Path(__file__).resolve().parents[3] / "docs" / "figures" / "synthetic_calibration.png"
SEED, PARTICIPANTS, DURATION_S = 2024, 8, 90.0


def synthetic_population(seed: int, participants: int, duration: float) -> list[Trial]:
    """One trial per task for each of `participants` synthetic participants."""
    return [
        generate_trial(
            draw_participant(seed, n),
            task,
            seed=np.random.SeedSequence([seed, n, i]),
            duration=duration,
            participant=participant_id(n),
        ).trial
        for n in range(participants)
        for i, task in enumerate(TASKS)
    ]


def main() -> None:
    real = reference_trials(load_all(get_settings().RECORDINGS_DIR))
    synthetic = synthetic_population(SEED, PARTICIPANTS, DURATION_S)
    print(comparison_table(real, synthetic))
    for family, tasks in (("pursuit", TASKS[:2]), ("search", TASKS[2:])):
        print(f"\n{family} tasks only:\n")
        print(
            comparison_table([t for t in real if t.task in tasks], [t for t in synthetic if t.task in tasks])
        )
    print(f"\nfigure: {plot_distributions(real, synthetic, FIGURE)}")


if __name__ == "__main__":
    main()
