"""Planner inputs (Table III of the paper) and demand pairs (Table IV), loaded from TOML.

All values are stored in SI units (m, s, m/s, veh/s); TOML files use the units in the key names
(``_kmh``, ``_vph``, ``_m``, ``_s``, ``_mps2``) and are converted here, at the edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from comc_sim.config import ConfigError, check_fields, from_mapping, read_toml

KMH_PER_MPS = 3.6
"""km/h in one m/s."""

SECONDS_PER_HOUR = 3600.0
"""s in one hour."""


def kmh_to_mps(value_kmh: float) -> float:
    """km/h -> m/s."""
    return value_kmh / KMH_PER_MPS


def mps_to_kmh(value_mps: float) -> float:
    """m/s -> km/h."""
    return value_mps * KMH_PER_MPS


@dataclass(frozen=True)
class VehicleSpec:
    """The Wiedemann 99 parameters that shape the fundamental diagram of eq. (26)."""

    cc0_m: float = field(default=1.5, metadata={"range": (0.0, 10.0), "unit": "m"})
    """CC0, standstill distance (SUMO: minGap)."""
    cc1_s: float = field(default=0.9, metadata={"range": (0.0, 5.0), "open": "lo", "unit": "s"})
    """CC1, speed-dependent time gap."""
    length_m: float = field(default=4.37, metadata={"range": (1.0, 30.0), "unit": "m"})
    """L, vehicle length."""


@dataclass(frozen=True)
class PlannerSpec:
    """Table III inputs as written in TOML (km/h), plus the objective weights and search limits."""

    v_o_kmh: float = field(default=120.0, metadata={"range": (0.0, 200.0), "open": "lo", "unit": "km/h"})
    v_r_kmh: float = field(default=60.0, metadata={"range": (0.0, 200.0), "open": "lo", "unit": "km/h"})
    d_prime_m: float = field(default=457.2, metadata={"range": (0.0, 5000.0), "open": "lo", "unit": "m"})
    v_crit_kmh: float = field(default=75.0, metadata={"range": (0.0, 200.0), "open": "lo", "unit": "km/h"})
    b_mps2: float = field(default=2.75, metadata={"range": (0.0, 10.0), "open": "lo", "unit": "m/s^2"})
    a_max_mps2: float = field(default=2.75, metadata={"range": (0.0, 10.0), "open": "lo", "unit": "m/s^2"})
    w_m: float = field(default=1.0, metadata={"range": (0.0, 100.0)})
    """Weight of mainline delay in the objective (1)."""
    w_r: float = field(default=1.0, metadata={"range": (0.0, 100.0)})
    """Weight of ramp delay in the objective (1)."""
    max_platoon_size: int = field(default=60, metadata={"range": (1, 500), "unit": "veh"})
    """Largest n the solvers consider."""
    ramp_storage: bool = False
    """Plan runs with constraint f, the ramp's storage, on the scenario's ``[network] ramp_m``
    (docs/planner.md); off, the paper's model. ``comc plan`` has its own ``--ramp-m``."""

    def validate(self) -> None:
        """Cross-field checks: the critical speed must lie below the original speed."""
        if self.v_crit_kmh >= self.v_o_kmh:
            raise ConfigError(
                f"v_crit_kmh = {self.v_crit_kmh} must be below v_o_kmh = {self.v_o_kmh} "
                "(constraint c needs room for v_crit <= v_C < v_O)"
            )
        if self.w_m == 0 and self.w_r == 0:
            raise ConfigError("w_m and w_r are both 0: the objective (1) would be empty")


@dataclass(frozen=True)
class PlannerParams:
    """Planner inputs in SI units: Table III plus the W99 fundamental-diagram parameters."""

    v_o: float
    """Speed in original state O (m/s)."""
    v_r: float
    """Ramp arrival speed (m/s)."""
    d_prime: float
    """Distance MP -> EM (m)."""
    v_crit: float
    """Critical mainline speed, lower bound of v_C (m/s)."""
    b: float
    """Ramp braking rate (m/s^2)."""
    a_max: float
    """Maximum ramp acceleration (m/s^2)."""
    cc0: float
    """W99 standstill distance (m)."""
    cc1: float
    """W99 time gap (s)."""
    length: float
    """Vehicle length (m)."""
    w_m: float = 1.0
    """Mainline weight in (1)."""
    w_r: float = 1.0
    """Ramp weight in (1)."""
    max_platoon_size: int = 60
    """Largest n searched."""
    ramp_m: float | None = field(default=None, metadata={"range": (0.0, 10000.0), "open": "lo", "unit": "m"})
    """The ramp's length from its entry to MP, where the platoon's queue stands (m): constraint f,
    the ramp's storage (:meth:`comc_sim.planner.model.Model.d_storage_bound`). None: no such
    constraint, as in the paper's model."""

    @property
    def standstill_spacing_m(self) -> float:
        """Front-to-front spacing of vehicles standing in a queue, L + CC0 (m)."""
        return self.length + self.cc0

    def queue_places(self, wait_position_m: float) -> float:
        """Standstill places between a WP ``wait_position_m`` (m) upstream of MP and S_BR from the entry.

        Constraint f keeps them >= 2 n; infinite without a ramp length (``ramp_m`` None).
        """
        if self.ramp_m is None:
            return math.inf
        return (self.ramp_m - self.v_r**2 / (2 * self.b) - wait_position_m) / self.standstill_spacing_m

    @classmethod
    def from_specs(
        cls, planner: PlannerSpec, vehicle: VehicleSpec, ramp_m: float | None = None
    ) -> PlannerParams:
        """Convert the TOML-facing specs to SI planner parameters (``ramp_m``: constraint f's ramp)."""
        return cls(
            v_o=kmh_to_mps(planner.v_o_kmh),
            v_r=kmh_to_mps(planner.v_r_kmh),
            d_prime=planner.d_prime_m,
            v_crit=kmh_to_mps(planner.v_crit_kmh),
            b=planner.b_mps2,
            a_max=planner.a_max_mps2,
            cc0=vehicle.cc0_m,
            cc1=vehicle.cc1_s,
            length=vehicle.length_m,
            w_m=planner.w_m,
            w_r=planner.w_r,
            max_platoon_size=planner.max_platoon_size,
            ramp_m=ramp_m,
        )


