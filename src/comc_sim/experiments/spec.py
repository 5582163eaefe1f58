"""An experiment's spec: a grid of scenarios x axes x behaviours x controllers x seeds, from TOML.

A spec lists built-in scenario names or TOML paths, and may vary any scenario key along
``[axes]`` (``"comc.shockwave_gap" = ["strict", "paper", "off"]``; the grid is the product of the
axes) or fix keys for every run with ``[set]``. Each value is validated as a scenario file's key
would be, before a batch folder exists; a run's key and its ``config.json`` record the values.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from comc_sim.config import SEED_MAX, ConfigError, from_mapping, path_or_builtin, read_toml
from comc_sim.controllers.names import PAPER_COMC
from comc_sim.corridor.scenario import Override, check_override_key, value_text
from comc_sim.planner.inputs import builtin_scenario_dir

SPEC_KEYS = ("scenarios", "controllers", "seeds", "duration_s", "keep_raw", "behaviours", "axes", "set")
"""Keys a batch spec may hold."""


def builtin_experiment_dir() -> Path:
    """The ``experiments`` folder shipped with the package (or the repository's copy in a checkout)."""
    packaged = Path(str(resources.files("comc_sim") / "data" / "experiments"))
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[3] / "experiments"


def builtin_experiments() -> list[str]:
    """Names of the shipped experiment specs (``paper``, ``quick``, ...)."""
    return sorted(p.stem for p in builtin_experiment_dir().glob("*.toml"))


def resolve_spec(name_or_path: str | Path) -> Path:
    """A spec's TOML path, or a built-in experiment name such as ``paper``."""
    found = path_or_builtin(name_or_path, builtin_experiment_dir())
    if found is not None:
        return found
    raise ConfigError(
        f"{name_or_path}: no such file and no built-in experiment of that name; "
        f"built-in: {', '.join(builtin_experiments())}"
    )


def axis_label(axes: Sequence[Sequence[Any]]) -> str:
    """``cav_share=0.2`` for the axes' values of one run (each key's last part); "" without axes."""
    return "-".join(f"{str(key).rpartition('.')[2]}={value_text(value)}" for key, value in axes)


@dataclass(frozen=True)
class RunTask:
    """One SUMO run of a batch."""

    scenario: str
    controller: str
    seed: int
    duration_s: float = 0.0
    keep_raw: bool = False
    behaviour: str = ""
    """Driver-behaviour profile; "" keeps the scenario's own."""
    axes: tuple[Override, ...] = ()
    """This run's value of each axis of the spec (also in :attr:`overrides`)."""
    overrides: tuple[Override, ...] = ()
    """Scenario keys set for this run: the spec's ``[set]``, then its axes' values."""

    @property
    def label(self) -> str:
        """The scenario's name in the batch: its file's stem, then its axes' values."""
        return "-".join(part for part in (Path(self.scenario).stem, axis_label(self.axes)) if part)

    @property
    def key(self) -> str:
        """Run folder name: ``LABEL-CONTROLLER-sSEED`` or ``LABEL-BEHAVIOUR-CONTROLLER-sSEED``."""
        if self.behaviour:
            return f"{self.label}-{Path(self.behaviour).stem}-{self.controller}-s{self.seed}"
        return f"{self.label}-{self.controller}-s{self.seed}"


@dataclass(frozen=True)
class BatchSpec:
    """A grid of runs, as written in a batch TOML file."""

    scenarios: tuple[str, ...]
    """Scenario names (built-in) or TOML paths (relative to the spec file)."""
    controllers: tuple[str, ...] = ("base", PAPER_COMC)
    seeds: tuple[int, ...] = (1,)
    duration_s: float = field(default=0.0, metadata={"range": (0.0, 86400.0), "unit": "s"})
    """Horizon of every run; 0 keeps each scenario's own."""
    keep_raw: bool = False
    """Keep SUMO's raw FCD and passage files in the run folders."""
    behaviours: tuple[str, ...] = ()
    """Driver-behaviour profiles (names or TOML paths); empty: each scenario's own, run keys unchanged."""
    axes: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    """Scenario keys varied over the grid, each with its values (``[axes]``)."""
    overrides: tuple[Override, ...] = ()
    """Scenario keys set for every run (``[set]`` and ``--set``)."""

    def tasks(self) -> list[RunTask]:
        """Every run of the grid, in a stable order."""
        keys = [key for key, _ in self.axes]
        combos = [
            tuple(zip(keys, values, strict=True)) for values in itertools.product(*(v for _, v in self.axes))
        ]
        return [
            RunTask(
                scenario,
                controller,
                seed,
                self.duration_s,
                self.keep_raw,
                behaviour,
                combo,
                (*self.overrides, *combo),
            )
            for scenario in self.scenarios
            for combo in combos
            for behaviour in (self.behaviours or ("",))
            for controller in self.controllers
            for seed in self.seeds
        ]

    def with_overrides(self, overrides: Sequence[Override], where: str = "--set") -> BatchSpec:
        """The same grid with ``overrides`` set for every run (after the spec's own), checked on load."""
        spec = replace(self, overrides=(*self.overrides, *overrides))
        check_keys(spec, where)
        check_scenarios(spec, where)
        return spec


def load_spec(path_or_name: Path | str) -> BatchSpec:
    """Read a batch TOML (a path or a built-in experiment name); every scenario and value is checked."""
    path = resolve_spec(path_or_name)
    data = read_toml(path)
    where = str(path)
    unknown = sorted(set(data) - set(SPEC_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed keys are {', '.join(SPEC_KEYS)}")
    seeds = data.get("seeds", 1)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ConfigError(f"{where}: seeds = {seeds}: give a count >= 1 or a list of seeds")
        data["seeds"] = list(range(1, seeds + 1))
    elif not (isinstance(seeds, list) and seeds and all(isinstance(s, int) and s >= 0 for s in seeds)):
        raise ConfigError(f"{where}: seeds must be a count >= 1 or a non-empty list of whole numbers >= 0")
    if max(data["seeds"]) > SEED_MAX:
        raise ConfigError(f"{where}: seeds: {max(data['seeds'])} is above SUMO's largest seed {SEED_MAX}")
    if len(set(data["seeds"])) != len(data["seeds"]):
        raise ConfigError(f"{where}: seeds repeat a seed: {data['seeds']}")
    for key in ("scenarios", "controllers", "behaviours"):
        value = data.get(key)
        if key in data and not (isinstance(value, list) and value and all(isinstance(v, str) for v in value)):
            raise ConfigError(f"{where}: {key} must be a non-empty list of names")
    if "scenarios" not in data:
        raise ConfigError(f"{where}: scenarios: missing (a list of scenario names or TOML paths)")
    data["scenarios"] = [_scenario_ref(s, path.parent) for s in data["scenarios"]]
    data["behaviours"] = [_behaviour_ref(b, path.parent, where) for b in data.get("behaviours", [])]
    axes = _axes(data.pop("axes", {}), where)
    fixed = fixed_keys(data.pop("set", {}), where)
    spec = replace(from_mapping(BatchSpec, data, where), axes=axes, overrides=fixed)
    check_keys(spec, f"{where} [set]")
    from comc_sim.controllers import CONTROLLERS

    for name in spec.controllers:
        if name not in CONTROLLERS:
            raise ConfigError(f"{where}: controllers: {name!r} unknown; registered: {', '.join(CONTROLLERS)}")
    check_scenarios(spec, where)
    return spec


def check_keys(spec: BatchSpec, where: str) -> None:
    """A key set for every run may be neither an axis (the axis would win) nor the spec's horizon."""
    axes = {key for key, _ in spec.axes}
    for key, _ in spec.overrides:
        if key in axes:
            raise ConfigError(f"{where}: {key!r} is an axis of the spec; set it there, not for every run")
        if key == "run.duration_s" and spec.duration_s > 0:
            raise ConfigError(
                f"{where}: {key!r}: the spec's duration_s = {spec.duration_s:g} sets every run's horizon"
            )


def _axes(table: object, where: str) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    """``[axes]``: each scenario key with a non-empty list of distinct values."""
    if not isinstance(table, dict):
        raise ConfigError(f'{where}: axes: expected a table of "section.key" = [values]')
    axes = []
    for key, values in table.items():
        check_override_key(key, f"{where} [axes]")
        if not (isinstance(values, list) and values):
            raise ConfigError(f"{where} [axes] {key!r}: expected a non-empty list of values, got {values!r}")
        if not all(isinstance(v, str | int | float) for v in values):
            raise ConfigError(f"{where} [axes] {key!r}: values must be numbers, strings or true/false")
        labels = [value_text(v) for v in values]
        if len(set(labels)) != len(labels):
            raise ConfigError(f"{where} [axes] {key!r}: values repeat: {values}")
        axes.append((key, tuple(values)))
    return tuple(axes)


def fixed_keys(table: object, where: str) -> tuple[Override, ...]:
    """``[set]``: scenario keys set for every run."""
    if not isinstance(table, dict):
        raise ConfigError(f'{where}: set: expected a table of "section.key" = value')
    for key in table:
        check_override_key(key, f"{where} [set]")
    return tuple(table.items())


def check_scenarios(spec: BatchSpec, where: str) -> None:
    """Load each scenario of ``spec`` with each axis value before a batch folder exists; check the horizon."""
    from comc_sim.corridor.scenario import load_scenario

    seen = set()
    for task in spec.tasks():
        variant = json.dumps([task.scenario, task.overrides])  # values may be TOML arrays (lists)
        if variant in seen:
            continue
        seen.add(variant)
        try:
            scenario = load_scenario(task.scenario, overrides=task.overrides)
        except ConfigError as err:
            raise ConfigError(f"{where}: scenarios: {Path(task.scenario).name!r}: {err}") from err
        if "alinea" in spec.controllers:  # the meter's storage is checked where ALINEA runs, so here too
            scenario.alinea.check_storage(scenario.network.ramp_m, scenario.source)
        step_s = scenario.run.step_length_s
        if 0 < spec.duration_s < step_s:
            raise ConfigError(
                f"{where}: duration_s = {spec.duration_s:g} is shorter than one simulation step of "
                f"{scenario.name} ([run] step_length_s = {step_s:g} s); allowed 0 (the scenario's own) "
                f"or [{step_s:g}, 86400] s"
            )


def _scenario_ref(name: str, base: Path) -> str:
    """A built-in scenario name stays a name; a path is made absolute relative to the spec file."""
    if (builtin_scenario_dir() / f"{name}.toml").exists() and not name.endswith(".toml"):
        return name
    return str((base / name).resolve())


def _behaviour_ref(name: str, base: Path, where: str) -> str:
    """A built-in profile name stays a name; a path is made absolute; both must load."""
    from comc_sim.corridor.behaviour import load_behaviour

    ref = str((base / name).resolve()) if name.endswith(".toml") else name
    try:
        load_behaviour(ref)
    except ConfigError as err:
        raise ConfigError(f"{where}: behaviours: {err}") from err
    return ref


def builtin_spec(name: str) -> Path:
    """Path of an experiment spec shipped in ``experiments`` (``paper``, ``quick``, ...)."""
    return builtin_experiment_dir() / f"{name}.toml"
