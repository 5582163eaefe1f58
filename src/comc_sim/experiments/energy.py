"""Fuel and CO2 in a batch report: means over seeds per scenario and controller, and their section.

The figures are each run's (:func:`comc_sim.sim.metrics.energy`, SUMO's emissions device).
"""

from __future__ import annotations

import pandas as pd

from comc_sim.sim.metrics import ENERGY_METRICS, STREAMS

ENERGY_COLUMNS = list(ENERGY_METRICS)
"""The summary figures the table averages over seeds."""


def energy_table(agg: pd.DataFrame) -> pd.DataFrame:
    """Fuel (l / 100 km) and CO2 (g / km) per stream and in all, from the runs' means over seeds.

    ``agg``: :func:`comc_sim.experiments.report.aggregate` of the runs over :data:`ENERGY_COLUMNS`.
    Empty for runs made before the emissions device (no ``overall_fuel_l_per_100km``).
    """
    present = [c for c in ENERGY_METRICS if c in agg]
    if "overall_fuel_l_per_100km" not in present or agg["overall_fuel_l_per_100km"].isna().all():
        return pd.DataFrame()
    keep = ["scenario", "controller", "seeds"]
    for col in present:
        keep += [col, f"{col}_ci95"]
    return agg[keep]


def energy_section(fuel: pd.DataFrame, runs: pd.DataFrame) -> list[str]:
    """The report's fuel and CO2 section (none for runs without them)."""
    if fuel.empty:
        return []
    classes = ", ".join(sorted(set(map(str, runs.get("emission_class", pd.Series(["?"])).dropna()))))
    rows = [
        "| scenario | controller | fuel main / ramp / all (l/100 km) | CO2 main / ramp / all (g/km) | "
        "fuel, all (l) | CO2, all (kg) |",
        "|---|---|---|---|---|---|",
    ]
    for r in fuel.to_dict("records"):
        litres = " / ".join(f"{r[f'{s}_fuel_l_per_100km']:.2f}" for s in STREAMS)
        grams = " / ".join(f"{r[f'{s}_co2_g_per_km']:.0f}" for s in STREAMS)
        rows.append(
            f"| {r['scenario']} | {r['controller']} | {litres} | {grams} | {r['fuel_total_l']:.1f} "
            f"| {r['co2_total_kg']:.1f} |"
        )
    return [
        "## Fuel and CO2 (means over seeds)",
        "",
        f"SUMO's emissions device, class {classes}: every trip from its insertion to the corridor's end,",
        "standing at a hold included; per vehicle-km over the trips that reached the end.",
        "",
        *rows,
        "",
    ]
