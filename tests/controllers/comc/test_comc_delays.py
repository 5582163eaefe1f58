"""The ramp-delay split (pure) and the constraint-b spacing rules."""

from __future__ import annotations

import math

import pytest

from comc_sim.controllers.comc.delays import PARTS, RampTrip, model_parts, parts_s
from comc_sim.controllers.comc.spacing import ShockwaveSpacing
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for

PARAMS = default_params()
GEO = CorridorGeometry()


def ideal(x0: float, x1: float) -> float:
    return GEO.ideal_time_s("ramp", x0 + GEO.ramp_m, x1 + GEO.ramp_m)


def trip() -> RampTrip:
    return RampTrip(
        "ramp.1", registered_s=0.0, entry_s=6.0, stood_s=40.0, stood_x_m=-320.0, formed_s=55.0,
        cycle=0, release_s=70.0, x0_m=-300.0, mp_s=95.0, merge_s=96.0, merge_x_m=10.0, exit_s=120.0,
    )  # fmt: skip


def test_parts_add_up_to_the_section_delay() -> None:
    t = trip()
    parts = parts_s(t, ideal, -600.0, 640.0)
    section = (t.exit_s - t.entry_s) - ideal(-600.0, 640.0)
    assert sum(parts.values()) == pytest.approx(section, abs=1e-9)
    assert parts["formation"] == pytest.approx(15.0)  # standing, no distance
    assert parts["wait_f"] == pytest.approx(15.0 - ideal(-320.0, -300.0))  # the move-up is credited here
    assert parts["approach"] == pytest.approx(34.0 - 280.0 / GEO.ramp_speed_mps)


def test_a_vehicle_released_before_its_platoon_formed_waited_for_formation_only() -> None:
    t = trip()
    t.formed_s = math.nan  # never counted among n standing: an anticipated F came before the n-th
    parts = parts_s(t, ideal, -600.0, 640.0)
    assert parts["formation"] == pytest.approx(t.release_s - t.stood_s)
    assert parts["wait_f"] == pytest.approx(-ideal(-320.0, -300.0))
    assert sum(parts.values()) == pytest.approx((t.exit_s - t.entry_s) - ideal(-600.0, 640.0))


def test_unfinished_trips_have_nan_for_the_parts_not_reached() -> None:
    t = trip()
    t.exit_s = math.nan
    parts = parts_s(t, ideal, -600.0, 640.0)
    assert math.isnan(parts["downstream"]) and math.isfinite(parts["merge"])


@pytest.mark.parametrize(("main", "ramp"), [(1600, 300), (1800, 400), (1800, 500)])
def test_model_parts_sum_to_the_planners_ramp_delay(main: float, ramp: float) -> None:
    plan = plan_for(PARAMS, main, ramp)
    parts = model_parts(plan, PARAMS)
    assert set(parts) == set(PARTS)
    assert sum(parts.values()) == pytest.approx(plan.sum_ramp_delay_veh_s / plan.n, rel=1e-9)


def test_strict_spacing_is_t_sw_after_every_release() -> None:
    s = ShockwaveSpacing("strict", 50.0)
    assert s.earliest_s() == -math.inf
    s.released(100.0)
    s.released(200.0)  # a long cycle buys nothing
    assert s.earliest_s() == 250.0


def test_paper_spacing_banks_a_long_cycle_for_one_later_cycle_at_most() -> None:
    s = ShockwaveSpacing("paper", 50.0)
    s.released(100.0)
    assert s.earliest_s() == 150.0
    s.released(180.0)  # 80 s: 30 s banked
    assert s.earliest_s() == 200.0
    s.released(200.0)  # 20 s: the bank is spent
    assert s.earliest_s() == 250.0
    s.released(500.0)  # 250 s: at most one T_sw is banked
    assert s.earliest_s() == 500.0


def test_paper_spacing_keeps_the_mean_interval_at_t_sw_or_more() -> None:
    s = ShockwaveSpacing("paper", 50.0)
    t = 0.0
    s.released(t)
    times = [t]
    for _ in range(200):  # release every time as early as allowed, after an occasional long one
        t = max(s.earliest_s(), t) + (40.0 if len(times) % 7 == 0 else 0.0)
        s.released(t)
        times.append(t)
    assert (times[-1] - times[0]) / (len(times) - 1) >= 50.0 - 50.0 / 200


def test_off_spacing_allows_anything() -> None:
    s = ShockwaveSpacing("off", 50.0)
    s.released(100.0)
    assert s.earliest_s() == -math.inf
