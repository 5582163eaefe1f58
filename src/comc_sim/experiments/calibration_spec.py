"""The calibration spec of ``comc calibrate``: the parameters to fit, the objectives, the sampler, the budget.

Loaded from TOML (``experiments/calibration.toml``) with errors that name the file, key and range;
:mod:`comc_sim.experiments.calibrate` runs the study.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from comc_sim.config import ConfigError, from_mapping, read_toml
from comc_sim.corridor.behaviour import FREE_W99_KEYS, load_behaviour


@dataclass(frozen=True)
class ParameterSpec:
    """One profile key to fit: ``lane_change.KEY`` or ``w99.KEY``, its bounds and why."""

    key: str
    low: float
    high: float
    reason: str
    step: float = field(default=0.01, metadata={"range": (0.0, 100.0), "open": "lo"})
    """Grid of the search (optuna ``step``): keeps profile files short and run keys stable."""

    @property
    def table(self) -> str:
        """``lane_change`` or ``w99``."""
        return self.key.split(".", 1)[0]

    @property
    def name(self) -> str:
        """The key inside its table."""
        return self.key.split(".", 1)[1]


SAMPLERS = ("tpe", "nsga2")
"""optuna's multi-objective samplers ``comc calibrate`` can use."""

CHOICES = ("minmax",)
"""How the profile is chosen from the front: ``minmax`` takes the feasible Pareto trial whose worse
objective is smallest (both streams matched as well as each other allows)."""


@dataclass(frozen=True)
class ObjectiveSpec:
    """The two objectives (ramp, mainline), the safety constraint and the choice on the front."""

    delay_offset_s: float = field(default=5.0, metadata={"range": (0.0, 100.0), "open": "lo", "unit": "s"})
    """c: keeps the log ratio of small delays (1A mainline ~1 s) from dominating."""
    throughput_weight: float = field(default=0.25, metadata={"range": (0.0, 100.0)})
    """Weight of the 2C throughput term in the mainline objective."""
    throughput_scale_vph: float = field(
        default=100.0, metadata={"range": (0.0, 10000.0), "open": "lo", "unit": "veh/h"}
    )
    max_collisions_per_run: float = field(default=0.5, metadata={"range": (0.0, 100.0)})
    """Constraint: collisions per run; a trial above it is infeasible (never chosen)."""
    max_teleports_per_run: float = field(default=0.05, metadata={"range": (0.0, 100.0)})
    """Constraint: teleports per run (a merger stuck at the lane end is removed, its wait unmeasured)."""
    max_emergency_brakes_per_run: float = field(default=10.0, metadata={"range": (0.0, 10000.0)})
    """Constraint: emergency brakes per run."""
    choice: str = "minmax"


@dataclass(frozen=True)
class CalibrationSpec:
    """A calibration, as written in its TOML file."""

    name: str
    description: str
    scenarios: tuple[str, ...]
    validation_scenarios: tuple[str, ...]
    seeds: tuple[int, ...]
    validation_seeds: tuple[int, ...]
    duration_s: float
    trials: int
    parameters: tuple[ParameterSpec, ...]
    objectives: ObjectiveSpec
    sampler: str = "tpe"
    startup_trials: int = 10
    """TPE: random trials before the model (optuna ``n_startup_trials``); enqueued starts count."""
    population: int = 16
    """NSGA-II: the population size (optuna ``population_size``)."""
    sampler_seed: int = 0
    starts: tuple[dict[str, float], ...] = ()
    """First trials' values (e.g. the probes of SUMO-NOTES), by parameter key; missing keys are sampled."""
    base_behaviour: str = "sumo-default"
    """Profile whose values the fitted keys replace (every other key stays as in it)."""
    seed_study: str = ""
    """A batch spec (name or path) of base runs over many seeds: the noise of the objectives against the
    number of seeds a trial runs, drawn in the convergence figure."""


