"""The adaptive controller's benefit tables: scenarios/adaptive/benefit.csv and benefit-<N>L.csv.

One lane: for each Table IV scenario (1A ... 2C) the overall delay of base and of CoMC
(``comc-oracle``, the fixed plan) from ``results/paper/table6_delay.csv`` (calibrated driver
behaviour, 10 seeds x 7200 s), at the scenario file's demand, and their difference (benefit = base -
CoMC). More lanes (``--map``): every cell of a benefit map measured on them (``map.csv`` of
``comc map``, e.g. results/multilane-map), for one profile and CoMC variant; a cell where CoMC
stalls (it does not serve the ramp: its delays are no benefit) or has no plan the corridor holds
(CoMC runs as the base case) is written with CoMC's delay equal to the base's, a benefit of 0, so
the activation rule does not switch CoMC on there. Over a per-vehicle strategy (``--strategies``,
the activation rule's table when that strategy is the off mode): for each Table IV scenario the
overall delay of the strategy and of CoMC (``comc-oracle``) from results/strategies/comparison.csv,
written to ``benefit-<strategy>.csv``. Rerun after those results are regenerated:

    .venv/bin/python scripts/adaptive_benefit.py [--paper results/paper/table6_delay.csv] [--out ...]
    .venv/bin/python scripts/adaptive_benefit.py --map results/multilane-map/map.csv --lanes 2 \
        [--behaviour calibrated] [--variant courtesy=true]  (default: the map's only variant, else that)
    .venv/bin/python scripts/adaptive_benefit.py --strategies results/strategies/comparison.csv \
        --against virtual-platoon

The output is read (and validated) by :func:`comc_sim.controllers.adaptive.activation.load_benefit`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from comc_sim.controllers.adaptive.activation import (
    BENEFIT_COLUMNS,
    BENEFIT_FILE,
    benefit_columns,
    benefit_file,
    load_benefit,
)
from comc_sim.corridor.scenario import load_scenario
from comc_sim.experiments.benefit_map import cell_name
from comc_sim.planner.inputs import builtin_scenario_dir

SCENARIOS = ("1A", "1B", "1C", "2A", "2B", "2C")
"""Table IV's scenarios: the grid of the benefit map."""

ADAPTIVE_VARIANT = "courtesy=true"
"""The map variant the adaptive controller runs (courtesy changes as the planner picks them)."""

COMC = "comc-oracle"
"""The CoMC controller of the paper experiment (the fixed plan from the scenario's demand)."""


def benefit_table(
    delays: pd.DataFrame, scenarios: tuple[str, ...] = SCENARIOS, against: str = "base"
) -> pd.DataFrame:
    """Rows of :func:`benefit_columns` over ``against`` from (scenario, controller, overall_delay_s) rows.

    results/paper's table6_delay.csv over base, results/strategies' comparison.csv over a strategy.
    """
    rows = []
    for name in scenarios:
        demand = load_scenario(name).demand
        pick = delays[delays["scenario"] == name].set_index("controller")["overall_delay_s"]
        missing = [c for c in (against, COMC) if c not in pick.index]
        if missing:
            raise SystemExit(f"scenario {name}: no overall delay of {missing} in the results read")
        other, comc = float(pick[against]), float(pick[COMC])
        rows.append((name, demand.main_vph, demand.ramp_vph, round(other, 3), round(comc, 3), 0.0))
    columns = list(benefit_columns(against))
    out = pd.DataFrame(rows, columns=columns)
    out["benefit_s"] = (out[columns[3]] - out["comc_delay_s"]).round(3)
    return out


def map_benefit_table(cells: pd.DataFrame, behaviour: str, variant: str | None = None) -> pd.DataFrame:
    """Rows of :data:`BENEFIT_COLUMNS` from a benefit map's ``map.csv`` (one profile and CoMC variant).

    ``variant`` None: the map's only one, else :data:`ADAPTIVE_VARIANT` (the adaptive controller's).
    """
    variants = cells["variant"].astype(object).fillna("")  # a map of one variant has none: NaN
    if variant is None:
        found_variants = set(variants)
        variant = found_variants.pop() if len(found_variants) == 1 else ADAPTIVE_VARIANT
    pick = cells[(cells["behaviour"] == behaviour) & (variants == variant)]
    if pick.empty:
        found = sorted(set(zip(cells["behaviour"], variants, strict=True)))
        wanted = f"behaviour {behaviour!r} and variant {variant!r}"
        raise SystemExit(f"no map cells of {wanted}; the map has: {found}")
    rows = []
    for _, r in pick.sort_values(["main_vph", "ramp_vph"]).iterrows():
        base = round(float(r["base_overall_delay_s"]), 3)
        runs = bool(r["plan_feasible"]) and not bool(r["comc_stalls"])
        comc = round(float(r["comc_overall_delay_s"]), 3) if runs else base
        name = cell_name(float(r["main_vph"]), float(r["ramp_vph"]))
        rows.append((name, float(r["main_vph"]), float(r["ramp_vph"]), base, comc, round(base - comc, 3)))
    return pd.DataFrame(rows, columns=list(BENEFIT_COLUMNS))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--paper", type=Path, default=Path("results/paper/table6_delay.csv"))
    parser.add_argument("--map", type=Path, default=None, help="A benefit map's map.csv (N > 1 lanes).")
    parser.add_argument("--lanes", type=int, default=1, help="Mainline lanes of the map (its table's name).")
    parser.add_argument("--behaviour", default="calibrated")
    parser.add_argument("--variant", default=None, help="The map's CoMC variant (default: docstring).")
    parser.add_argument("--strategies", type=Path, default=None, help="results/strategies' comparison.csv.")
    parser.add_argument("--against", default="virtual-platoon", help="The strategy of --strategies.")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    against = "base"
    if args.strategies is not None:
        against = args.against
        table = benefit_table(pd.read_csv(args.strategies), against=against)
        args.out = args.out or benefit_file(1, against)
    elif args.map is None:
        table = benefit_table(pd.read_csv(args.paper))
        args.out = args.out or builtin_scenario_dir() / BENEFIT_FILE
    else:
        if args.lanes < 2:
            raise SystemExit("--map is for a map measured on more than one lane: give --lanes 2..4")
        table = map_benefit_table(pd.read_csv(args.map), args.behaviour, args.variant)
        args.out = args.out or benefit_file(args.lanes)
    table.to_csv(args.out, index=False)
    load_benefit(args.out, against=against)  # what is written must load
    print(f"{args.out}: {len(table)} points")
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
