"""Trials -> aligned (observation, per-step head change) sequences, and the participant-level split.

Spec B.7 / C.6: on the ~90 Hz head-change rows with blinks repaired (nlerp), a rate-k model sees
the sub-sequences rows[s::k] for every shift s; X = rows[:-1] (9 numbers), and the target is
Y = [pitch(h_{t+1}) - pitch(h_t), yaw(h_{t+1}) - yaw(h_t)] with pitch = atan2(y, z), yaw = atan2(x, z).
Sequences of unequal length are zero-padded into one array with a mask (instead of PY's truncation
to the shortest trial, which would throw away most of the 90 s recordings next to the 7 s ones).
"""

from __future__ import annotations

import tempfile
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.controllers.base import OBS_DIM, OUT_DIM
from app.gaze.blinks import repair_blinks
from app.gaze.discover import load_all
from app.gaze.resample import downsample
from app.gaze.synthetic.generate import generate_session
from app.gaze.trial import Trial
from app.geometry import pitch_yaw

# Spec B.7 "Split" with the paper's numbers: of 25 participants, 18 train the model (3 of them for
# validation / early stopping) and 7 are held out for testing and screening.
PAPER_PARTICIPANTS = 25
PAPER_TEST = 7
PAPER_VAL = 3


def step_targets(head: np.ndarray) -> np.ndarray:
    """(N, 3) head directions -> (N - 1, 2) per-step (Δpitch, Δyaw), wrapped to (-pi, pi]."""
    d = np.diff(pitch_yaw(head), axis=0)  # (N - 1, 2)
    return (d + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Sequences:
    """Padded training sequences; row i is one (trial, shift) pair."""

    obs: np.ndarray  # (S, T, 9) float32, zero after each sequence's end
    targets: np.ndarray  # (S, T, 2) float32
    mask: np.ndarray  # (S, T) bool, True on real steps
    participants: tuple[str, ...]  # (S,)
    tasks: tuple[str, ...]  # (S,)
    trials: tuple[int, ...]  # (S,) trial index within its task
    shifts: tuple[int, ...]  # (S,) offset s of rows[s::k]

    def __len__(self) -> int:
        return int(self.obs.shape[0])

    @property
    def lengths(self) -> np.ndarray:
        return self.mask.sum(axis=1)

    def subset(self, index: Sequence[int] | np.ndarray) -> Sequences:
        """The given rows, trimmed to their longest length."""
        idx = np.asarray(index, dtype=np.int64)
        t = int(self.mask[idx].sum(axis=1).max()) if idx.size else 0
        return Sequences(
            obs=self.obs[idx, :t],
            targets=self.targets[idx, :t],
            mask=self.mask[idx, :t],
            participants=tuple(self.participants[i] for i in idx),
            tasks=tuple(self.tasks[i] for i in idx),
            trials=tuple(self.trials[i] for i in idx),
            shifts=tuple(self.shifts[i] for i in idx),
        )


def trial_sequences(trial: Trial, rate_divisor: int = 1) -> list[tuple[np.ndarray, np.ndarray]]:
    """One trial (already on head-change rows) -> [(obs (L, 9), targets (L, 2))] per shift.

    Blinks are repaired here so every consumer trains on the same eye vectors.
    """
    repaired, _ = repair_blinks(trial)
    out = []
    for s in range(rate_divisor):
        part = downsample(repaired, rate_divisor, s)
        if len(part) < 2:
            continue
        out.append((part.observations[:-1], step_targets(part.head)))
    return out


def make_sequences(trials: Sequence[Trial], rate_divisor: int = 1) -> Sequences:
    """Stack all (trial, shift) sequences of `trials` into padded arrays.

    Args:
        trials: trials on the ~90 Hz head-change rows (`rows="head"` when loading).
        rate_divisor: 1 for a 90 Hz model, 2 for 45 Hz (both shifts become sequences).
    """
    items = []
    for trial in trials:
        for s, (x, y) in enumerate(trial_sequences(trial, rate_divisor)):
            items.append((trial, s, x, y))
    t_max = max((len(x) for *_, x, _ in items), default=0)
    obs = np.zeros((len(items), t_max, OBS_DIM), dtype=np.float32)
    targets = np.zeros((len(items), t_max, OUT_DIM), dtype=np.float32)
    mask = np.zeros((len(items), t_max), dtype=bool)
    for i, (_, _, x, y) in enumerate(items):
        obs[i, : len(x)] = x
        targets[i, : len(y)] = y
        mask[i, : len(x)] = True
    return Sequences(
        obs=obs,
        targets=targets,
        mask=mask,
        participants=tuple(t.participant for t, *_ in items),
        tasks=tuple(t.task for t, *_ in items),
        trials=tuple(t.index for t, *_ in items),
        shifts=tuple(s for _, s, *_ in items),
    )


@dataclass(frozen=True)
class Split:
    """Participant ids per split; no participant is in two splits."""

    train: tuple[str, ...]
    val: tuple[str, ...]
    test: tuple[str, ...]

    def as_dict(self) -> dict[str, list[str]]:
        return {"train": list(self.train), "val": list(self.val), "test": list(self.test)}


def split_sizes(n: int) -> tuple[int, int]:
    """(n_val, n_test) for a group of n participants: the paper's 3/7 of 25, scaled, at least 1 each.

    Groups of fewer than 3 cannot give one participant to each split and go to training entirely.
    """
    if n < 3:
        return 0, 0
    n_test = max(1, round(n * PAPER_TEST / PAPER_PARTICIPANTS))
    n_val = max(1, round((n - n_test) * PAPER_VAL / (PAPER_PARTICIPANTS - PAPER_TEST)))
    n_test = min(n_test, n - 2)
    n_val = min(n_val, n - n_test - 1)
    return n_val, n_test


def split_participants(
    participants: Sequence[str],
    seed: int,
    *,
    groups: Mapping[str, str] | None = None,
    val: Sequence[str] = (),
    test: Sequence[str] = (),
    train_only: Collection[str] = (),
) -> Split:
    """Seeded participant-level split, drawn per group (e.g. real and synthetic participants).

    Each group is split separately so the held-out set always holds real participants when there are
    enough of them. Within a group the order is `np.random.default_rng(seed).permutation` of the
    sorted ids (as PY's train.py); the first n_val go to validation, the last n_test to test.

    Args:
        participants: all participant ids.
        seed: the split's seed.
        groups: participant -> group name (default: one group).
        val, test: participants pinned to validation / test; a group with a pinned participant in a
            split draws no more for that split.
        train_only: groups that only train (e.g. "synthetic": augmentation, while validation,
            early stopping and the held-out test judge real participants).
    """
    ids = sorted(set(participants))
    pinned = set(val) | set(test)
    unknown = pinned - set(ids)
    if unknown:
        raise ValueError(f"pinned participants not in the data: {sorted(unknown)}")
    if set(val) & set(test):
        raise ValueError(f"participants pinned to both val and test: {sorted(set(val) & set(test))}")
    groups = groups or {}
    rng = np.random.default_rng(seed)
    out = {"train": [], "val": list(val), "test": list(test)}
    for group in sorted({groups.get(p, "") for p in ids}):
        members = [p for p in ids if groups.get(p, "") == group]
        n_val, n_test = (0, 0) if group in train_only else split_sizes(len(members))
        if any(p in val for p in members):
            n_val = 0
        if any(p in test for p in members):
            n_test = 0
        free = [members[i] for i in rng.permutation(len(members)) if members[i] not in pinned]
        n_test = min(n_test, max(len(free) - n_val - 1, 0))
        out["val"] += free[:n_val]
        out["test"] += free[len(free) - n_test :] if n_test else []
        out["train"] += free[n_val : len(free) - n_test]
    if not out["train"]:
        raise ValueError("the split leaves no participant for training")
    return Split(**{k: tuple(sorted(v)) for k, v in out.items()})


@dataclass(frozen=True)
class TrainingData:
    """The trials a run learns from, which group each participant belongs to, and a card summary."""

    trials: tuple[Trial, ...]
    groups: dict[str, str]  # participant -> "real" | "synthetic"
    info: dict[str, object]

    def of(self, participants: Sequence[str]) -> list[Trial]:
        keep = set(participants)
        return [t for t in self.trials if t.participant in keep]


def load_training_data(
    recordings_dir: Path | None, synthetic: int = 0, synthetic_seed: int = 0, synthetic_duration: float = 90.0
) -> TrainingData:
    """Real recordings (head-change rows) plus `synthetic` seeded synthetic participants.

    Args:
        recordings_dir: the lab's recordings (any layout `app.gaze.discover` finds); None = none.
        synthetic: how many synthetic participants to generate (in memory, reproducibly).
        synthetic_seed: their seed.
        synthetic_duration: seconds per synthetic trial (90 s as in the study; shorter for tests).
    """
    trials: list[Trial] = []
    if recordings_dir is not None:
        trials += load_all(recordings_dir, rows="head", targets=False)
    groups = {t.participant: "real" for t in trials}
    if synthetic:
        synth = synthetic_trials(synthetic, synthetic_seed, synthetic_duration)
        clash = {t.participant for t in synth} & set(groups)
        if clash:
            raise ValueError(f"synthetic participant ids clash with recordings: {sorted(clash)}")
        trials += synth
        groups |= {t.participant: "synthetic" for t in synth}
    if not trials:
        raise ValueError("no training data: no recordings found and no synthetic participants asked for")
    info: dict[str, object] = {
        "recordings": None if recordings_dir is None else Path(recordings_dir).name,
        "rows": "head-change rows (~90 Hz), blinks repaired by nlerp",
        "synthetic": {"participants": synthetic, "seed": synthetic_seed, "duration_s": synthetic_duration},
        "participants": {
            g: sorted(p for p, v in groups.items() if v == g) for g in sorted(set(groups.values()))
        },
        "trials": len(trials),
    }
    return TrainingData(trials=tuple(trials), groups=groups, info=info)


def synthetic_trials(participants: int, seed: int, duration: float = 90.0) -> list[Trial]:
    """Seeded synthetic participants (`app.gaze.synthetic`), read back through the raw-file loader.

    They are written in the recordings' own layout to a temporary folder and loaded exactly as the
    real recordings are (head-change rows), so both kinds of data take the same path.
    """
    with tempfile.TemporaryDirectory(prefix="neckstudy-synth-") as tmp:
        for number in range(participants):
            generate_session(Path(tmp), number, seed=seed, duration=duration)
        return load_all(Path(tmp), rows="head", targets=False)