def load_calibration_spec(path: Path) -> CalibrationSpec:
    """Read and validate a calibration spec; errors name the file, key and allowed values."""
    from comc_sim.corridor.drivers import LaneChangeSpec, W99Spec
    from comc_sim.corridor.scenario import load_scenario

    data = read_toml(path)
    where = str(path)
    allowed = {
        "name", "description", "scenarios", "validation_scenarios", "seeds", "validation_seeds",
        "duration_s", "trials", "sampler", "startup_trials", "population", "sampler_seed", "starts",
        "objectives", "parameter", "base_behaviour", "seed_study",
    }  # fmt: skip
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}")
    for key in ("name", "scenarios", "seeds", "duration_s", "trials", "parameter"):
        if key not in data:
            raise ConfigError(f"{where}: {key}: missing (required)")
    if "controllers" in data or "controller" in data:
        raise ConfigError(f"{where}: the controller is always base (CoMC is never calibrated)")
    params = []
    for i, raw in enumerate(data["parameter"]):
        p = from_mapping(ParameterSpec, raw, f"{where} [[parameter]] #{i + 1}")
        if p.table not in ("lane_change", "w99") or "." not in p.key:
            raise ConfigError(
                f"{where} [[parameter]] #{i + 1}: key {p.key!r}; allowed lane_change.KEY, w99.KEY"
            )
        if p.table == "w99" and p.name not in FREE_W99_KEYS:
            raise ConfigError(
                f"{where} [[parameter]] #{i + 1}: key {p.key!r} is fixed by Table III; "
                f"allowed w99 keys: {', '.join(FREE_W99_KEYS)}"
            )
        if not p.low < p.high:
            raise ConfigError(f"{where} [[parameter]] {p.key}: low = {p.low} must be below high = {p.high}")
        spec_cls: Any = LaneChangeSpec if p.table == "lane_change" else W99Spec
        for bound in (p.low, p.high):  # both bounds must be values the scenario format accepts
            from_mapping(spec_cls, {p.name: bound}, f"{where} [[parameter]] {p.key} bound")
        params.append(p)
    if len({p.key for p in params}) != len(params):
        raise ConfigError(f"{where}: [[parameter]] repeats a key")
    data["parameters"] = params
    del data["parameter"]
    data["objectives"] = from_mapping(ObjectiveSpec, data.get("objectives", {}), f"{where} [objectives]")
    if data["objectives"].choice not in CHOICES:
        raise ConfigError(
            f"{where} [objectives]: choice = {data['objectives'].choice!r}; allowed: {', '.join(CHOICES)}"
        )
    starts = data.get("starts", [])
    if not (isinstance(starts, list) and all(isinstance(s, dict) for s in starts)):
        raise ConfigError(f"{where}: starts: expected an array of tables (parameter key = value)")
    data["starts"] = tuple(starts)
    data.setdefault("description", "")
    data.setdefault("validation_scenarios", [])
    data.setdefault("validation_seeds", [])
    for key in ("scenarios", "validation_scenarios", "seeds", "validation_seeds"):
        if not isinstance(data[key], list):
            raise ConfigError(f"{where}: {key}: expected a list")
        data[key] = tuple(data[key])
    spec = CalibrationSpec(**data)
    if not (isinstance(spec.trials, int) and spec.trials >= 1):
        raise ConfigError(f"{where}: trials = {spec.trials!r}; allowed a whole number >= 1")
    if not spec.duration_s > 0:
        raise ConfigError(f"{where}: duration_s = {spec.duration_s!r}; allowed (0, 86400] s")
    overlap = sorted(set(spec.seeds) & set(spec.validation_seeds))
    if overlap:
        raise ConfigError(f"{where}: validation_seeds repeat calibration seeds {overlap}")
    both = sorted(set(spec.scenarios) & set(spec.validation_scenarios))
    if both:
        raise ConfigError(f"{where}: validation_scenarios repeat calibration scenarios {both}")
    for name in (*spec.scenarios, *spec.validation_scenarios):
        load_scenario(name)
    load_behaviour(spec.base_behaviour)
    for i, start in enumerate(spec.starts):
        unknown_start = sorted(set(start) - {p.key for p in params})
        if unknown_start:
            raise ConfigError(f"{where}: starts #{i + 1}: {unknown_start[0]!r} is not a [[parameter]] key")
        for p in params:
            if p.key in start and not p.low <= start[p.key] <= p.high:
                raise ConfigError(
                    f"{where}: starts #{i + 1}: {p.key} = {start[p.key]!r}; allowed [{p.low:g}, {p.high:g}]"
                )
    if spec.sampler not in SAMPLERS:
        raise ConfigError(f"{where}: sampler = {spec.sampler!r}; allowed: {', '.join(SAMPLERS)}")
    for key, value in (("startup_trials", spec.startup_trials), ("population", spec.population)):
        if not (isinstance(value, int) and value >= 2):
            raise ConfigError(f"{where}: {key} = {value!r}; allowed a whole number >= 2")
    if spec.seed_study:
        from comc_sim.experiments.spec import load_spec

        study = load_spec(spec.seed_study)
        if study.controllers != ("base",):
            raise ConfigError(f'{where}: seed_study {spec.seed_study!r}: controllers must be ["base"]')
    return spec
