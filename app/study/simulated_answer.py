"""A simulated participant's preference between the two controllers of a comparison.

A person prefers the controller with which the task went better, but only notices a difference
beyond some margin and judges it from an impression, not from the score. So each presentation's
score (a fraction of its maximum: hits of possible in VR, symbols found of those on the wall in the
exo layer) is perceived with Gaussian noise, and a perceived difference within the margin is "no
preference". The noise is seeded per participant and comparison, so a study's answers are
reproducible yet not all alike when two controllers score about the same.
"""

from __future__ import annotations

import math
import random

from app.study.knockout import Answer

MARGIN = 0.03  # perceived fractions closer than this: no preference
NOISE = 0.03  # SD of the perceived fraction around the true one


def simulated_answer(
    first: float, second: float, *, seed: int, margin: float = MARGIN, noise: float = NOISE
) -> Answer:
    """The answer to a comparison whose first presentation scored `first`, the second `second`.

    Args:
        first: the first presentation's score as a fraction of its maximum (repeats averaged).
        second: the same for the second presentation.
        seed: the draw of this participant's impression of this comparison.
        margin: perceived differences of at most this are "no preference".
        noise: SD of each perceived fraction (0: the scores decide alone).

    Returns:
        Answer.FIRST or Answer.SECOND for the better perceived one, Answer.NONE within the margin.

    Raises:
        ValueError: if a score, the margin or the noise is negative or not finite.
    """
    for name, value in (("first", first), ("second", second), ("margin", margin), ("noise", noise)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be finite and non-negative, got {value}")
    rng = random.Random(seed)
    difference = (first + rng.gauss(0.0, noise)) - (second + rng.gauss(0.0, noise))
    if abs(difference) <= margin:
        return Answer.NONE
    return Answer.FIRST if difference > 0 else Answer.SECOND
