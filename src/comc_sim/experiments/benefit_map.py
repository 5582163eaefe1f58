"""``comc map``: where CoMC pays. Base against CoMC over a demand grid, per driver-behaviour profile.

The spec (e.g. ``experiments/benefit-map.toml``) gives the mainline and ramp flow ranges, the seeds,
the horizon and the profiles. Every grid cell becomes a scenario file ``OUT/scenarios/mQ-rR.toml``
that extends the built-in ``defaults.toml`` with that demand; one batch
(:mod:`comc_sim.experiments.batch`) runs cells x profiles x {base, comc} x seeds, so the map resumes
like a batch. Both controllers of a cell share the seeds (same arrivals). In a cell where the
planner finds no feasible plan the CoMC controller runs as the base case (it falls back by itself)
and the cell is marked.

- change in overall delay = CoMC - base (s and %), means over seeds;
- breakdown (of the base): the mean mainline speed over the measured section, section length /
  mean mainline section travel time, is below the paper's critical speed v_crit (75 km/h, Table III);
- feasibility boundary: the planner's maximum ramp flow per mainline flow (Fig. 6); a cell is
  marked infeasible when the planner finds no plan, or when its plan does not fit the corridor
  (waiting position S beyond the 700 m ramp, or d plus F's braking beyond the 2000 m upstream:
  the CoMC controller refuses to start), and CoMC is then the base case.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from comc_sim.config import ConfigError, from_mapping, read_toml
from comc_sim.controllers.names import PAPER_COMC
from comc_sim.corridor.scenario import Override, RunScenario
from comc_sim.experiments.batch import run_batch
from comc_sim.experiments.map_table import (
    BACKLOG_SHARE,
    aggregate_map,
    cell_marks,
    map_markdown,
    storage_mark,
)
from comc_sim.experiments.spec import BatchSpec, fixed_keys
from comc_sim.planner.inputs import PlannerParams, builtin_scenario_dir
from comc_sim.planner.plan import Plan

MAP_CSV = "map.csv"
"""The aggregated grid (one row per profile and cell)."""

MAP_FIGURE = "map.png"
"""The heatmaps, one panel per profile."""

COURTESY_KEY = "comc.courtesy"
"""The scenario key of CoMC's courtesy lane changes (:attr:`MapSpec.courtesy`)."""

GRID_KEYS = {
    "demand.main_vph": "main_vph", "demand.ramp_vph": "ramp_vph", COURTESY_KEY: "courtesy",
    "run.duration_s": "duration_s",
}  # fmt: skip
"""Scenario keys a map sets itself, each with its spec key: not for its ``[set]``."""


@dataclass(frozen=True)
class MapSpec:
    """A benefit map, as written in its TOML file."""

    main_vph: tuple[float, ...]
    """[first, last, step] of the mainline flow (veh/h)."""
    ramp_vph: tuple[float, ...]
    """[first, last, step] of the ramp flow (veh/h)."""
    seeds: tuple[int, ...] = (1,)
    duration_s: float = field(default=3600.0, metadata={"range": (0.0, 86400.0), "open": "lo", "unit": "s"})
    behaviours: tuple[str, ...] = ("sumo-default",)
    base_scenario: str = "defaults.toml"
    """Scenario file (built-in name or path) every cell extends; its [demand] is replaced."""
    courtesy: tuple[bool, ...] = (True,)
    """``[comc] courtesy`` values CoMC runs with in every cell, each a map of its own against the
    same base runs (on more than one mainline lane only: on one there is no lane to move to)."""
    overrides: tuple[Override, ...] = ()
    """Scenario keys set in every cell, as a batch's ``[set]`` (the plan each cell gets sees them)."""

    def validate(self) -> None:
        """Ranges are [first, last, step] with step > 0 and last >= first."""
        for name in ("main_vph", "ramp_vph"):
            values = getattr(self, name)
            if len(values) != 3 or values[2] <= 0 or values[1] < values[0] or values[0] <= 0:
                raise ConfigError(
                    f"{name} = {list(values)}; allowed [first, last, step] veh/h, 0 < first <= last, step > 0"
                )

    @property
    def mains(self) -> list[float]:
        """Mainline flows of the grid."""
        return _grid(self.main_vph)

    @property
    def ramps(self) -> list[float]:
        """Ramp flows of the grid."""
        return _grid(self.ramp_vph)


