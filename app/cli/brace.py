"""`neckstudy brace ...`: the neck brace's learned forward kinematics."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from app.brace.fk_net import TrainConfig, score, train_fk
from app.brace.kinematics import load_geometry

app = typer.Typer(no_args_is_help=True, help="The neck brace: its learned forward-kinematics network.")
_D = TrainConfig()  # the shipped checkpoint's settings


@app.command("train-fk")
def train_fk_command(
    out: Annotated[Path, typer.Option(help="folder for fk_net.pt and its model card fk_net.json")],
    epochs: Annotated[int, typer.Option(min=1, help="passes over the training grid")] = _D.epochs,
    step_deg: Annotated[
        float, typer.Option(min=0.01, help="training grid resolution, degrees")
    ] = _D.step_deg,
    test_step_deg: Annotated[float, typer.Option(min=0.01, help="test grid resolution, degrees")] = 0.1,
    batch: Annotated[int, typer.Option(min=1, help="poses per optimizer step")] = _D.batch,
    lr: Annotated[float, typer.Option(help="initial Adam learning rate")] = _D.lr,
    lr_final: Annotated[
        float, typer.Option(help="learning rate at the last step (exponential)")
    ] = _D.lr_final,
    seed: Annotated[int, typer.Option(help="seed of the weights and the shuffling")] = _D.seed,
    threads: Annotated[
        int, typer.Option(min=1, help="torch threads (fixed for reproducibility)")
    ] = _D.threads,
    geometry: Annotated[Path | None, typer.Option(help="brace geometry YAML (default: shipped)")] = None,
    quiet: Annotated[bool, typer.Option(help="no progress bars")] = False,
) -> None:
    """Train the FK network on the brace's inverse kinematics, score it against the exact solve, save it."""
    try:
        g = load_geometry(geometry)
    except (OSError, ValueError) as exc:
        raise typer.BadParameter(str(exc), param_hint="--geometry") from None
    config = TrainConfig(
        step_deg=step_deg, epochs=epochs, batch=batch, lr=lr, lr_final=lr_final, seed=seed, threads=threads
    )
    net = train_fk(config, g, progress=not quiet)
    net.card["accuracy"] = score(net, g, config.workspace, step=test_step_deg, progress=not quiet)
    path = out / "fk_net.pt"
    net.save(path)
    acc = net.card["accuracy"]
    typer.echo(
        f"fk_net: {net.card['data']['poses']} poses, {net.card['training']['steps']} steps in "
        f"{net.card['training']['seconds']:.0f} s; test grid ({acc['points']} poses): "
        f"RMS {acc['rms_deg']:.4f}°, max {acc['max_deg']:.4f}°"
    )
    typer.echo(f"wrote {path} and {path.with_suffix('.json')}", err=True)
