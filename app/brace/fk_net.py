"""The paper's learned forward kinematics: an MLP (4 hidden layers of 200, ReLU), actuator -> head angles.

Its labels are exact: poses on a 0.1° grid of the allowed workspace go through the closed-form
`inverse` (pose -> actuators), so the net learns actuators -> pose without ever running the slow
numerical `forward`. Inputs and outputs are normalised to unit scale; training is Adam with an
exponential learning-rate decay. Inference runs in numpy with the normalisation folded into the
first and last layers (float32, plain matmuls): torch eager costs tens of µs per op at batch 1, and
the exo loop calls this every tick.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from app.brace.kinematics import BraceGeometry, forward, inverse, load_geometry

SHIPPED = Path(__file__).with_name("shipped") / "fk_net.pt"
FORMAT = 1
_CHUNK = 500_000  # rows per numpy pass over big grids (keeps the (N, 200) activations to ~400 MB)


@dataclass(frozen=True)
class Workspace:
    """A box of head poses in degrees; by default the allowed workspace (Limits, and a roll band)."""

    flexion: tuple[float, float] = (-3.0, 25.0)
    rotation: tuple[float, float] = (-30.0, 30.0)
    roll: tuple[float, float] = (-3.0, 3.0)

    def grown(self, margin: float) -> Workspace:
        """The box widened by `margin` degrees on every side."""
        return Workspace(*((lo - margin, hi + margin) for lo, hi in (self.flexion, self.rotation, self.roll)))


def pose_grid(box: Workspace, step: float, shift: float = 0.0, roll_step: float | None = None) -> np.ndarray:
    """(N, 3) head poses (rad) on a lattice of `step` degrees (roll: `roll_step`), shifted by `shift` steps.

    With shift 0 the lattice includes the box's corners; with shift 0.5 it holds the cells' centres,
    a grid no point of an unshifted lattice of the same (or half the) step lies on.
    """
    axes = []
    for (lo, hi), s in zip(
        (box.flexion, box.rotation, box.roll), (step, step, roll_step or step), strict=True
    ):
        n = int(math.floor((hi - lo) / s - shift + 1e-9)) + 1
        axes.append(np.radians(lo + s * (shift + np.arange(n))))
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack(mesh, axis=-1).reshape(-1, 3)


def labelled(g: BraceGeometry, poses: np.ndarray) -> np.ndarray:
    """(N, 3) poses -> (N, 3) actuator angles by `inverse`, in chunks; raises if any pose is unreachable."""
    q = np.empty_like(poses)
    for i in range(0, len(poses), _CHUNK):
        q[i : i + _CHUNK] = inverse(g, poses[i : i + _CHUNK])
    if not np.all(np.isfinite(q)):
        raise ValueError("the workspace holds poses the brace cannot reach; check the geometry")
    return q


@dataclass(frozen=True)
class FkNetConfig:
    """The network: 3 actuator angles -> hidden ReLU layers -> 3 head angles (the paper: 4 x 200)."""

    hidden: tuple[int, ...] = (200, 200, 200, 200)


class FkModel(nn.Module):
    """The torch MLP, with the normalisation of inputs and outputs as buffers (rad in, rad out)."""

    def __init__(self, config: FkNetConfig) -> None:
        super().__init__()
        self.config = config
        sizes = (3, *config.hidden)
        layers: list[nn.Module] = []
        for a, b in zip(sizes[:-1], sizes[1:], strict=True):
            layers += [nn.Linear(a, b), nn.ReLU()]
        self.net = nn.Sequential(*layers, nn.Linear(sizes[-1], 3))
        for name in ("in_mean", "out_mean"):
            self.register_buffer(name, torch.zeros(3))
        for name in ("in_scale", "out_scale"):
            self.register_buffer(name, torch.ones(3))

    def forward(
        self, q: torch.Tensor, target: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(B, 3) actuator angles -> ((B, 3) head angles, MSE in normalised units if `target` given)."""
        y = self.net((q - self.in_mean) / self.in_scale)  # (B, 3), normalised head angles
        loss = (
            None if target is None else nn.functional.mse_loss(y, (target - self.out_mean) / self.out_scale)
        )
        return y * self.out_scale + self.out_mean, loss


@dataclass(frozen=True)
class TrainConfig:
    """How `train_fk` runs (the shipped checkpoint's values are the defaults)."""

    step_deg: float = 0.1  # grid resolution of the training poses
    margin_deg: float = 1.0  # the grid overhangs the workspace so its edges are not the net's
    epochs: int = 1
    batch: int = 1024
    lr: float = 2e-3
    lr_final: float = 2e-6  # exponential decay to this over the whole run
    seed: int = 0
    threads: int = 1  # on the shared 2-core machine one thread trained ~4x faster than two
    workspace: Workspace = field(default_factory=Workspace)


