"""scripts/regime_noise.py: the real plan-input logic on synthetic Poisson counts."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from comc_sim.corridor.adaptive_spec import AdaptiveSpec

REPO = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(REPO / "scripts"))
from regime_noise import changes, following_s, inputs, spec_with  # noqa: E402


def test_a_large_step_is_followed_and_steady_counts_settle() -> None:
    spec = AdaptiveSpec()
    trace = inputs(lambda t: 3000.0 if t >= 2400 else 300.0, spec, seed=1)
    assert trace[0][1] is None  # no input before min_coverage_s of counts
    # a tenfold step is detected at once; the input waits a plan window of new data, then takes it
    assert following_s(trace, 2400.0, 3000.0, 0.15) <= spec.plan_window_s + 3 * 60.0
    steady = inputs(lambda _t: 1800.0, spec, seed=1)
    assert all(abs(v - 1800.0) < 0.25 * 1800.0 for t, v in steady if v is not None and t >= 900)


def test_changes_and_following_count_what_they_say() -> None:
    trace = [(60.0, None), (120.0, 300.0), (180.0, 300.0), (240.0, 420.0), (300.0, 500.0)]
    assert changes(trace) == 2
    assert following_s(trace, 150.0, 500.0, 0.15) == 150.0
    assert math.isnan(following_s(trace, 150.0, 900.0, 0.15))


def test_overrides_name_the_key() -> None:
    assert spec_with(["replan_se_band=3"]).replan_se_band == 3.0
    with pytest.raises(SystemExit, match="KEY=NUMBER"):
        spec_with(["no_such_key=1"])
