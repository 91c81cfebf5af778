"""Study protocols: the YAML files in `study_protocols/`, validated, hashed and snapshotted per study.

A protocol fixes everything a study must keep constant across participants (controller pool, tasks
and their timing, the comparison scheme, scoring, blinding and the randomization seed), so a study
stores the validated protocol as a JSON snapshot together with `protocol_hash`. Units in the YAML
are seconds (and degrees, if a field ever needs an angle); names are snake_case.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Hashable
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

# Task names per layer; the VR names match app.gaze.trial.TASKS (checked by a test).
VR_TASKS: tuple[str, ...] = ("linear_pursuit", "arc_pursuit", "rapid_search", "rapid_search_avoidance")
EXO_TASKS: tuple[str, ...] = ("symbol_wall",)
LAYER_TASKS: dict[str, tuple[str, ...]] = {"vr": VR_TASKS, "exo": EXO_TASKS}

Slug = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[a-z0-9]+(?:[-_][a-z0-9]+)*$")]
# Controller registry names ("quadrant", "mlp_16_16", "lstm-45hz"): no whitespace, nothing fancy.
ControllerName = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")]
Label = Annotated[str, Field(min_length=1, max_length=8, pattern=r"^\S(?:.*\S)?$")]


class ProtocolError(ValueError):
    """A protocol file that cannot be used; the message names the file and the field path or line."""

    def __init__(self, source: str, problems: list[str], line: int | None = None) -> None:
        self.source = source
        self.problems = problems
        self.line = line  # 1-based, for YAML syntax errors
        super().__init__(f"{source}: " + f"\n{source}: ".join(problems))


class _Model(BaseModel):
    # Unknown keys are typos in a protocol, never extensions; frozen so a loaded snapshot can't drift.
    model_config = ConfigDict(extra="forbid", frozen=True)


class Task(_Model):
    """One task of the protocol: a familiarization phase, then the knockout's timed trials."""

    name: Slug
    familiarization_s: float = Field(ge=0, allow_inf_nan=False)  # 0 = no familiarization
    trial_s: float = Field(gt=0, allow_inf_nan=False)
    trials_per_controller_presentation: int = Field(default=1, ge=1)
    control_during_familiarization: bool = False


class Comparison(_Model):
    """How controllers are compared within a task."""

    scheme: Literal["knockout"]
    allow_no_preference: bool
    tie_policy: Literal["random_advance"]


class Scoring(_Model):
    """Where scores come from and how a participant's per-controller scores are normalized."""

    source: Literal["task_engine", "entered"]
    normalization: Literal["l2", "max", "sum", "none"]
    # True: a controller's score is the mean of its trials; False: its latest trial's score.
    average_repeats: bool


class Blinding(_Model):
    """The two labels a participant sees instead of controller names."""

    labels: tuple[Label, Label] = ("A", "B")
    experimenter_blinded: bool = False

    @field_validator("labels")
    @classmethod
    def _distinct_labels(cls, labels: tuple[str, str]) -> tuple[str, str]:
        if labels[0] == labels[1]:
            raise ValueError(f"labels must differ, got {list(labels)}")
        return labels


class Randomization(_Model):
    """The study seed; per-participant and per-task seeds are derived from it (knockout.derive_seed)."""

    seed: int


class Protocol(_Model):
    """A whole study protocol for one layer (vr or exo)."""

    name: Slug
    title: str = Field(min_length=1)
    version: int = Field(ge=1)
    layer: Literal["vr", "exo"]
    controllers: list[ControllerName] = Field(min_length=2)
    tasks: list[Task] = Field(min_length=1)
    comparison: Comparison
    scoring: Scoring
    blinding: Blinding = Blinding()
    randomization: Randomization

    @field_validator("controllers")
    @classmethod
    def _distinct_controllers(cls, controllers: list[str]) -> list[str]:
        repeated = _repeated(controllers)
        if repeated:
            raise ValueError(f"controllers must be distinct; repeated: {repeated}")
        return controllers

    @model_validator(mode="after")
    def _consistent(self) -> Protocol:
        # Errors raised here carry their own field path: a model validator has no location.
        allowed = LAYER_TASKS[self.layer]
        for i, task in enumerate(self.tasks):
            if task.name not in allowed:
                expected = ", ".join(allowed)
                raise ValueError(
                    f"tasks.{i}.name: {task.name!r} is not a {self.layer} task; expected one of {expected}"
                )
        repeated = _repeated([task.name for task in self.tasks])
        if repeated:
            raise ValueError(f"tasks: task names must be distinct; repeated: {repeated}")
        # A label equal to a controller name would unblind the participant.
        names = {c.casefold() for c in self.controllers}
        for i, label in enumerate(self.blinding.labels):
            if label.casefold() in names:
                raise ValueError(f"blinding.labels.{i}: label {label!r} names a controller")
        return self

    def task(self, name: str) -> Task:
        """The task called `name` (KeyError if the protocol has none)."""
        for task in self.tasks:
            if task.name == name:
                return task
        raise KeyError(name)