class FkNet:
    """The learned FK for inference: numpy weights (normalisation folded in) plus the torch model."""

    def __init__(self, model: FkModel, card: dict[str, Any] | None = None) -> None:
        self.model = model.eval()
        self.card = card or {}
        with torch.no_grad():
            linears = [m for m in model.net if isinstance(m, nn.Linear)]
            ws = [m.weight.double().numpy().T.copy() for m in linears]  # (in, out) each
            bs = [m.bias.double().numpy().copy() for m in linears]
            in_mean, in_scale = model.in_mean.double().numpy(), model.in_scale.double().numpy()
            out_mean, out_scale = model.out_mean.double().numpy(), model.out_scale.double().numpy()
        # (q - m) / s @ W + b = q @ (W / s[:, None]) + (b - (m / s) @ W); likewise the output scaling.
        bs[0] = bs[0] - (in_mean / in_scale) @ ws[0]
        ws[0] = ws[0] / in_scale[:, None]
        ws[-1], bs[-1] = ws[-1] * out_scale, bs[-1] * out_scale + out_mean
        self._w = [w.astype(np.float32) for w in ws]
        self._b = [b.astype(np.float32) for b in bs]
        self._h = [np.empty(w.shape[1], np.float32) for w in self._w]  # batch-1 activations, reused

    @classmethod
    def load(cls, path: Path | None = None) -> FkNet:
        """Read a checkpoint (default: the shipped one) and the model card beside it, if any."""
        path = path or SHIPPED
        payload = torch.load(path, map_location="cpu", weights_only=True)
        if payload.get("format") != FORMAT:
            raise ValueError(f"{path}: unsupported FK checkpoint format {payload.get('format')!r}")
        model = FkModel(FkNetConfig(hidden=tuple(payload["config"]["hidden"])))
        model.load_state_dict(payload["state_dict"])
        card_path = path.with_suffix(".json")
        card = json.loads(card_path.read_text()) if card_path.exists() else None
        return cls(model, card)

    def trained_for(self, geometry: BraceGeometry) -> bool:
        """Whether the card says the net learned this geometry (a changed brace.yaml needs a new net)."""
        return self.card.get("data", {}).get("geometry") == _json(asdict(geometry))

    def save(self, path: Path) -> None:
        """Write the checkpoint `path` (.pt) and its model card (.json) beside it."""
        path.parent.mkdir(parents=True, exist_ok=True)
        state = {k: v.detach().clone() for k, v in self.model.state_dict().items()}
        torch.save({"format": FORMAT, "config": asdict(self.model.config), "state_dict": state}, path)
        path.with_suffix(".json").write_text(json.dumps(self.card, indent=2) + "\n")

    def predict(self, q: np.ndarray) -> np.ndarray:
        """(3,) or (N, 3) actuator angles (rad) -> head angles (rad), float64; numpy, no torch call.

        At batch 1 every layer writes into a preallocated buffer, so a call is a handful of BLAS
        matrix-vector products and ReLUs (~13 µs here); the buffers make one FkNet per thread.
        """
        x = np.asarray(q, dtype=np.float32)
        if x.shape == (3,):
            h = x
            last = len(self._w) - 1
            for i, (w, b, out) in enumerate(zip(self._w, self._b, self._h, strict=True)):
                np.dot(h, w, out=out)
                out += b
                if i < last:
                    np.maximum(out, 0.0, out=out)
                h = out
            return h.astype(np.float64)
        assert x.ndim == 2 and x.shape[1] == 3, f"expected (3,) or (N, 3), got {x.shape}"
        result = np.empty(x.shape, np.float64)
        for i in range(0, len(x), _CHUNK):
            h = x[i : i + _CHUNK]
            for j, (w, b) in enumerate(zip(self._w, self._b, strict=True)):
                h = h @ w + b
                if j < len(self._w) - 1:
                    np.maximum(h, 0.0, out=h)
            result[i : i + _CHUNK] = h
        return result


def _json(value: Any) -> Any:
    """`value` as it reads back from JSON (tuples become lists), so cards compare equal after a save."""
    return json.loads(json.dumps(value))


