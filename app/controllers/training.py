"""Training: Adam on the MSE of the per-step head change, whole trials advanced in lockstep.

Spec C.6 with one documented change for speed: the paper takes an optimizer step after every time
step (truncated BPTT of length 1). Here a batch of whole trials is advanced through time in windows
of `bptt` steps; each window is one forward over (B, bptt, 9), one masked MSE, one optimizer step,
and the LSTM state carries into the next window detached (truncated BPTT of length `bptt`). With
bptt=1 this is exactly the paper's loop. Early stopping on the validation MSE (patience 5); the
best-validation weights are kept and evaluated (PY tested the last epoch's weights, spec F.8).
"""

from __future__ import annotations

import copy
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from app.controllers.base import Controller, State
from app.controllers.checkpoint import ModelCard, describe, library_versions, save_checkpoint
from app.controllers.dataset import Sequences, Split, TrainingData, make_sequences
from app.controllers.registry import ControllerConfig, build_controller, build_model, family_of


@dataclass(frozen=True)
class TrainConfig:
    lr: float = 1e-3  # Adam learning rate (PY's CLI default)
    batch: int = 32  # sequences advanced together in lockstep
    bptt: int = 64  # time steps per optimizer step (1 = the paper's loop)
    max_epochs: int = 100
    patience: int = 5  # epochs without a validation improvement before stopping
    min_delta: float = 0.0  # an improvement must beat the best validation MSE by this much
    seed: int = 0
    threads: int = 1  # torch intra-op threads; fixed so runs reproduce bit for bit


@dataclass
class TrainResult:
    """The best-validation model and the curves that led to it."""

    model: nn.Module
    train_loss: list[float] = field(default_factory=list)  # per epoch, step-weighted mean MSE
    val_loss: list[float] = field(default_factory=list)  # per epoch, over whole validation sequences
    best_epoch: int = 0  # 1-based; 0 = the initial weights were never beaten
    seconds: float = 0.0


def seed_everything(seed: int, threads: int) -> None:
    """Determinism: one seed for torch and numpy, fixed thread count, deterministic kernels."""
    torch.manual_seed(seed)
    np.random.seed(seed)
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)


def _detach(state: State) -> State:
    return None if state is None else (state[0].detach(), state[1].detach())


@torch.no_grad()
def predict(model: nn.Module, seqs: Sequences, chunk: int = 1024) -> np.ndarray:
    """(S, T, 2) teacher-forced predictions over whole sequences, state carried from the start."""
    model.eval()
    x = torch.from_numpy(seqs.obs)  # (S, T, 9)
    out = torch.zeros(x.shape[0], x.shape[1], 2)
    state: State = None
    for t0 in range(0, x.shape[1], chunk):
        y, _, state = model(x[:, t0 : t0 + chunk], state=state)  # (S, chunk, 2)
        out[:, t0 : t0 + chunk] = y
    return out.numpy()


def sequence_errors(pred: np.ndarray, seqs: Sequences) -> tuple[np.ndarray, np.ndarray]:
    """Per sequence: (sum over real steps of the squared error averaged over both outputs, step count)."""
    sq = ((pred - seqs.targets) ** 2).mean(axis=-1) * seqs.mask  # (S, T)
    return sq.sum(axis=1).astype(np.float64), seqs.mask.sum(axis=1).astype(np.float64)


def controller_predict(controller: Controller, seqs: Sequences) -> np.ndarray:
    """(S, T, 2) teacher-forced predictions of the inference controller (the path that ships)."""
    out = np.zeros(seqs.targets.shape, dtype=np.float64)
    controller.reset(len(seqs))
    for t in range(seqs.obs.shape[1]):
        out[:, t] = controller.step(seqs.obs[:, t])  # padded rows are masked out later
    return out


def mse_by_task(pred: np.ndarray, seqs: Sequences) -> dict[str, float]:
    """Teacher-forced MSE per task (step-weighted) and "mean", the mean over tasks (as PY reports)."""
    if len(seqs) == 0:
        return {}
    sums, counts = sequence_errors(pred, seqs)
    tasks = np.asarray(seqs.tasks)
    out = {str(t): float(sums[tasks == t].sum() / counts[tasks == t].sum()) for t in sorted(set(seqs.tasks))}
    out["mean"] = float(np.mean(list(out.values())))
    return out


def _val_mse(model: nn.Module, seqs: Sequences) -> float:
    sums, counts = sequence_errors(predict(model, seqs), seqs)
    return float(sums.sum() / counts.sum())