def _grid(first_last_step: tuple[float, ...]) -> list[float]:
    first, last, step = first_last_step
    count = math.floor((last - first) / step + 1e-9) + 1
    return [first + i * step for i in range(count)]


def load_map_spec(path: Path) -> MapSpec:
    """Read and validate a map spec (profiles must load; the base scenario too)."""
    from comc_sim.corridor.behaviour import load_behaviour

    data = read_toml(path)
    where = str(path)
    base = data.get("base_scenario", "defaults.toml")
    if isinstance(base, str) and base.endswith(".toml") and not (builtin_scenario_dir() / base).exists():
        data["base_scenario"] = str((path.parent / base).resolve())
    fixed = fixed_keys(data.pop("set", {}), where)
    for key, _ in fixed:
        if key in GRID_KEYS:
            raise ConfigError(f"{where} [set]: {key!r} is the map's own ({GRID_KEYS[key]}); set it there")
    spec = dataclasses.replace(from_mapping(MapSpec, data, where), overrides=fixed)
    for name in spec.behaviours:
        try:
            load_behaviour(name)
        except ConfigError as err:
            raise ConfigError(f"{where}: behaviours: {err}") from err
    try:  # the keys set in every cell, checked on the base scenario before any cell is written
        lanes = _base_lanes(spec)
    except ConfigError as err:
        raise ConfigError(f"{where} [set]: {err}" if fixed else str(err)) from err
    if not spec.seeds or len(set(spec.seeds)) != len(spec.seeds):
        raise ConfigError(f"{where}: seeds = {list(spec.seeds)}; allowed a non-empty list without repeats")
    if not spec.courtesy or len(set(spec.courtesy)) != len(spec.courtesy):
        raise ConfigError(
            f"{where}: courtesy = {list(spec.courtesy)}; allowed [true], [false] or [true, false]"
        )
    if spec.courtesy != (True,) and lanes == 1:
        raise ConfigError(
            f"{where}: courtesy = {[str(c).lower() for c in spec.courtesy]} with the one-lane base scenario "
            f"{spec.base_scenario!r}: courtesy changes need more than one mainline lane; "
            "allowed courtesy = [true]"
        )
    return spec


def _base_lanes(spec: MapSpec) -> int:
    """Mainline lanes of the map's base scenario."""
    from comc_sim.corridor.scenario import load_scenario

    demand = [("demand.main_vph", spec.mains[0]), ("demand.ramp_vph", spec.ramps[0])]  # as a cell's
    return load_scenario(base_path(spec), overrides=(*demand, *spec.overrides)).network.main_lanes


def base_path(spec: MapSpec) -> Path:
    """The scenario file every cell extends (a built-in name or an absolute path)."""
    base = Path(spec.base_scenario)
    return base if base.is_absolute() else builtin_scenario_dir() / base


def cell_name(main_vph: float, ramp_vph: float) -> str:
    """Scenario name of a grid cell, e.g. ``m1800-r500``."""
    return f"m{main_vph:.0f}-r{ramp_vph:.0f}"


def write_cell_scenarios(spec: MapSpec, out: Path) -> list[Path]:
    """One scenario file per cell in ``OUT/scenarios`` (extending the base scenario)."""
    folder = out / "scenarios"
    folder.mkdir(parents=True, exist_ok=True)
    parent = base_path(spec)
    paths = []
    for main in spec.mains:
        for ramp in spec.ramps:
            name = cell_name(main, ramp)
            text = (
                f"# Benefit-map cell: mainline {main:g} veh/h, ramp {ramp:g} veh/h (written by comc map).\n"
                f'extends = "{parent.resolve()}"\nname = "{name}"\n\n'
                f"[demand]\nmain_vph = {main:.1f}\nramp_vph = {ramp:.1f}\n"
            )
            path = folder / f"{name}.toml"
            if not path.exists() or path.read_text() != text:
                path.write_text(text)
            paths.append(path)
    return paths


