"""Driver-behaviour profiles: named sets of LC2013 and free W99 values for the vehicles SUMO drives.

A profile is a TOML file ``scenarios/behaviours/NAME.toml`` (or any path) holding a
``description`` and ``[lane_change]`` / ``[w99]`` tables whose keys override the scenario's own
tables of the same name. A scenario picks one with a top-level ``behaviour = "NAME"`` (in
``scenarios/defaults.toml``); ``comc run --behaviour`` and a batch's ``behaviours`` axis pick
another per run. The same profile drives base and CoMC runs: CoMC commands its own merges, every
other manoeuvre is SUMO's.

Only the W99 keys that Table III leaves free may be overridden (cc2..cc7, cc9); CC0, CC1, the
length, cc8 (a_max) and decel (b) are the paper's inputs and stay in the scenario.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from comc_sim.config import ConfigError, from_mapping, read_toml
from comc_sim.corridor.drivers import LaneChangeSpec, W99Spec
from comc_sim.planner.inputs import builtin_scenario_dir

DEFAULT_BEHAVIOUR = "sumo-default"
"""Profile of a scenario that names none: SUMO's own LC2013 defaults (the testbed's first settings)."""

FREE_W99_KEYS = ("cc2_m", "cc3_s", "cc4_mps", "cc5_mps", "cc6", "cc7_mps2", "cc9_mps2")
"""W99 keys a profile may set: the ones Table III does not fix."""

PROFILE_KEYS = ("description", "lane_change", "w99")
"""Top-level keys of a profile file."""


def behaviour_dir() -> Path:
    """Folder of the built-in profiles."""
    return builtin_scenario_dir() / "behaviours"


def builtin_behaviours() -> list[str]:
    """Names of the built-in profiles."""
    return sorted(p.stem for p in behaviour_dir().glob("*.toml"))


@dataclass(frozen=True)
class Behaviour:
    """A validated profile: its name, file, description and the key overrides of each table."""

    name: str
    source: str
    description: str = ""
    lane_change: dict[str, Any] = field(default_factory=dict)
    """``[lane_change]`` keys (LaneChangeSpec field names) to set, both streams."""
    w99: dict[str, Any] = field(default_factory=dict)
    """``[w99]`` keys (free W99 field names only) to set, both streams."""


def behaviour_path(name_or_path: str) -> Path:
    """A profile TOML path, or the file of a built-in profile name such as ``calibrated``."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml":
        return candidate
    builtin = behaviour_dir() / f"{name_or_path}.toml"
    if builtin.exists():
        return builtin
    raise ConfigError(
        f"behaviour {name_or_path!r}: no such profile; built-in: {', '.join(builtin_behaviours())} "
        "(or give a path to a .toml file)"
    )


def load_behaviour(name_or_path: str) -> Behaviour:
    """Load and validate a profile (built-in name or path); errors name the file, key and range."""
    path = behaviour_path(name_or_path)
    data = read_toml(path)
    where = str(path)
    unknown = sorted(set(data) - set(PROFILE_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed: {', '.join(PROFILE_KEYS)}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{where}: description: expected a string, got {description!r}")
    tables: dict[str, dict[str, Any]] = {}
    for table in ("lane_change", "w99"):
        value = data.get(table, {})
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: {table}: expected a table")
        tables[table] = value
    fixed = sorted(set(tables["w99"]) - set(FREE_W99_KEYS))
    if fixed:
        raise ConfigError(
            f"{where} [w99].{fixed[0]}: not a profile key (Table III or the scenario fixes it); "
            f"allowed: {', '.join(FREE_W99_KEYS)}"
        )
    # Building the specs from the overrides alone checks names, types and ranges against the
    # same declarations the scenario uses; every field has a default, so a partial table is fine.
    from_mapping(LaneChangeSpec, tables["lane_change"], f"{where} [lane_change]")
    from_mapping(W99Spec, tables["w99"], f"{where} [w99]")
    return Behaviour(
        name=path.stem,
        source=where,
        description=description,
        lane_change={k: float(v) for k, v in tables["lane_change"].items()},
        w99={k: float(v) for k, v in tables["w99"].items()},
    )


def profile_toml(name: str, description: str, lane_change: dict[str, float], w99: dict[str, float]) -> str:
    """A profile file's text (used by ``comc calibrate`` to write its result)."""
    lines = [f"# Driver-behaviour profile {name!r} (see docs/testbed.md).", ""]
    lines.append(f"description = {_toml_string(description)}")
    for table, values in (("lane_change", lane_change), ("w99", w99)):
        if values:
            lines += ["", f"[{table}]"]
            lines += [f"{key} = {value!r}" for key, value in values.items()]
    return "\n".join(lines) + "\n"


def _toml_string(text: str) -> str:
    """A basic TOML string literal."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'
