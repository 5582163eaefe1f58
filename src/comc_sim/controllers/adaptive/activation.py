"""The activation rule: run CoMC only where its predicted benefit over uncontrolled merging is large.

The planner has no model of the uncontrolled (base) merge, so the benefit is predicted from what the
testbed measured: the overall-delay benefit, base minus CoMC, of the paper experiment, written by
``scripts/adaptive_benefit.py`` from ``results/paper/table6_delay.csv`` (calibrated driver behaviour,
10 seeds x 7200 s each) to :data:`BENEFIT_FILE`, and read here, validated, as a :class:`BenefitMap`:
bilinear in the mainline flow and the ramp rate over the Table IV demands and held at the grid's edges
outside it. It is an empirical map of this corridor and this driver behaviour, not a traffic model:
under another behaviour (``sumo-default``, whose base case never breaks down) it is wrong, and beyond
the grid it only extrapolates flat (docs/adaptive.md).
"""

from __future__ import annotations

import bisect
import csv
import math
from dataclasses import dataclass
from pathlib import Path

from comc_sim.config import ConfigError
from comc_sim.planner.inputs import builtin_scenario_dir

BENEFIT_FILE = Path("adaptive") / "benefit.csv"
"""The measured benefit table, relative to the built-in scenario folder."""


def benefit_file(lanes: int = 1, against: str = "base") -> Path:
    """The built-in benefit table of a freeway of ``lanes`` mainline lanes, over ``against``.

    Over base, one lane: :data:`BENEFIT_FILE`, from the paper experiment; more:
    ``adaptive/benefit-<N>L.csv``, from the benefit map measured on that many lanes
    (``scripts/adaptive_benefit.py --map``). Over a per-vehicle strategy (one lane only):
    ``adaptive/benefit-<strategy>.csv``, from the strategies' comparison (``--strategies``).
    """
    if against != "base":
        name = BENEFIT_FILE.with_name(f"benefit-{against}.csv")
    else:
        name = BENEFIT_FILE if lanes == 1 else BENEFIT_FILE.with_name(f"benefit-{lanes}L.csv")
    return builtin_scenario_dir() / name

BENEFIT_COLUMNS = ("scenario", "main_vph", "ramp_vph", "base_delay_s", "comc_delay_s", "benefit_s")
"""Columns of the benefit table over base (flows in veh/h, overall delays in s; benefit = base - comc)."""


def benefit_columns(against: str = "base") -> tuple[str, ...]:
    """:data:`BENEFIT_COLUMNS` of a table over ``against``: its delay is ``<against>_delay_s``."""
    return (*BENEFIT_COLUMNS[:3], f"{against}_delay_s", *BENEFIT_COLUMNS[4:])

FLOW_RANGE_VPH = (1.0, 10000.0)
"""Allowed mainline and ramp flows of a grid point (veh/h)."""

DELAY_RANGE_S = (0.0, 3600.0)
"""Allowed measured overall delays (s)."""

BENEFIT_TOLERANCE_S = 1e-6
"""benefit_s must equal base_delay_s - comc_delay_s within this (s)."""


@dataclass(frozen=True)
class BenefitMap:
    """Measured benefit (s) of CoMC over base on a (mainline flow x ramp rate) grid, ``[main][ramp]``."""

    main_vph: tuple[float, ...]
    ramp_vph: tuple[float, ...]
    benefit_s: tuple[tuple[float, ...], ...]

    def at(self, main_vph: float, ramp_vph: float) -> float:
        """Overall-delay benefit at a demand (s): bilinear in the grid, held flat beyond it."""
        i, fi = _locate(self.main_vph, main_vph)
        j, fj = _locate(self.ramp_vph, ramp_vph)
        b = self.benefit_s
        low = b[i][j] * (1 - fj) + b[i][j + 1] * fj
        high = b[i + 1][j] * (1 - fj) + b[i + 1][j + 1] * fj
        return low * (1 - fi) + high * fi


