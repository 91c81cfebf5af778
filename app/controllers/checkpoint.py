"""Checkpoints (torch file: variant, config, weights) and their JSON model cards.

A checkpoint carries everything needed to rebuild its controller (nanoGPT's `model_args` idea): the
variant name, the family's config and the state dict. It is read with `weights_only=True`, so
loading a file never runs pickled code. The model card beside it (`{variant}.json`) says how it was
made: architecture, rate, data, split, seed, metrics, training time and library versions.
"""

from __future__ import annotations

import json
import platform
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from app.controllers.base import Controller
from app.controllers.registry import FAMILIES, ControllerConfig, build_controller, build_model, family_of

FORMAT = 1


@dataclass
class ModelCard:
    """What a run made and how; written as `{name}.json` next to `{name}.pt`."""

    name: str  # variant name
    family: str
    hz: float
    architecture: dict[str, Any]  # config fields, parameter count, a one-line description
    seed: int | None = None
    data: dict[str, Any] = field(default_factory=dict)  # sources, rows, rate, blink handling, counts
    split: dict[str, list[str]] = field(default_factory=dict)  # train / val / test participant ids
    metrics: dict[str, dict[str, float]] = field(default_factory=dict)  # split -> task (and "mean") -> MSE
    training: dict[str, Any] = field(default_factory=dict)  # optimizer, epochs, early stopping, time
    versions: dict[str, str] = field(default_factory=dict)
    created: str = ""

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=False)

    @classmethod
    def from_json(cls, text: str) -> ModelCard:
        raw = json.loads(text)
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in raw.items() if k in known})


def library_versions() -> dict[str, str]:
    """The versions a run depended on, for the model card."""
    import app

    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "neckstudy": getattr(app, "__version__", "0"),
    }


def describe(config: ControllerConfig, model: nn.Module | None) -> dict[str, Any]:
    """The card's `architecture` entry."""
    n_params = 0 if model is None else sum(p.numel() for p in model.parameters())
    return {"config": asdict(config), "parameters": n_params, "module": repr(model) if model else None}


def save_checkpoint(
    directory: Path, name: str, config: ControllerConfig, model: nn.Module | None, card: ModelCard
) -> Path:
    """Write `{name}.pt` and `{name}.json` into `directory`; returns the checkpoint path."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.pt"
    payload = {
        "format": FORMAT,
        "name": name,
        "family": family_of(config).name,
        "config": asdict(config),
        "state_dict": {} if model is None else {k: v.detach().clone() for k, v in model.state_dict().items()},
    }
    torch.save(payload, path)
    (directory / f"{name}.json").write_text(card.to_json() + "\n")
    return path


def _config_from_dict(cls: type[Any], raw: dict[str, Any]) -> ControllerConfig:
    # JSON-ish round trips turn tuples into lists; the configs are frozen dataclasses of tuples.
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()})


def load_checkpoint(path: Path) -> tuple[str, ControllerConfig, nn.Module | None]:
    """Read a checkpoint -> (variant name, config, model with its weights or None)."""
    payload = torch.load(path, map_location="cpu", weights_only=True)
    if payload.get("format") != FORMAT:
        raise ValueError(f"{path}: unsupported checkpoint format {payload.get('format')!r}")
    family = FAMILIES[payload["family"]]
    config = _config_from_dict(family.config_cls, payload["config"])
    model = build_model(config)
    if model is not None:
        model.load_state_dict(payload["state_dict"])
        model.eval()
    return payload["name"], config, model


def load_controller(path: Path) -> Controller:
    """The inference controller stored in a checkpoint file."""
    name, config, model = load_checkpoint(path)
    return build_controller(config, model, name)


def read_card(path: Path) -> ModelCard:
    """The model card of a checkpoint (`x.pt` -> `x.json`) or the card file itself."""
    return ModelCard.from_json(path.with_suffix(".json").read_text())