def train(
    model: nn.Module, train_seqs: Sequences, val_seqs: Sequences, config: TrainConfig, progress: bool = True
) -> TrainResult:
    """Fit `model` (a family's torch model: forward(x, targets, mask, state) -> (out, loss, state)).

    Each epoch shuffles whole sequences (seeded), groups them into batches of `config.batch`, and
    walks each batch through time in windows of `config.bptt` steps (see the module docstring).

    Returns:
        the result holding a copy of the best-validation model.
    """
    seed_everything(config.seed, config.threads)
    rng = np.random.default_rng(config.seed)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.lr)
    result = TrainResult(model=copy.deepcopy(model))
    best = _val_mse(model, val_seqs)
    stale = 0
    start = time.perf_counter()
    epochs = tqdm(range(1, config.max_epochs + 1), desc=f"train {type(model).__name__}", disable=not progress)
    for epoch in epochs:
        model.train()
        total, steps = 0.0, 0
        order = rng.permutation(len(train_seqs))
        for b0 in range(0, len(order), config.batch):
            batch = train_seqs.subset(order[b0 : b0 + config.batch])
            x = torch.from_numpy(batch.obs)  # (B, T, 9)
            y = torch.from_numpy(batch.targets)  # (B, T, 2)
            m = torch.from_numpy(batch.mask)  # (B, T)
            state: State = None
            for t0 in range(0, x.shape[1], config.bptt):
                window = slice(t0, t0 + config.bptt)
                n = int(m[:, window].sum())
                if n == 0:
                    break  # padding only from here on
                optimizer.zero_grad(set_to_none=True)
                _, loss, state = model(x[:, window], y[:, window], m[:, window], state)
                loss.backward()
                optimizer.step()
                state = _detach(state)
                total += float(loss.detach()) * n
                steps += n
        result.train_loss.append(total / max(steps, 1))
        val = _val_mse(model, val_seqs)
        result.val_loss.append(val)
        if val < best - config.min_delta:
            best, stale = val, 0
            result.model = copy.deepcopy(model)
            result.best_epoch = epoch
        else:
            stale += 1
        epochs.set_postfix(train=f"{result.train_loss[-1]:.3g}", val=f"{val:.3g}", best=f"{best:.3g}")
        if stale >= config.patience:
            break
    result.seconds = time.perf_counter() - start
    result.model.eval()
    return result


HEAD_ROWS_HZ = 90.0  # the head-change rows every dataset is built from


def rate_divisor(hz: float) -> int:
    """90 Hz -> 1, 45 Hz -> 2: the k of rows[s::k]."""
    k = round(HEAD_ROWS_HZ / hz)
    if k < 1 or abs(HEAD_ROWS_HZ / k - hz) > 1e-6:
        raise ValueError(f"rate must be 90 Hz divided by a whole number (90, 45, 30, ...), got {hz}")
    return k


def plot_losses(result: TrainResult, title: str, path: Path) -> None:
    """Training and validation MSE per epoch (log scale), best epoch marked."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=100)
    epochs = np.arange(1, len(result.train_loss) + 1)
    ax.semilogy(epochs, result.train_loss, label="train")
    ax.semilogy(epochs, result.val_loss, label="validation")
    if result.best_epoch:
        ax.axvline(result.best_epoch, color="0.6", ls="--", lw=1, label=f"best (epoch {result.best_epoch})")
    ax.set(xlabel="epoch", ylabel="MSE (rad² per step)", title=title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run(
    name: str,
    config: ControllerConfig,
    data: TrainingData,
    split: Split,
    out: Path,
    train_config: TrainConfig,
    progress: bool = True,
) -> ModelCard:
    """Train one variant (or, for the quadrant, only evaluate it) and write its checkpoint, card and curves.

    Args:
        name: the variant name, used for the files `{name}.pt`, `{name}.json`, `{name}_loss.png`.
        config: the variant's config (its `hz` decides the rate of the sequences).
        data: trials and participant groups.
        split: participant ids per split.
        out: output folder.
        train_config: optimizer, batching and early-stopping settings.
    """
    k = rate_divisor(config.hz)
    seqs = {s: make_sequences(data.of(getattr(split, s)), k) for s in ("train", "val", "test")}
    for s in ("train", "val"):
        if len(seqs[s]) == 0:
            raise ValueError(f"the {s} split has no usable trials")
    seed_everything(train_config.seed, train_config.threads)  # before the weights are drawn
    model = build_model(config)
    result = None
    if model is not None:
        result = train(model, seqs["train"], seqs["val"], train_config, progress=progress)
        model = result.model
    controller = build_controller(config, model, name)
    metrics = {s: mse_by_task(controller_predict(controller, q), q) for s, q in seqs.items()}
    training: dict[str, object] = {"trained": result is not None, "config": asdict(train_config)}
    if result is not None:
        training |= {
            "epochs": len(result.train_loss),
            "best_epoch": result.best_epoch,
            "seconds": round(result.seconds, 2),
            "train_loss": result.train_loss,
            "val_loss": result.val_loss,
            "loss_curve": f"{name}_loss.png",
            "bptt_note": "truncated BPTT of `bptt` steps per optimizer step; the paper used 1",
        }
    card = ModelCard(
        name=name,
        family=family_of(config).name,
        hz=config.hz,
        architecture=describe(config, model),
        seed=train_config.seed,
        data=data.info
        | {
            "rate_divisor": k,
            "sequences": {s: len(q) for s, q in seqs.items()},
            "steps": {s: int(q.mask.sum()) for s, q in seqs.items()},
        },
        split=split.as_dict(),
        metrics=metrics,
        training=training,
        versions=library_versions(),
        created=time.strftime("%Y-%m-%dT%H:%M:%S"),
    )
    save_checkpoint(out, name, config, model, card)
    if result is not None:
        plot_losses(result, f"{name} ({config.hz:g} Hz)", out / f"{name}_loss.png")
    return card
