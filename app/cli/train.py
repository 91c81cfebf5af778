"""`neckstudy train`: train one controller variant on recordings (+ synthetic participants)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from app.config import get_settings
from app.controllers.dataset import load_training_data, split_participants
from app.controllers.registry import FAMILIES, make_config, parse_variant, variant_name
from app.controllers.training import TrainConfig, run
from app.gaze.raw import RecordingError

FAMILY_HZ = {"quadrant": 90.0, "vector": 90.0, "mlp": 90.0, "lstm": 45.0}  # the paper's rates


def _variant(family: str, variant: str) -> str:
    """--family lstm --variant h16 (or the full name lstm-h16, or "" for []) -> "lstm-h16"."""
    if family not in FAMILIES:
        raise typer.BadParameter(
            f"unknown family {family!r}; choose from {sorted(FAMILIES)}", param_hint="--family"
        )
    name = variant if variant.startswith(family) else (f"{family}-{variant}" if variant else family)
    try:
        parsed_family, hidden = parse_variant(name)
    except ValueError as exc:
        raise typer.BadParameter(str(exc), param_hint="--variant") from None
    if parsed_family != family:
        raise typer.BadParameter(f"{variant!r} is not a {family} variant", param_hint="--variant")
    return variant_name(family, hidden)


def train(
    family: Annotated[str, typer.Option(help="quadrant | vector | mlp | lstm")],
    out: Annotated[Path, typer.Option(help="folder for the checkpoint, model card and loss curve")],
    variant: Annotated[
        str, typer.Option(help='hidden sizes, e.g. "h16_16" (mlp) or "h128" (lstm); "" = []')
    ] = "",
    hz: Annotated[float | None, typer.Option(help="controller rate: 90, or 45 (downsample 2)")] = None,
    seed: Annotated[int, typer.Option(help="seed of the weights, shuffling and (by default) the split")] = 0,
    split_seed: Annotated[
        int | None, typer.Option(help="seed of the participant split (default: --seed)")
    ] = None,
    val: Annotated[
        list[str] | None, typer.Option(help="participant pinned to validation (repeatable)")
    ] = None,
    test: Annotated[list[str] | None, typer.Option(help="participant pinned to test (repeatable)")] = None,
    recordings: Annotated[Path | None, typer.Option(help="recordings folder (default: settings)")] = None,
    no_recordings: Annotated[bool, typer.Option(help="train on synthetic participants only")] = False,
    synthetic: Annotated[int, typer.Option(help="synthetic participants to add")] = 0,
    synthetic_seed: Annotated[int, typer.Option(help="seed of the synthetic participants")] = 0,
    synthetic_duration: Annotated[float, typer.Option(help="seconds per synthetic trial")] = 90.0,
    synthetic_split: Annotated[
        bool, typer.Option(help="split synthetic participants too (default: they only train)")
    ] = False,
    epochs: Annotated[int, typer.Option(min=1, help="maximum epochs")] = 100,
    patience: Annotated[int, typer.Option(min=1, help="early-stopping patience (epochs)")] = 5,
    lr: Annotated[float, typer.Option(help="Adam learning rate")] = 1e-3,
    batch: Annotated[int, typer.Option(min=1, help="trials advanced together in lockstep")] = 32,
    bptt: Annotated[int, typer.Option(min=1, help="steps per optimizer step (1 = the paper's loop)")] = 64,
    threads: Annotated[int, typer.Option(min=1, help="torch threads (fixed for reproducibility)")] = 1,
    quiet: Annotated[bool, typer.Option(help="no progress bars")] = False,
) -> None:
    """Train (or, for the quadrant, evaluate) one controller variant and write checkpoint + model card."""
    name = _variant(family, variant)
    rate = FAMILY_HZ[family] if hz is None else hz
    root = None if no_recordings else (recordings or get_settings().RECORDINGS_DIR)
    try:
        config = make_config(name, hz=rate)
        data = load_training_data(root, synthetic, synthetic_seed, synthetic_duration)
        split = split_participants(
            [t.participant for t in data.trials],
            seed if split_seed is None else split_seed,
            groups=data.groups,
            val=val or (),
            test=test or (),
            train_only=() if synthetic_split else ("synthetic",),
        )
        typer.echo(f"[train] {name} at {rate:g} Hz; split {split.as_dict()}", err=True)
        card = run(
            name,
            config,
            data,
            split,
            out,
            TrainConfig(
                lr=lr,
                batch=batch,
                bptt=bptt,
                max_epochs=epochs,
                patience=patience,
                seed=seed,
                threads=threads,
            ),
            progress=not quiet,
        )
    except (ValueError, FileNotFoundError, RecordingError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    test_mse = card.metrics.get("test", {}).get("mean")
    typer.echo(
        f"wrote {out / (name + '.pt')}; test MSE {test_mse if test_mse is None else f'{test_mse:.3g}'}"
    )
