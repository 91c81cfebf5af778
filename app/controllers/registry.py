"""Controller families, variant names, and loading controllers by name (shipped or from a checkpoint).

Variant names: "quadrant", "vector", and "{mlp|lstm}" plus "-h{sizes}" for hidden sizes joined by
"_" ("mlp" = [], "mlp-h16_16" = [16, 16], "lstm-h128" = [128]). The study's four controllers
"quadrant", "vector", "mlp", "lstm" resolve through `shipped/study.json` to the variants that passed
screening, so a study name can mean a different variant than the bare variant name.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from torch import nn

from app.controllers.base import Controller
from app.controllers.lstm import LSTMConfig, LSTMController, LSTMModel
from app.controllers.mlp import MLPConfig, MLPController, MLPModel
from app.controllers.quadrant import QuadrantConfig, QuadrantController
from app.controllers.vector import VectorConfig, VectorController, VectorModel

SHIPPED_DIR = Path(__file__).resolve().parent / "shipped"
STUDY_FILE = "study.json"  # study name -> shipped variant name

# The paper's eight variants (spec C.6 "Autoregressive runs" plus the two baselines).
PAPER_VARIANTS = ("quadrant", "vector", "mlp", "mlp-h16_16", "lstm", "lstm-h2", "lstm-h16", "lstm-h128")
STUDY_CONTROLLERS = ("quadrant", "vector", "mlp", "lstm")

ControllerConfig = QuadrantConfig | VectorConfig | MLPConfig | LSTMConfig


@dataclass(frozen=True)
class Family:
    """What it takes to build one family: its config, its torch model (None: nothing to train)."""

    name: str
    config_cls: type[Any]
    model_cls: type[nn.Module] | None
    controller_cls: type[Controller]


FAMILIES: dict[str, Family] = {
    "quadrant": Family("quadrant", QuadrantConfig, None, QuadrantController),
    "vector": Family("vector", VectorConfig, VectorModel, VectorController),
    "mlp": Family("mlp", MLPConfig, MLPModel, MLPController),
    "lstm": Family("lstm", LSTMConfig, LSTMModel, LSTMController),
}

_VARIANT_RE = re.compile(r"^(?P<family>mlp|lstm)(?:-h(?P<sizes>\d+(?:_\d+)*))?$")


def parse_variant(name: str) -> tuple[str, tuple[int, ...]]:
    """Variant name -> (family, hidden sizes); raises ValueError with the accepted forms."""
    if name in ("quadrant", "vector"):
        return name, ()
    m = _VARIANT_RE.match(name)
    if m is None:
        expected = "quadrant, vector, mlp[-hN_M...], lstm[-hN...]"
        raise ValueError(f"unknown controller variant {name!r}; expected {expected}")
    sizes = tuple(int(s) for s in m["sizes"].split("_")) if m["sizes"] else ()
    if any(s <= 0 for s in sizes):
        raise ValueError(f"hidden sizes must be positive in {name!r}")
    return m["family"], sizes


def variant_name(family: str, hidden: tuple[int, ...] = ()) -> str:
    """Inverse of `parse_variant`."""
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; choose from {sorted(FAMILIES)}")
    if not hidden or family in ("quadrant", "vector"):
        return family
    return f"{family}-h" + "_".join(str(h) for h in hidden)


def make_config(name: str, **overrides: Any) -> ControllerConfig:
    """The default config of a variant, with `overrides` (e.g. hz=90) applied."""
    family, hidden = parse_variant(name)
    config = FAMILIES[family].config_cls()
    if family in ("mlp", "lstm"):
        config = replace(config, hidden=hidden)
    return replace(config, **overrides)


def family_of(config: ControllerConfig) -> Family:
    for family in FAMILIES.values():
        if isinstance(config, family.config_cls):
            return family
    raise TypeError(f"not a controller config: {config!r}")


def build_model(config: ControllerConfig) -> nn.Module | None:
    """A fresh torch model for the config's family (None for the untrainable quadrant)."""
    family = family_of(config)
    return None if family.model_cls is None else family.model_cls(config)


def build_controller(config: ControllerConfig, model: nn.Module | None, name: str) -> Controller:
    """The numpy inference controller from a config and (for trainable families) its trained model."""
    family = family_of(config)
    if family.model_cls is None:
        return family.controller_cls(config, name)
    if model is None:
        raise ValueError(f"{family.name} needs a trained model")
    return family.controller_cls(model, name)


def study_variants(directory: Path = SHIPPED_DIR) -> dict[str, str]:
    """Study name -> shipped variant name, from `study.json` (empty if nothing is shipped)."""
    path = directory / STUDY_FILE
    return json.loads(path.read_text()) if path.is_file() else {}


def resolve(name: str, directory: Path = SHIPPED_DIR) -> str:
    """A study name or variant name -> the variant name whose checkpoint to load."""
    variant = study_variants(directory).get(name, name)
    parse_variant(variant)  # a clear error for unknown names
    return variant


def load(name: str, directory: Path = SHIPPED_DIR) -> Controller:
    """Load a controller by study name ("quadrant", "vector", "mlp", "lstm") or variant name.

    Args:
        name: a study name (resolved through `study.json`) or any variant name with a checkpoint.
        directory: the folder of checkpoints; the package's shipped controllers by default.
    """
    return load_variant(resolve(name, directory), directory)


def load_variant(variant: str, directory: Path = SHIPPED_DIR) -> Controller:
    """Load exactly this variant's checkpoint (no study-name resolution: "mlp" means hidden [])."""
    from app.controllers.checkpoint import load_controller  # checkpoint imports this module

    parse_variant(variant)
    path = directory / f"{variant}.pt"
    if not path.is_file():
        available = sorted(p.stem for p in directory.glob("*.pt"))
        raise FileNotFoundError(f"no checkpoint for {variant!r} in {directory}; available: {available}")
    return load_controller(path)


def unavailable(names: Iterable[str], directory: Path = SHIPPED_DIR) -> list[str]:
    """The names among `names` that no checkpoint in `directory` serves (study names via study.json)."""
    shipped = {p.stem for p in directory.glob("*.pt")}
    variants = study_variants(directory)
    return [name for name in names if variants.get(name, name) not in shipped]
