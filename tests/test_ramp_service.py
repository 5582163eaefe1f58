"""The ramp's service against the operator's wait limit: every demanded ramp vehicle counts."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from comc_sim.sim.metrics import RAMP_WAIT_LIMIT_S, ramp_service


def test_vehicles_not_through_count_with_their_wait_so_far() -> None:
    vehicles = pd.DataFrame(
        {
            "stream": ["ramp", "ramp", "ramp", "ramp", "ramp", "main"],
            "completed": [True, True, False, False, False, True],
            "delay_s": [10.0, 300.0, math.nan, math.nan, math.nan, 999.0],
            "desired_depart_s": [0.0, 50.0, 3000.0, 3590.0, 100.0, 0.0],  # the 4th still driving: 0 so far
            "arrival_s": [60.0, 400.0, math.nan, math.nan, 255.0, 80.0],  # the 5th teleported away at 255 s
        }
    )
    service = ramp_service(vehicles, duration_s=3600.0, ideal_s=55.0)
    assert service["ramp_delay_max_s"] == 545.0  # waiting since 3000 s: 600 s less the ideal 55 s
    assert service["ramp_over_wait_limit"] == 2 and RAMP_WAIT_LIMIT_S == 240.0  # the 5th: 100 s
    assert service["ramp_delay_p95_s"] == pytest.approx(545.0 - 0.2 * (545.0 - 300.0))
    empty = ramp_service(vehicles[vehicles["stream"] == "main"], 3600.0, 55.0)
    assert math.isnan(empty["ramp_delay_p95_s"]) and empty["ramp_over_wait_limit"] == 0
