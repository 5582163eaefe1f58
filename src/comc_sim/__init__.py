"""comc-sim: Coordinative Merging Control (CoMC) of CAVs at freeway on-ramps, on Eclipse SUMO.

The front door for Python users, four functions that do what the ``comc`` command does:

- :func:`make_plan`: the planner's optimal plan (n, v_C, d) for a mainline and a ramp flow.
- :func:`run_scenario`: one SUMO run of a scenario under a controller, written to a run folder.
- :func:`run_batch`: a batch spec (scenarios x controllers x seeds) on worker processes, resumable.
- :func:`load_run`: a run folder's summary, configuration and tables, as pandas DataFrames.

``import comc_sim`` loads none of the package, pandas or SUMO: each function imports its domain
when called. For example::

    import comc_sim

    plan = comc_sim.make_plan(1800, 500)  # Table IV's 2C demand: n = 15
    print(plan.n, plan.v_c_mps * 3.6, plan.d_m)
    run_dir = comc_sim.run_scenario("2C", "comc-oracle", duration_s=900, out_dir="runs/2c-oracle")
    run = comc_sim.load_run(run_dir)
    print(run.summary["ramp_delay_s"], len(run.vehicles), run.controller_tables["cycles"].shape)
    result = comc_sim.run_batch("quick", "runs/quick", jobs=2)
    print(result.done, result.failed)
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # for the annotations only: nothing is imported when the package is
    import pandas as pd

    from comc_sim.experiments.batch import BatchResult
    from comc_sim.planner.plan import Plan

__version__ = "0.1.0"

__all__ = ["RunTables", "__version__", "load_run", "make_plan", "run_batch", "run_scenario"]

CORE_TABLES = ("vehicles", "trajectories", "cross_sections")
"""The Parquet tables every finished run folder holds (``NAME.parquet``), whatever its controller."""


def make_plan(
    main_vph: float | None = None,
    ramp_vph: float | None = None,
    scenario: str | Path | None = None,
    variant: str | None = None,
) -> Plan:
    """The planner's optimal CoMC plan (a ``comc_sim.planner.plan.Plan``) for a demand, as ``comc plan``.

    Without ``scenario`` the planner uses Table III of the paper on the built-in corridor's 700 m
    ramp (constraint f, the ramp's storage, as runs plan) and both flows (veh/h) are needed.
    With a scenario (a built-in name such as ``"2C"`` or a TOML path) it uses that file's ``[planner]``
    and ``[vehicle]`` tables, its ``[comc] variant`` and, for a flow not given, its nominal demand:
    the plan the ``comc-oracle`` controller executes. ``variant`` is "tabulated" (the reading that
    reproduces Table IV) or "printed" (eqs. 23-24). A demand CoMC cannot serve gives a plan with
    ``feasible`` False and its ``reason``; a flow out of range raises ``ConfigError``.

    Examples
    --------
    >>> import comc_sim
    >>> plan = comc_sim.make_plan(1800, 500)
    >>> plan.feasible, plan.n, round(plan.v_c_mps * 3.6)
    (True, 15, 83)
    >>> comc_sim.make_plan(scenario="2C").n
    15

    """
    import dataclasses

    from comc_sim.config import ConfigError
    from comc_sim.corridor.network import CorridorGeometry
    from comc_sim.planner.inputs import load_paper
    from comc_sim.planner.model import plan_for
    from comc_sim.planner.plan import VARIANTS

    params = dataclasses.replace(load_paper().params, ramp_m=CorridorGeometry().ramp_m)
    name = variant or "tabulated"
    if scenario is not None:
        from comc_sim.corridor.scenario import load_scenario

        sc = load_scenario(scenario)
        params = sc.planner_params()
        name = variant or sc.comc.variant
        main_vph = sc.demand.main_vph if main_vph is None else main_vph
        ramp_vph = sc.demand.ramp_vph if ramp_vph is None else ramp_vph
    chosen = next((known for known in VARIANTS if known == name), None)
    if chosen is None:
        raise ConfigError(f"make_plan: variant {name!r} unknown; allowed: {', '.join(VARIANTS)}")
    if main_vph is None or ramp_vph is None:
        raise ConfigError("make_plan: give main_vph and ramp_vph (veh/h), or a scenario to take them from")
    return plan_for(params, float(main_vph), float(ramp_vph), chosen)


def run_scenario(
    scenario: str | Path,
    controller: str = "base",
    seed: int = 1,
    duration_s: float | None = None,
    out_dir: str | Path | None = None,
    behaviour: str | None = None,
    progress: bool = False,
    cav_share: float | None = None,
) -> Path:
    """Run one simulation, as ``comc run``, and return its run folder (tables, ``summary.json``).

    ``scenario`` is a built-in name (such as ``"1A"`` .. ``"2C"``) or a TOML path; ``controller`` a registered
    name (``comc_sim.controllers.CONTROLLERS``); ``duration_s``, ``behaviour`` (a driver profile name or
    path) and ``cav_share`` (0-1) replace the scenario's own when given. The folder defaults to
    ``runs/NAME-CONTROLLER-sSEED`` under the working directory. Bad inputs raise ``ConfigError``.

    Examples
    --------
    Fifteen minutes of 2C under the paper's controller, then its mean ramp delay::

        run_dir = comc_sim.run_scenario("2C", "comc-oracle", duration_s=900, out_dir="runs/2c")
        print(comc_sim.load_run(run_dir).summary["ramp_delay_s"])

    """
    from comc_sim.config import SEED_MAX, ConfigError, check_range
    from comc_sim.controllers import CONTROLLERS
    from comc_sim.corridor.run_spec import RunSpec
    from comc_sim.corridor.scenario import load_scenario

    if controller not in CONTROLLERS:
        raise ConfigError(f"controller {controller!r}: unknown; registered: {', '.join(sorted(CONTROLLERS))}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        raise ConfigError(f"seed {seed!r}: allowed whole numbers in [0, {SEED_MAX}]")
    sc = load_scenario(scenario, behaviour)
    if duration_s is not None:
        duration_field = next(f for f in fields(RunSpec) if f.name == "duration_s")
        check_range(duration_s, duration_field, "duration_s")
        if duration_s < sc.run.step_length_s:
            raise ConfigError(
                f"duration_s {duration_s:g}: shorter than one simulation step "
                f"([run] step_length_s = {sc.run.step_length_s:g} s in {sc.source})"
            )
        sc = sc.with_duration(duration_s)
    if cav_share is not None:
        if not 0.0 <= cav_share <= 1.0:  # NaN fails too
            raise ConfigError(f"cav_share {cav_share}: allowed [0, 1]")
        sc = sc.with_cav_share(cav_share)
    out = Path(out_dir) if out_dir is not None else Path("runs") / f"{sc.name}-{controller}-s{seed}"
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out_dir {out}: is an existing file, not a folder")
    ctl = CONTROLLERS[controller](sc, seed)  # a controller may check its own settings (ConfigError)
    from comc_sim.sim.runner import simulate

    simulate(sc, ctl, seed, out, progress)
    return out


def run_batch(
    spec: str | Path, out_dir: str | Path, jobs: int | None = None, progress: bool = True
) -> BatchResult:
    r"""Run a batch spec, as ``comc batch``, into ``out_dir``; return its ``BatchResult`` (done, failed).

    ``spec`` is a batch TOML path or a built-in experiment name (``"quick"``, ``"paper"``). Runs
    already complete in ``out_dir`` are skipped, so calling it again resumes an interrupted batch;
    ``jobs`` worker processes run at a time (default: the number of cores).

    Examples
    --------
    One 300 s run of 1A, base case, seed 1::

        Path("tiny.toml").write_text('scenarios = ["1A"]\ncontrollers = ["base"]\nduration_s = 300.0')
        result = comc_sim.run_batch("tiny.toml", "runs/tiny", jobs=1)
        assert result.ok and result.done == ["1A-base-s1"]

    """
    from comc_sim.config import ConfigError
    from comc_sim.experiments.batch import run_batch as run_spec
    from comc_sim.experiments.spec import load_spec

    if jobs is not None and jobs < 1:
        raise ConfigError(f"jobs {jobs}: must be at least 1")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out_dir {out}: is an existing file, not a folder")
    return run_spec(load_spec(spec), out, jobs=jobs, progress=progress)


@dataclass(frozen=True, eq=False)
class RunTables:
    """A finished run folder read back: ``summary.json``, ``config.json`` and the run's tables."""

    run_dir: Path
    summary: dict[str, Any]
    """``summary.json``: the headline metrics, the controller's figures, the SUMO version, wall time."""
    config: dict[str, Any]
    """``config.json``: the fully resolved scenario, the seed, the SUMO version and the controller."""
    vehicles: pd.DataFrame
    """One row per demanded vehicle: stream, insertion, travel time and delay, completed or not."""
    trajectories: pd.DataFrame
    """Samples every ``trajectory_period_s``: time_s, veh, stream, x_m (relative to MP), speed_mps, edge."""
    cross_sections: pd.DataFrame
    """Mean speed per mainline cross-section loop and interval."""
    collisions: pd.DataFrame
    """Distinct (collider, victim) pairs in contact."""
    controller_tables: dict[str, pd.DataFrame]
    """The controller's own tables by name (CoMC's ``cycles`` and ``ramp_delays``, ALINEA's ``meter``)."""

    def __repr__(self) -> str:
        s = self.summary
        tables = {name: getattr(self, name) for name in (*CORE_TABLES, "collisions")}
        tables.update(self.controller_tables)
        sizes = ", ".join(f"{name} {len(table)}" for name, table in tables.items())
        head = f"{s.get('scenario', '?')} {s.get('controller', '?')} seed {s.get('seed', '?')}"
        return f"RunTables({str(self.run_dir)!r}: {head}; rows: {sizes})"


def load_run(run_dir: str | Path) -> RunTables:
    """A finished run folder's summary, configuration and tables (for notebooks and scripts).

    A folder without ``summary.json`` (a run still going, or not a run) or with a missing or corrupt
    file raises ``ConfigError`` naming the file. SUMO's raw outputs (``sumo_*.parquet``) are left out.

    Examples
    --------
    The completed vehicles and the mean delay per stream of a run::

        run = comc_sim.load_run("runs/2C-comc-oracle-s1")
        done = run.vehicles[run.vehicles["completed"]]
        assert len(done) == run.summary["vehicles_completed"]
        print(done.groupby("stream")["delay_s"].mean())

    """
    import pandas as pd

    from comc_sim.config import ConfigError
    from comc_sim.sim.run_files import read_json_object, read_summary, read_table

    folder = Path(run_dir)
    if not (folder / "summary.json").is_file():
        raise ConfigError(f"{folder}: not a finished run folder (no summary.json)")
    summary = read_summary(folder / "summary.json")
    config = read_json_object(folder / "config.json")
    core = {name: read_table(folder / f"{name}.parquet") for name in CORE_TABLES}
    collisions_csv = folder / "collisions.csv"
    if not collisions_csv.is_file():
        raise ConfigError(f"{collisions_csv}: file not found")
    own = sorted(
        p for p in folder.glob("*.parquet") if p.stem not in CORE_TABLES and not p.stem.startswith("sumo_")
    )
    return RunTables(
        run_dir=folder,
        summary=summary,
        config=config,
        vehicles=core["vehicles"],
        trajectories=core["trajectories"],
        cross_sections=core["cross_sections"],
        collisions=pd.read_csv(collisions_csv),
        controller_tables={p.stem: read_table(p) for p in own},
    )
