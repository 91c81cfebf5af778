"""Score normalization: repeat averaging, l2/max/sum/none scaling, invariants and errors."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.study.normalization import METHODS, average_repeats, normalize


def test_average_repeats() -> None:
    # exo: the survivor of the first comparison runs twice
    assert average_repeats({"quadrant": [12, 15], "vector": [9], "mlp": [0.0]}) == {
        "quadrant": 13.5,
        "vector": 9.0,
        "mlp": 0.0,
    }
    assert list(average_repeats({"b": [1], "a": [2]})) == ["b", "a"]


def test_l2_by_hand() -> None:
    out = normalize({"quadrant": 3, "vector": 4, "mlp": 0}, "l2")
    assert out == pytest.approx({"quadrant": 0.6, "vector": 0.8, "mlp": 0.0})


def test_max_and_sum_and_none() -> None:
    scores = {"a": 2.0, "b": 6.0, "c": 2.0}
    assert normalize(scores, "max") == pytest.approx({"a": 1 / 3, "b": 1.0, "c": 1 / 3})
    assert normalize(scores, "sum") == pytest.approx({"a": 0.2, "b": 0.6, "c": 0.2})
    assert normalize(scores, "none") == scores


@pytest.mark.parametrize("method", METHODS)
def test_all_zero_stays_zero(method: str) -> None:
    out = normalize({"a": 0, "b": 0.0}, method)  # type: ignore[arg-type]
    assert out == {"a": 0.0, "b": 0.0}
    assert not any(math.isnan(v) for v in out.values())


@pytest.mark.parametrize("method", METHODS)
def test_empty(method: str) -> None:
    assert normalize({}, method) == {}  # type: ignore[arg-type]


def test_l2_does_not_overflow() -> None:
    out = normalize({"a": 1e200, "b": 1e200}, "l2")
    assert out == pytest.approx({"a": 1 / math.sqrt(2), "b": 1 / math.sqrt(2)})


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf, -math.inf])
def test_bad_scores_rejected(bad: float) -> None:
    with pytest.raises(ValueError, match="'b'"):
        normalize({"a": 1.0, "b": bad}, "l2")
    with pytest.raises(ValueError, match="'b'"):
        average_repeats({"a": [1.0], "b": [2.0, bad]})


def test_other_errors() -> None:
    with pytest.raises(ValueError, match="unknown normalization"):
        normalize({"a": 1.0}, "zscore")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="no scores for 'a'"):
        average_repeats({"a": []})


scores_st = st.dictionaries(
    st.sampled_from(["quadrant", "vector", "mlp", "lstm", "mlp_16_16"]),
    # zero or a real score (subnormals would underflow when scaled, which is not the point here)
    st.one_of(st.just(0.0), st.floats(min_value=1e-6, max_value=1e6)),
    min_size=1,
)


@given(scores_st, st.floats(min_value=1e-3, max_value=1e3))
def test_property_scaled_vectors(scores: dict[str, float], factor: float) -> None:
    l2 = normalize(scores, "l2")
    mx = normalize(scores, "max")
    total = normalize(scores, "sum")
    assert list(l2) == list(scores)
    if any(v > 0 for v in scores.values()):
        assert math.hypot(*l2.values()) == pytest.approx(1.0)
        assert max(mx.values()) == pytest.approx(1.0)
        assert math.fsum(total.values()) == pytest.approx(1.0)
        # scale-free: a participant who scores everything 3x as high gets the same vector
        scaled = normalize({c: v * factor for c, v in scores.items()}, "l2")
        assert scaled == pytest.approx(l2, rel=1e-9, abs=1e-12)
    for out in (l2, mx, total):
        assert all(0.0 <= v <= 1.0 + 1e-12 for v in out.values())