def default_params() -> PlannerParams:
    """Table III of the paper."""
    return PlannerParams.from_specs(PlannerSpec(), VehicleSpec())


@dataclass(frozen=True)
class DemandPair:
    """A demand scenario: mainline and ramp flows (veh/h), as in Table IV."""

    main_vph: float = field(metadata={"range": (0.0, 10000.0), "open": "lo", "unit": "veh/h"})
    ramp_vph: float = field(metadata={"range": (0.0, 10000.0), "open": "lo", "unit": "veh/h"})


@dataclass(frozen=True)
class PaperPlan:
    """A row of the paper's Table IV (the published plan, for comparison)."""

    v_c_kmh: float = field(metadata={"range": (0.0, 200.0), "unit": "km/h"})
    d_m: float = field(metadata={"range": (0.0, 10000.0), "unit": "m"})
    n: int = field(metadata={"range": (1, 500), "unit": "veh"})


@dataclass(frozen=True)
class Table4Row:
    """A demand scenario of Table IV with the plan the paper reports for it."""

    name: str
    demand: DemandPair
    paper: PaperPlan


@dataclass(frozen=True)
class PaperSpec:
    """Contents of ``scenarios/paper.toml``: Table III and the six scenarios of Table IV."""

    params: PlannerParams
    table4: tuple[Table4Row, ...]


def builtin_scenario_dir() -> Path:
    """The ``scenarios`` folder shipped with the package (or the repository's copy in a checkout)."""
    packaged = Path(str(resources.files("comc_sim") / "data" / "scenarios"))
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[3] / "scenarios"


def parse_params(data: dict[str, Any], where: str) -> PlannerParams:
    """Planner parameters from the ``[planner]`` and ``[vehicle]`` tables of a TOML document."""
    planner = from_mapping(PlannerSpec, data.get("planner", {}), f"{where} [planner]")
    vehicle = from_mapping(VehicleSpec, data.get("vehicle", {}), f"{where} [vehicle]")
    return PlannerParams.from_specs(planner, vehicle)


def load_paper(path: Path | None = None) -> PaperSpec:
    """Load ``paper.toml`` (Table III under [planner]/[vehicle], Table IV under [table4.NAME])."""
    path = path or builtin_scenario_dir() / "paper.toml"
    data = read_toml(path)
    unknown = sorted(set(data) - {"planner", "vehicle", "table4"})
    if unknown:
        raise ConfigError(f"{path}: unknown table {unknown[0]!r}; allowed: planner, vehicle, table4")
    params = parse_params(data, str(path))
    rows = []
    for name, row in data.get("table4", {}).items():
        where = f"{path} [table4.{name}]"
        if not isinstance(row, dict):
            raise ConfigError(f"{where}: expected a table")
        extra = sorted(set(row) - {"main_vph", "ramp_vph", "paper"})
        if extra:
            raise ConfigError(f"{where}: unknown key {extra[0]!r}; allowed: main_vph, ramp_vph, paper")
        demand = from_mapping(DemandPair, {k: row[k] for k in ("main_vph", "ramp_vph") if k in row}, where)
        paper = from_mapping(PaperPlan, row.get("paper", {}), f"{where}.paper")
        rows.append(Table4Row(name, demand, paper))
    return PaperSpec(params, tuple(rows))


def check_params(params: PlannerParams) -> None:
    """Validate planner parameters built in code (the TOML path validates on load)."""
    if min(params.v_o, params.v_r, params.d_prime, params.b, params.a_max, params.cc1) <= 0:
        raise ConfigError("speeds, d', b, a_max and CC1 must all be positive")
    if params.v_crit >= params.v_o:
        raise ConfigError(
            f"v_crit = {mps_to_kmh(params.v_crit):.2f} km/h must be below "
            f"v_O = {mps_to_kmh(params.v_o):.2f} km/h"
        )
    check_fields(params)
