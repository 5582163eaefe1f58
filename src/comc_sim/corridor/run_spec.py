"""A scenario's ``[run]`` and ``[sumo]`` tables: horizon, step, recorders, and SUMO's own options."""

from __future__ import annotations

from dataclasses import dataclass, field

from comc_sim.config import ConfigError


@dataclass(frozen=True)
class RunSpec:
    """Horizon, step and recorder settings."""

    duration_s: float = field(default=7200.0, metadata={"range": (0.0, 86400.0), "open": "lo", "unit": "s"})
    step_length_s: float = field(default=0.1, metadata={"range": (0.0, 1.0), "open": "lo", "unit": "s"})
    border_m: float = field(default=100.0, metadata={"range": (0.0, 500.0), "unit": "m"})
    """Trip length left out of the measured section at each end (Section IV-B)."""
    trajectory_period_s: float = field(
        default=1.0, metadata={"range": (0.0, 60.0), "open": "lo", "unit": "s"}
    )
    trajectory_from_m: float = field(default=-1500.0, metadata={"range": (-20000.0, 0.0), "unit": "m"})
    trajectory_to_m: float = field(default=500.0, metadata={"range": (0.0, 20000.0), "unit": "m"})
    cross_section_from_m: float = field(default=500.0, metadata={"range": (0.0, 50000.0), "unit": "m"})
    """First cross-section, as distance from the mainline entry."""
    cross_section_to_m: float = field(default=2500.0, metadata={"range": (0.0, 50000.0), "unit": "m"})
    cross_section_spacing_m: float = field(
        default=100.0, metadata={"range": (1.0, 5000.0), "open": "lo", "unit": "m"}
    )
    cross_section_period_s: float = field(default=300.0, metadata={"range": (1.0, 3600.0), "unit": "s"})

    def validate(self) -> None:
        """Ordered cross-section range."""
        if self.cross_section_to_m < self.cross_section_from_m:
            raise ConfigError("cross_section_to_m must not be below cross_section_from_m")


MODELS_WITH_CLASSES = ("HBEFA2", "HBEFA3", "HBEFA4", "PHEMlight", "PHEMlight5")
"""SUMO's emission models whose classes are named MODEL/CLASS (SUMO checks the class itself)."""
EMISSION_MODELS = (*MODELS_WITH_CLASSES, "Energy", "MMPEVEM", "Zero")
"""Every SUMO emission model (docs: Models/Emissions)."""


@dataclass(frozen=True)
class SumoSpec:
    """SUMO options that decide what counts as a collision and what happens then."""

    collision_mingap_factor: float = field(default=0.0, metadata={"range": (0.0, 1.0)})
    """0: a collision is physical contact (gap < 0), not W99's creep below 0.1 * minGap."""
    collision_action: str = "warn"
    time_to_teleport_s: float = field(default=300.0, metadata={"range": (-1.0, 1e6)})
    emission_class: str = "HBEFA3/PC_G_EU4"  # every vehicle's: fuel and CO2 of its trip (emissions device)

    def validate(self) -> None:
        """Known collision actions only; an emission class of one of SUMO's emission models."""
        if self.collision_action not in ("warn", "teleport", "remove", "none"):
            raise ConfigError(
                f"collision_action = {self.collision_action!r}; allowed warn, teleport, remove, none"
            )
        model, slash, _ = self.emission_class.partition("/")
        if model not in EMISSION_MODELS or (model in MODELS_WITH_CLASSES) != bool(slash):
            others = ", ".join(m for m in EMISSION_MODELS if m not in MODELS_WITH_CLASSES)
            raise ConfigError(
                f"emission_class = {self.emission_class!r}; allowed a SUMO emission class MODEL/CLASS "
                f"(MODEL one of {', '.join(MODELS_WITH_CLASSES)}, e.g. HBEFA3/PC_G_EU4), or {others}"
            )

