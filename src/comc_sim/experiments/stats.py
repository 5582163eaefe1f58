"""Statistics over seeds that the report and the sweeps share."""

from __future__ import annotations

import math

import pandas as pd
from scipy import stats

CONFIDENCE = 0.95
"""Level of the seed-to-seed confidence intervals (Student t over the seeds)."""


def ci_halfwidth(values: pd.Series, level: float = CONFIDENCE) -> float:
    """Half-width of the Student-t confidence interval of the mean (NaN with fewer than two values)."""
    clean = values.dropna().astype(float)
    n = len(clean)
    if n < 2:
        return math.nan
    return float(stats.t.ppf(0.5 + level / 2, n - 1) * clean.std(ddof=1) / math.sqrt(n))
