"""``comc run``, ``comc network build`` and the run plots."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from comc_sim.cli.app import app, fail, network_app
from comc_sim.config import ConfigError


@app.command("run")
def run_cmd(
    scenario: Annotated[str, typer.Argument(help="Scenario TOML path or built-in name (1A..2C).")],
    controller: Annotated[str, typer.Option(help="Controller name (see controllers registry).")] = "base",
    seed: Annotated[int, typer.Option(help="Random seed (demand and SUMO).")] = 1,
    duration: Annotated[float | None, typer.Option(help="Horizon in s (default: the scenario's).")] = None,
    out: Annotated[
        Path | None, typer.Option(help="Run directory (default runs/NAME-CONTROLLER-sSEED).")
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    behaviour: Annotated[
        str | None,
        typer.Option(help="Driver-behaviour profile: built-in name or TOML path (default: the scenario's)."),
    ] = None,
) -> None:
    """Run one simulation and write its configuration, tables and summary.json."""
    from comc_sim.controllers import CONTROLLERS
    from comc_sim.run_scenario import load_scenario

    try:
        sc = load_scenario(scenario, behaviour)
    except ConfigError as err:
        raise fail(str(err)) from None
    if duration is not None:
        if duration <= 0:
            raise fail(f"--duration {duration:g}: must be positive (s)")
        sc = sc.with_duration(duration)
    if seed < 0:
        raise fail(f"--seed {seed}: must be a whole number >= 0")
    if controller not in CONTROLLERS:
        raise fail(f"--controller {controller!r}: unknown; registered: {', '.join(sorted(CONTROLLERS))}")
    out_dir = out or Path("runs") / f"{sc.name}-{controller}-s{seed}"
    from comc_sim.metrics import HEADLINE_METRICS, SAFETY_METRICS
    from comc_sim.sim import simulate

    result = simulate(sc, CONTROLLERS[controller](sc, seed), seed, out_dir, progress=progress)
    keys = (*HEADLINE_METRICS, *SAFETY_METRICS, "wall_s")
    print(json.dumps({k: result.get(k) for k in keys}))
    print(f"wrote {out_dir}")


@network_app.command("build")
def network_build_cmd(
    scenario: Annotated[
        str | None, typer.Argument(help="Scenario whose [network] to build (default: defaults.toml).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="Output folder (default: the committed networks/).")
    ] = None,
) -> None:
    """Regenerate the corridor's plain XML and net.xml with netconvert."""
    from comc_sim.network import CorridorGeometry, build_network, default_network_dir
    from comc_sim.run_scenario import load_scenario

    geometry = CorridorGeometry()
    if scenario is not None:
        try:
            geometry = load_scenario(scenario).network
        except ConfigError as err:
            raise fail(str(err)) from None
    net = build_network(geometry, out or default_network_dir())
    print(f"wrote {net}")
