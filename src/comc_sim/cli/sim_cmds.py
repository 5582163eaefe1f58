"""``comc run``, ``comc network build`` and the run plots."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from comc_sim.cli.app import app, fail, network_app
from comc_sim.cli.checks import check_display, check_duration, check_out_dir, check_seed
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
    gui: Annotated[
        bool, typer.Option("--gui", help="Watch the same run, controller included, in sumo-gui (TraCI).")
    ] = False,
    verbose: Annotated[
        bool, typer.Option("--verbose", help="Show SUMO's own warnings live (also in the run's sumo.log).")
    ] = False,
    behaviour: Annotated[
        str | None,
        typer.Option(help="Driver-behaviour profile: built-in name or TOML path (default: the scenario's)."),
    ] = None,
    cav_share: Annotated[
        float | None, typer.Option(help="Share of CAVs, 0-1 (default: the scenario's [demand] cav_share).")
    ] = None,
    assignments: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Set a scenario key: section.key=value (repeatable), e.g. comc.shockwave_gap=off."
        ),
    ] = None,
) -> None:
    """Run one simulation and write its configuration, tables and summary.json."""
    from comc_sim.controllers import CONTROLLERS
    from comc_sim.corridor.scenario import load_scenario, parse_override

    try:
        overrides = [parse_override(text) for text in assignments or []]
        sc = load_scenario(scenario, behaviour, overrides)
    except ConfigError as err:
        raise fail(str(err)) from None
    if duration is not None:
        check_duration(duration, sc)
        sc = sc.with_duration(duration)
    check_seed(seed)
    if cav_share is not None:
        if not 0.0 <= cav_share <= 1.0:  # NaN fails too
            raise fail(f"--cav-share {cav_share}: allowed [0, 1]")
        sc = sc.with_cav_share(cav_share)
    if controller not in CONTROLLERS:
        raise fail(f"--controller {controller!r}: unknown; registered: {', '.join(sorted(CONTROLLERS))}")
    out_dir = out or Path("runs") / f"{sc.name}-{controller}-s{seed}"
    check_out_dir(out_dir)
    if gui:
        check_display()
    from comc_sim.sim.runner import Backend, simulate

    backend = Backend.GUI if gui else None  # None: libsumo, or the plain binary for the base case
    try:
        ctl = CONTROLLERS[controller](sc, seed)  # a controller may check its own settings
    except ConfigError as err:
        raise fail(str(err)) from None
    result = simulate(sc, ctl, seed, out_dir, progress, backend=backend, verbose=verbose)
    from comc_sim.sim.metrics import HEADLINE_METRICS, SAFETY_METRICS  # loaded by the run (sumo_files)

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
    from comc_sim.corridor.network import CorridorGeometry, build_network, default_network_dir
    from comc_sim.corridor.scenario import load_scenario

    geometry = CorridorGeometry()
    if scenario is not None:
        try:
            geometry = load_scenario(scenario).network
        except ConfigError as err:
            raise fail(str(err)) from None
    net_dir = out or default_network_dir()
    check_out_dir(net_dir)
    net = build_network(geometry, net_dir)
    print(f"wrote {net}")
