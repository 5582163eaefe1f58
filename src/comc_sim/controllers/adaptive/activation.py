"""The activation rule: run CoMC only where its predicted benefit over uncontrolled merging is large.

The planner has no model of the uncontrolled (base) merge, so the benefit is predicted from what the
testbed measured: the overall-delay benefit, base minus CoMC, of the paper experiment
(``results/paper/table6_delay.csv``: calibrated driver behaviour, 10 seeds x 7200 s each), bilinear
in the mainline flow and the ramp rate over the six Table IV demands and held at the grid's edges
outside it. It is an empirical map of this corridor and this driver behaviour, not a traffic model:
under another behaviour (``sumo-default``, whose base case never breaks down) it is wrong, and beyond
the grid it only extrapolates flat (docs/adaptive.md).
"""

from __future__ import annotations

import bisect

MAIN_GRID_VPH = (1600.0, 1800.0)
"""Mainline flows of Table IV's scenarios (1x, 2x)."""

RAMP_GRID_VPH = (300.0, 400.0, 500.0)
"""Ramp rates of Table IV's scenarios (xA, xB, xC)."""

BENEFIT_S = (
    (5.180 - 10.438, 9.785 - 15.403, 47.783 - 22.501),  # 1A, 1B, 1C
    (14.359 - 10.758, 64.985 - 16.900, 263.276 - 27.021),  # 2A, 2B, 2C
)
"""Measured overall-delay benefit of CoMC over base (s), base minus CoMC, [main][ramp] (table6_delay.csv)."""


def _locate(grid: tuple[float, ...], value: float) -> tuple[int, float]:
    """Index of the grid cell holding ``value`` (held at the edges) and the fraction within it."""
    if value <= grid[0]:
        return 0, 0.0
    if value >= grid[-1]:
        return len(grid) - 2, 1.0
    i = bisect.bisect_right(grid, value) - 1
    return i, (value - grid[i]) / (grid[i + 1] - grid[i])


def predicted_benefit_s(main_vph: float, ramp_vph: float) -> float:
    """Overall-delay benefit of CoMC over uncontrolled merging at a demand (s): the measured map, bilinear."""
    i, fi = _locate(MAIN_GRID_VPH, main_vph)
    j, fj = _locate(RAMP_GRID_VPH, ramp_vph)
    b = BENEFIT_S
    low = b[i][j] * (1 - fj) + b[i][j + 1] * fj
    high = b[i + 1][j] * (1 - fj) + b[i + 1][j + 1] * fj
    return low * (1 - fi) + high * fi


def decide(active: bool, benefit_low_s: float, benefit_high_s: float, on_s: float, off_s: float) -> bool:
    """Whether CoMC should run (the hysteresis).

    Switch on above ``on_s`` at the cautious (low) flows, off below ``off_s`` at the generous (high)
    ones; in between, stay as it is.
    """
    if active:
        return benefit_high_s >= off_s
    return benefit_low_s > on_s
