"""The screening protocol (`study_protocols/screening.yaml`): controllers, rollout, rejection rule.

The sim layer's rejection rule lives here, not in code: per task, thresholds in degrees on the
median and the spread (interquartile range) of the per-trial mean angle between the simulated and
the recorded head, plus a cap on the share of trials that diverge. Loaded with the study
protocols' YAML reader (duplicate keys and syntax errors reported with their line).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from app.controllers.registry import parse_variant
from app.gaze.trial import TASKS
from app.screening.rollout import RolloutConfig
from app.study.protocol import ProtocolError, read_yaml, validation_problems


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Thresholds(_Model):
    """Rejection thresholds for one task, degrees; a controller must meet all of them."""

    max_median_deg: float = Field(gt=0, allow_inf_nan=False)
    max_iqr_deg: float = Field(gt=0, allow_inf_nan=False)
    diverged_deg: float = Field(default=45.0, gt=0, allow_inf_nan=False)  # a trial this far off diverged
    max_diverged_fraction: float = Field(default=0.0, ge=0, le=1)


class Rollout(_Model):
    """The virtual participant of the rollout (spec D.3); metres and degrees."""

    eye_offsets_m: tuple[tuple[float, float, float], tuple[float, float, float]]
    head_origin_m: tuple[float, float, float]
    noise_deg: float = Field(ge=0, le=10)
    seed: int
    start: Literal["recorded", "forward"] = "recorded"

    def config(self) -> RolloutConfig:
        return RolloutConfig(
            eye_offsets=self.eye_offsets_m,
            head_origin=self.head_origin_m,
            noise_deg=self.noise_deg,
            seed=self.seed,
            start=self.start,
        )


class ScreeningProtocol(_Model):
    name: str = Field(min_length=1, pattern=r"^[a-z0-9]+(?:[-_][a-z0-9]+)*$")
    title: str = Field(min_length=1)
    version: int = Field(ge=1)
    layer: Literal["sim"]
    controllers: list[str] = Field(min_length=1)  # variant names with checkpoints
    # Held-out participants: "from_cards" = the test split recorded in the controllers' model cards.
    held_out: Literal["from_cards"] | list[str] = "from_cards"
    rollout: Rollout
    thresholds: Thresholds  # for every task
    task_thresholds: dict[str, Thresholds] = Field(default_factory=dict)  # per-task overrides

    @field_validator("controllers")
    @classmethod
    def _known_variants(cls, controllers: list[str]) -> list[str]:
        for name in controllers:
            parse_variant(name)
        if len(set(controllers)) != len(controllers):
            raise ValueError(f"controllers must be distinct, got {controllers}")
        return controllers

    @field_validator("task_thresholds")
    @classmethod
    def _known_tasks(cls, overrides: dict[str, Thresholds]) -> dict[str, Thresholds]:
        unknown = sorted(set(overrides) - set(TASKS))
        if unknown:
            raise ValueError(f"unknown tasks {unknown}; expected some of {list(TASKS)}")
        return overrides

    def thresholds_for(self, task: str) -> Thresholds:
        return self.task_thresholds.get(task, self.thresholds)

    def digest(self) -> str:
        """SHA-256 of the validated protocol's canonical JSON (meaning, not formatting)."""
        canonical = json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canonical.encode()).hexdigest()


def load_screening_protocol(path: Path) -> ScreeningProtocol:
    """Read and validate a screening protocol file.

    Raises:
        ProtocolError: naming the file and the line (YAML errors) or the field path.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ProtocolError(str(path), [f"cannot read protocol: {exc}"]) from exc
    data = read_yaml(text, str(path))
    if not isinstance(data, dict):
        raise ProtocolError(str(path), ["expected a mapping of protocol fields"])
    try:
        return ScreeningProtocol.model_validate(data)
    except ValidationError as exc:
        raise ProtocolError(str(path), validation_problems(exc)) from exc