def _repeated(items: list[str]) -> list[str]:
    seen: set[str] = set()
    repeated: list[str] = []
    for item in items:
        if item in seen and item not in repeated:
            repeated.append(item)
        seen.add(item)
    return repeated


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys (PyYAML silently keeps the last one)."""


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> Any:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if isinstance(key, Hashable) and key in seen:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping",
                node.start_mark,
                f"found duplicate key {key!r}",
                key_node.start_mark,
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(text: str, source: str) -> Any:
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass: no arbitrary objects
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or "invalid YAML"
        if mark is None:
            raise ProtocolError(source, [f"YAML: {problem}"]) from exc
        line = mark.line + 1
        message = f"line {line}, column {mark.column + 1}: {problem}"
        if exc.context and exc.context_mark is not None and exc.context_mark is not mark:
            # Where the unclosed construct began is often the real mistake.
            start = exc.context_mark
            message += f" ({exc.context}, started at line {start.line + 1}, column {start.column + 1})"
        raise ProtocolError(source, [message], line) from exc
    except yaml.YAMLError as exc:
        raise ProtocolError(source, [f"YAML: {exc}"]) from exc


def validation_problems(exc: ValidationError) -> list[str]:
    problems = []
    for error in exc.errors(include_url=False):
        message = error["msg"].removeprefix("Value error, ")
        path = ".".join(str(part) for part in error["loc"])
        problems.append(f"{path}: {message}" if path else message)
    return problems


def parse_protocol(text: str, source: str = "<string>") -> Protocol:
    """Validate protocol YAML text.

    Args:
        text: the YAML document.
        source: a name for error messages, usually the file name.

    Returns:
        The validated protocol.

    Raises:
        ProtocolError: on YAML syntax errors (with the line) or invalid fields (with the field path).
    """
    data = read_yaml(text, source)
    if not isinstance(data, dict):
        raise ProtocolError(source, [f"expected a mapping of protocol fields, got {type(data).__name__}"])
    try:
        return Protocol.model_validate(data)
    except ValidationError as exc:
        raise ProtocolError(source, validation_problems(exc)) from exc


def load_protocol(path: str | Path) -> Protocol:
    """Read and validate one protocol file (errors name the path as given)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ProtocolError(str(path), [f"cannot read protocol: {exc}"]) from exc
    return parse_protocol(text, source=str(path))


def protocol_hash(protocol: Protocol) -> str:
    """SHA-256 hex of the protocol's canonical JSON.

    The hash covers the validated model (defaults filled in, numbers typed), not the YAML text, so
    comments, whitespace, key order and `30` vs `30.0` do not change it; any change of meaning does.
    """
    canonical = json.dumps(
        protocol.model_dump(mode="json"), sort_keys=True, separators=(",", ":"), ensure_ascii=False
    )
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def bundled_protocols(directory: str | Path) -> list[Protocol]:
    """All study protocols (`*.yaml`, `*.yml`) in a directory, sorted by file name.

    Files whose top-level `layer` is a string other than vr/exo (e.g. a `sim` screening protocol,
    which has its own schema) are skipped; every other file must be a valid protocol.

    Raises:
        ProtocolError: if a file is invalid or two files share a protocol name.
    """
    directory = Path(directory)
    paths = sorted(p for p in directory.iterdir() if p.suffix in (".yaml", ".yml") and p.is_file())
    protocols: list[Protocol] = []
    seen: dict[str, Path] = {}
    for path in paths:
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ProtocolError(str(path), [f"cannot read protocol: {exc}"]) from exc
        data = read_yaml(text, str(path))
        layer = data.get("layer") if isinstance(data, dict) else None
        if isinstance(layer, str) and layer not in LAYER_TASKS:
            continue
        protocol = parse_protocol(text, source=str(path))
        if protocol.name in seen:
            raise ProtocolError(
                str(path), [f"name: {protocol.name!r} is already used by {seen[protocol.name]}"]
            )
        seen[protocol.name] = path
        protocols.append(protocol)
    return protocols