def split_cells(
    cells: list[Path], courtesy: tuple[bool, ...] = (True,), overrides: tuple[Override, ...] = ()
) -> tuple[list[Path], list[Path]]:
    """Cells with a feasible CoMC plan, and cells without one (where CoMC runs as the base case).

    ``overrides`` are the map's ``[set]`` keys, which the runs get too.

    On more than one lane a cell is feasible when the merge lane's plan is, for any of the
    ``courtesy`` values the map runs (a variant without a plan then runs as the base case).
    """
    from comc_sim.corridor.scenario import load_scenario

    feasible: list[Path] = []
    infeasible: list[Path] = []
    for cell in cells:
        sc = load_scenario(cell, overrides=overrides)
        ok = any(_cell_plan(sc, allowed).feasible for allowed in courtesy)
        (feasible if ok else infeasible).append(cell)
    return feasible, infeasible


def _cell_plan(sc: RunScenario, courtesy: bool) -> Plan:
    """The plan CoMC runs in a cell: one lane's, or on more lanes the merge lane's (with ``courtesy``)."""
    from comc_sim.controllers import lane_plan
    from comc_sim.planner.model import plan_for

    if sc.network.main_lanes > 1:
        return lane_plan(sc, courtesy).merge
    d = sc.demand
    return plan_for(sc.planner_params(), d.main_vph, d.ramp_vph, sc.comc.variant)  # type: ignore[arg-type]


def map_batches(spec: MapSpec, cells: list[Path]) -> list[BatchSpec]:
    """The map's runs: feasible cells x profiles x {base, comc} x seeds; infeasible cells base only.

    With more than one ``courtesy`` value, CoMC runs along that axis (``courtesy=true``,
    ``courtesy=false`` in its runs' names) against one set of base runs. Where the plan is infeasible
    the CoMC controller does nothing, so its run is the base run of the same seed (SUMO is
    deterministic and chunked stepping equals one-shot stepping); one such CoMC run is made anyway,
    as a check (:func:`fallback_check`).
    """
    feasible, infeasible = split_cells(cells, spec.courtesy, spec.overrides)
    batches = []
    if feasible and len(spec.courtesy) == 1:
        batches.append(
            BatchSpec(tuple(str(p) for p in feasible), ("base", PAPER_COMC), spec.seeds, spec.duration_s,
                      behaviours=spec.behaviours, overrides=(*spec.overrides, *_courtesy_set(spec)))
        )  # fmt: skip
    elif feasible:
        batches.append(
            BatchSpec(tuple(str(p) for p in feasible), ("base",), spec.seeds, spec.duration_s,
                      behaviours=spec.behaviours, overrides=spec.overrides)
        )  # fmt: skip
        batches.append(
            BatchSpec(tuple(str(p) for p in feasible), (PAPER_COMC,), spec.seeds, spec.duration_s,
                      behaviours=spec.behaviours, axes=((COURTESY_KEY, spec.courtesy),),
                      overrides=spec.overrides)
        )  # fmt: skip
    if infeasible:
        batches.append(
            BatchSpec(tuple(str(p) for p in infeasible), ("base",), spec.seeds, spec.duration_s,
                      behaviours=spec.behaviours, overrides=spec.overrides)
        )  # fmt: skip
        batches.append(
            BatchSpec((str(infeasible[0]),), (PAPER_COMC,), spec.seeds[:1], spec.duration_s,
                      behaviours=spec.behaviours[:1], overrides=spec.overrides)
        )  # fmt: skip
    return batches


def _courtesy_set(spec: MapSpec) -> tuple[Override, ...]:
    """``[comc] courtesy = false`` for a map that runs CoMC without courtesy changes only."""
    return ((COURTESY_KEY, False),) if spec.courtesy == (False,) else ()