def _locate(grid: tuple[float, ...], value: float) -> tuple[int, float]:
    """Index of the grid cell holding ``value`` (held at the edges) and the fraction within it."""
    if value <= grid[0]:
        return 0, 0.0
    if value >= grid[-1]:
        return len(grid) - 2, 1.0
    i = bisect.bisect_right(grid, value) - 1
    return i, (value - grid[i]) / (grid[i + 1] - grid[i])


def _number(path: Path, row: int, key: str, text: str, lo: float, hi: float, unit: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ConfigError(f"{path}: row {row}: {key} = {text!r}; allowed [{lo:g}, {hi:g}] {unit}")
    return value


def load_benefit(path: Path | None = None, lanes: int = 1, against: str = "base") -> BenefitMap:
    """Read and validate a benefit table over ``against`` (:func:`benefit_columns`), the built-in by default.

    Every value in range, benefit_s = <against>_delay_s - comc_delay_s, and every (main, ramp) pair of
    at least a 2 x 2 grid present exactly once; a :class:`ConfigError` naming the file, row and key.
    """
    if path is None:
        path = benefit_file(lanes, against)
        if against != "base" and not path.is_file():
            raise ConfigError(
                f"{path}: no benefit table over {against!r}, so the activation rule has nothing to read; "
                "allowed [adaptive] compare_with = 'base', or write it (scripts/adaptive_benefit.py "
                "--strategies)"
            )
        if not path.is_file():
            raise ConfigError(
                f"{path}: no benefit table measured on {lanes} mainline lanes, so the activation rule "
                f"has nothing to read; allowed main_lanes: those with a table ({_lanes_with_tables()})"
            )
    try:
        with path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
            header = tuple(rows[0].keys()) if rows else ()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read the benefit table ({err.strerror})") from err
    columns = benefit_columns(against)
    if header != columns:
        raise ConfigError(f"{path}: columns {list(header)}; expected {list(columns)}")
    other = columns[3]
    cells: dict[tuple[float, float], float] = {}
    for k, row in enumerate(rows, start=2):  # row 1 is the header
        main = _number(path, k, "main_vph", row["main_vph"], *FLOW_RANGE_VPH, "veh/h")
        ramp = _number(path, k, "ramp_vph", row["ramp_vph"], *FLOW_RANGE_VPH, "veh/h")
        base = _number(path, k, other, row[other], *DELAY_RANGE_S, "s")
        comc = _number(path, k, "comc_delay_s", row["comc_delay_s"], *DELAY_RANGE_S, "s")
        hi = DELAY_RANGE_S[1]
        benefit = _number(path, k, "benefit_s", row["benefit_s"], -hi, hi, "s")
        if abs(benefit - (base - comc)) > BENEFIT_TOLERANCE_S:
            raise ConfigError(
                f"{path}: row {k}: benefit_s = {benefit:g} s is not {other} - comc_delay_s = "
                f"{base - comc:g} s"
            )
        if (main, ramp) in cells:
            raise ConfigError(f"{path}: row {k}: main_vph = {main:g}, ramp_vph = {ramp:g} appears twice")
        cells[(main, ramp)] = benefit
    mains = tuple(sorted({m for m, _ in cells}))
    ramps = tuple(sorted({r for _, r in cells}))
    missing = [(m, r) for m in mains for r in ramps if (m, r) not in cells]
    if len(mains) < 2 or len(ramps) < 2 or missing:
        raise ConfigError(
            f"{path}: the (main_vph, ramp_vph) points must form a full grid of at least 2 x 2; "
            f"missing {missing or 'a second value of one flow'}"
        )
    table = tuple(tuple(cells[(m, r)] for r in ramps) for m in mains)
    return BenefitMap(mains, ramps, table)


def _lanes_with_tables() -> str:
    """The mainline lane counts that have a built-in benefit table, e.g. "1, 2"."""
    return ", ".join(str(k) for k in range(1, 5) if benefit_file(k).is_file())


def decide(active: bool, benefit_low_s: float, benefit_high_s: float, on_s: float, off_s: float) -> bool:
    """Whether CoMC should run (the hysteresis).

    Switch on above ``on_s`` at the cautious (low) flows, off below ``off_s`` at the generous (high)
    ones; in between, stay as it is.
    """
    if active:
        return benefit_high_s >= off_s
    return benefit_low_s > on_s
