"""The adaptive controller's benefit table from the paper experiment: scenarios/adaptive/benefit.csv.

For each Table IV scenario (1A ... 2C) the overall delay of base and of CoMC (``comc-oracle``, the
fixed plan) from ``results/paper/table6_delay.csv`` (calibrated driver behaviour, 10 seeds x 7200 s),
at the scenario file's demand, and their difference (benefit = base - CoMC). Rerun after
results/paper is regenerated:

    .venv/bin/python scripts/adaptive_benefit.py [--paper results/paper/table6_delay.csv] [--out ...]

The output is read (and validated) by :func:`comc_sim.controllers.adaptive.activation.load_benefit`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from comc_sim.controllers.adaptive.activation import BENEFIT_COLUMNS, BENEFIT_FILE, load_benefit
from comc_sim.corridor.scenario import load_scenario
from comc_sim.planner.inputs import builtin_scenario_dir

SCENARIOS = ("1A", "1B", "1C", "2A", "2B", "2C")
"""Table IV's scenarios: the grid of the benefit map."""

COMC = "comc-oracle"
"""The CoMC controller of the paper experiment (the fixed plan from the scenario's demand)."""


def benefit_table(delays: pd.DataFrame, scenarios: tuple[str, ...] = SCENARIOS) -> pd.DataFrame:
    """Rows of :data:`BENEFIT_COLUMNS` from a table6_delay frame (scenario, controller, overall_delay_s)."""
    rows = []
    for name in scenarios:
        demand = load_scenario(name).demand
        pick = delays[delays["scenario"] == name].set_index("controller")["overall_delay_s"]
        missing = [c for c in ("base", COMC) if c not in pick.index]
        if missing:
            raise SystemExit(f"scenario {name}: no overall delay of {missing} in the paper results")
        base, comc = float(pick["base"]), float(pick[COMC])
        rows.append((name, demand.main_vph, demand.ramp_vph, round(base, 3), round(comc, 3), 0.0))
    out = pd.DataFrame(rows, columns=list(BENEFIT_COLUMNS))
    out["benefit_s"] = (out["base_delay_s"] - out["comc_delay_s"]).round(3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--paper", type=Path, default=Path("results/paper/table6_delay.csv"))
    parser.add_argument("--out", type=Path, default=builtin_scenario_dir() / BENEFIT_FILE)
    args = parser.parse_args()
    table = benefit_table(pd.read_csv(args.paper))
    table.to_csv(args.out, index=False)
    load_benefit(args.out)  # what is written must load
    print(f"{args.out}: {len(table)} points")
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