def accuracy(net: FkNet, q: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """Errors of `net` on (N, 3) actuator angles against the (N, 3) true head angles, in degrees."""
    err = np.degrees(np.abs(net.predict(q) - truth))  # (N, 3)
    out = {"rms_deg": float(np.sqrt(np.mean(err**2))), "max_deg": float(err.max()), "points": len(q)}
    for k, name in enumerate(("flexion", "rotation", "roll")):
        out[f"{name}_rms_deg"] = float(np.sqrt(np.mean(err[:, k] ** 2)))
        out[f"{name}_max_deg"] = float(err[:, k].max())
    return out


def evaluation_grid(box: Workspace, step: float = 0.1, roll_step: float = 0.5) -> np.ndarray:
    """The test poses: the cells' centres of a `step` lattice over `box` (so none lies on the training
    lattice), roll, which the envelope holds at 0, on a coarser lattice of `roll_step`."""
    return pose_grid(box, step, shift=0.5, roll_step=roll_step)


def exact_forward(g: BraceGeometry, q: np.ndarray, *, progress: bool = False) -> np.ndarray:
    """`forward` over many rows, in chunks (the reference the net is scored against)."""
    out = np.empty_like(q)
    chunk = _CHUNK // 10
    for i in tqdm(range(0, len(q), chunk), desc="exact forward", unit="chunk", disable=not progress):
        out[i : i + chunk] = forward(g, q[i : i + chunk])
    return out


def score(
    net: FkNet,
    geometry: BraceGeometry | None = None,
    box: Workspace = Workspace(),
    step: float = 0.1,
    roll_step: float = 0.5,
    *,
    progress: bool = False,
) -> dict[str, Any]:
    """The net's errors (degrees) on `evaluation_grid(box, step, roll_step)` against the exact `forward`.

    Actuator angles come from `inverse` of the grid's poses; the truth is `forward` of those, solved
    from its own first guess (it returns the grid's poses to ~1e-9°, reported as `forward_vs_grid_deg`).
    """
    g = geometry or load_geometry()
    poses = evaluation_grid(box, step, roll_step)
    q = labelled(g, poses)
    truth = exact_forward(g, q, progress=progress)
    if not np.all(np.isfinite(truth)):
        raise RuntimeError("the exact forward solve failed on the test grid")
    return {
        "test_grid": {
            "box_deg": asdict(box),
            "step_deg": step,
            "roll_step_deg": roll_step,
            "shift": "half a step on every axis (cell centres; no training pose among them)",
        },
        "reference": "app.brace.kinematics.forward (damped Newton, residual < 1e-11 rad)",
        "forward_vs_grid_deg": float(np.degrees(np.abs(truth - poses).max())),
        **accuracy(net, q, truth),
    }


def train_fk(
    config: TrainConfig = TrainConfig(),
    geometry: BraceGeometry | None = None,
    *,
    progress: bool = False,
    net_config: FkNetConfig = FkNetConfig(),
) -> FkNet:
    """Train the FK network on the grid of `config`; returns it with its card (`score` adds accuracy)."""
    g = geometry or load_geometry()
    t0 = time.perf_counter()
    box = config.workspace.grown(config.margin_deg)
    poses = pose_grid(box, config.step_deg)
    q = labelled(g, poses)
    torch.manual_seed(config.seed)
    torch.set_num_threads(config.threads)
    model = FkModel(net_config)
    for name, data in (("in", q), ("out", poses)):  # per-axis centre and half-range -> about [-1, 1]
        lo, hi = data.min(0), data.max(0)
        getattr(model, f"{name}_mean").copy_(torch.as_tensor((lo + hi) / 2))
        getattr(model, f"{name}_scale").copy_(torch.as_tensor((hi - lo) / 2))
    x = torch.as_tensor(q, dtype=torch.float32)
    y = torch.as_tensor(poses, dtype=torch.float32)
    n = len(x)
    steps_per_epoch = n // config.batch
    total = steps_per_epoch * config.epochs
    opt = torch.optim.Adam(model.parameters(), lr=config.lr)
    gamma = (config.lr_final / config.lr) ** (1 / max(total - 1, 1))
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma)
    gen = torch.Generator().manual_seed(config.seed)
    bar = tqdm(total=total, desc="train fk_net", unit="step", disable=not progress)
    losses = []
    model.train()
    for _epoch in range(config.epochs):
        perm = torch.randperm(n, generator=gen)
        running = 0.0
        for s in range(steps_per_epoch):
            idx = perm[s * config.batch : (s + 1) * config.batch]
            _, loss = model(x[idx], y[idx])
            assert loss is not None
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            running += loss.item()
            bar.update()
            if s % 100 == 0:
                bar.set_postfix(loss=f"{loss.item():.2e}", lr=f"{sched.get_last_lr()[0]:.1e}", refresh=False)
        losses.append(running / steps_per_epoch)
    bar.close()
    from app.controllers.checkpoint import library_versions  # the controllers' card helper, reused

    card = {
        "name": "fk_net",
        "description": "learned forward kinematics of the 3-RRS brace: actuator angles -> head angles",
        "architecture": {
            "inputs": "3 actuator angles (rad, from their zero-pose positions)",
            "outputs": "3 head angles (flexion, rotation, roll; rad)",
            "hidden": list(net_config.hidden),
            "activation": "relu",
            "normalisation": "per-axis centre and half-range of the training set, inputs and outputs",
            "parameters": sum(p.numel() for p in model.parameters()),
        },
        "seed": config.seed,
        "data": {
            "labels": "app.brace.kinematics.inverse of each pose (closed form, exact)",
            "geometry": asdict(g),
            "workspace_deg": asdict(config.workspace),
            "margin_deg": config.margin_deg,
            "grid_deg": asdict(box),
            "step_deg": config.step_deg,
            "poses": n,
            "paper_poses": 28_000_000,
        },
        "training": {
            "optimizer": "Adam",
            "lr": config.lr,
            "lr_final": config.lr_final,
            "schedule": "exponential decay per step",
            "batch": config.batch,
            "epochs": config.epochs,
            "steps": total,
            "threads": config.threads,
            "loss": "MSE of normalised head angles",
            "epoch_loss": losses,
            "seconds": round(time.perf_counter() - t0, 1),
        },
        "versions": library_versions(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    return FkNet(model, _json(card))