def variant_runs(runs: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The map's runs per CoMC variant, each with every base run: ``("", runs)`` for a map of one.

    A variant is the label of its runs' axes (``courtesy=false``); the check run of an infeasible
    cell has none and belongs to no variant.
    """
    axes = runs["axes"] if "axes" in runs else pd.Series("", index=runs.index)
    is_comc = runs["controller"] == PAPER_COMC
    labels = sorted(set(axes[is_comc]) - {""})
    if not labels:
        return [("", runs)]
    return [(label, runs[~is_comc | (axes == label)]) for label in labels]


def with_fallback_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """Add a CoMC row (= the base run, ``comc_active`` False) for every base run of an infeasible cell.

    A cell is infeasible when its CoMC check run says so or it has base runs only; a real CoMC run
    of a cell and seed is never replaced.
    """
    key = ["behaviour", "main_vph", "ramp_vph", "seed"]
    comc = runs[runs["controller"] == PAPER_COMC]
    have = set(map(tuple, comc[key].itertuples(index=False)))
    cells_with_comc = set(map(tuple, comc[key[:3]].itertuples(index=False)))
    inactive = comc[~comc["comc_active"].astype(bool)]
    inactive_cells = set(map(tuple, inactive[["main_vph", "ramp_vph"]].itertuples(index=False)))
    base = runs[runs["controller"] == "base"]
    rows = []
    for _, r in base.iterrows():
        cell = (r["behaviour"], r["main_vph"], r["ramp_vph"])
        if tuple(r[key]) in have:
            continue
        if cell in cells_with_comc and (r["main_vph"], r["ramp_vph"]) not in inactive_cells:
            continue
        rows.append(
            {**r.to_dict(), "controller": PAPER_COMC, "comc_active": False, "run": f"{r['run']} (as base)"}
        )
    return pd.concat([runs, pd.DataFrame(rows)], ignore_index=True) if rows else runs


def fallback_check(runs: pd.DataFrame) -> str:
    """The CoMC check run of an infeasible cell against the base run of the same seed."""
    comc = runs[(runs["controller"] == PAPER_COMC) & ~runs["comc_active"].astype(bool)]
    if comc.empty:
        return "no infeasible cell"
    r = comc.iloc[0]
    base = runs[
        (runs["controller"] == "base")
        & (runs["behaviour"] == r["behaviour"])
        & (runs["main_vph"] == r["main_vph"])
        & (runs["ramp_vph"] == r["ramp_vph"])
        & (runs["seed"] == r["seed"])
    ]
    if base.empty:
        return "no base run to compare the check run with"
    b = base.iloc[0]
    same = all(r[c] == b[c] for c in ("overall_delay_s", "throughput_vph", "vehicles_completed"))
    return (
        f"check: CoMC in infeasible cell {r['scenario']} ({r['behaviour']}, seed {r['seed']}): overall delay "
        f"{r['overall_delay_s']:.6f} s against base {b['overall_delay_s']:.6f} s "
        f"({'identical' if same else 'DIFFERENT'})"
    )


def _storage_marks(spec: MapSpec, cells: list[Path], label: str) -> dict[tuple[float, float], str]:
    """Each cell's :func:`.map_table.storage_mark` for the CoMC variant ``label`` (its courtesy value)."""
    from comc_sim.corridor.scenario import load_scenario

    courtesy = label.endswith("=true") if label else spec.courtesy[0]  # labels are "courtesy=true", ...
    marks = {}
    for cell in cells:
        sc = load_scenario(cell, overrides=spec.overrides)
        marks[(sc.demand.main_vph, sc.demand.ramp_vph)] = _cell_storage(sc, courtesy)
    return marks


def _cell_storage(sc: RunScenario, courtesy: bool) -> str:
    """The cell's :func:`.map_table.storage_mark`; on more lanes with the multi-lane plan's reason."""
    if sc.network.main_lanes == 1:
        return storage_mark(_cell_plan(sc, courtesy))
    from comc_sim.controllers import lane_plan

    plan = lane_plan(sc, courtesy)
    return storage_mark(plan.merge, plan.reason)


def feasibility_curve(
    mains: list[float], params: PlannerParams
) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    """The planner's maximum ramp flow (Fig. 6, with f where ``params`` has a ramp) spanning ``mains``."""
    from comc_sim.planner.curves import max_ramp_flow

    x = np.linspace(min(mains) - 100.0, max(mains) + 100.0, 49)
    y = np.array([max_ramp_flow(params, float(q)) for q in x])
    return x, y


def run_map(spec: MapSpec, out: Path, jobs: int = 2, progress: bool = True, run: bool = True) -> list[Path]:
    """Run (or resume) the map's batch, then write ``map.csv``, ``map.md`` and the figure.

    ``run=False`` only aggregates the runs already complete (cells with both controllers' runs).
    """
    from comc_sim.corridor.scenario import load_scenario
    from comc_sim.experiments.report import load_runs
    from comc_sim.plots.benefit_map import plot_benefit_map

    cells = write_cell_scenarios(spec, out)
    unfit: list[str] = []
    for batch in map_batches(spec, cells) if run else []:
        result = run_batch(batch, out, jobs=jobs, progress=progress)
        # A plan the corridor cannot hold (S beyond the ramp, d beyond the upstream) stops the CoMC
        # controller at its start with a ConfigError: that cell, too, runs CoMC as the base case.
        unfit += [k for k, e in result.failed.items() if "-comc-" in k and e.startswith("ConfigError")]
        other = sorted(set(result.failed) - set(unfit))
        if other:
            raise RuntimeError(f"{len(other)} map runs failed: {other[:5]}")
    if not run:  # the CoMC runs that could not start, from their failure records
        for record in sorted((out / "failed").glob("*-comc-*.json")):
            if json.loads(record.read_text())["error"].startswith("ConfigError"):
                unfit.append(record.stem)
    runs = load_runs(out)
    # a run along the courtesy axis is named after its cell and its axis value (m3600-r500-courtesy=true)
    names = zip(runs["scenario"], runs["axes"], strict=True)
    stems = [name.removesuffix(f"-{axes}") if axes else name for name, axes in names]
    cell = pd.Series(stems, index=runs.index)
    runs = runs[cell.isin([c.stem for c in cells]) & runs["behaviour"].isin(spec.behaviours)]
    check = fallback_check(runs)
    first = load_scenario(cells[0], overrides=spec.overrides)
    planner = first.planner
    parts = []
    for label, part in variant_runs(runs):
        table = aggregate_map(with_fallback_runs(part), planner.v_o_kmh, planner.v_crit_kmh)
        table.insert(1, "variant", label)
        marks = _storage_marks(spec, cells, label)
        table["storage"] = [marks[(m, r)] for m, r in zip(table["main_vph"], table["ramp_vph"], strict=True)]
        table["marks"] = [cell_marks(r) for _, r in table.iterrows()]
        table.insert(2, "panel", [f"{b}, {label}" if label else b for b in table["behaviour"]])
        parts.append(table)
    table = pd.concat(parts, ignore_index=True)
    table.to_csv(out / MAP_CSV, index=False)
    # the planner's largest ramp flow (Fig. 6) is the one-lane model's; on more lanes it is not drawn
    params = first.planner_params()
    curve = feasibility_curve(spec.mains, params) if first.network.main_lanes == 1 else None
    label = "max ramp flow (Fig. 6" + (", with f)" if params.ramp_m is not None else ")")
    figure = plot_benefit_map(table, curve, out / MAP_FIGURE, planner.v_crit_kmh, BACKLOG_SHARE, label)
    note = (
        f"{len(unfit)} CoMC runs could not start because the plan does not fit the corridor "
        f"(marked as infeasible): {', '.join(sorted(unfit))}"
        if unfit
        else "every feasible plan fits the corridor"
    )
    text = map_markdown(table, spec.seeds, spec.duration_s)
    (out / "map.md").write_text(text + "\n" + check + "\n\n" + note + "\n")
    return [out / MAP_CSV, out / "map.md", figure]
