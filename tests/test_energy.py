"""Fuel and CO2 of a run: SUMO's emissions device, read into the vehicle table and summary.json."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.config import ConfigError
from comc_sim.controllers import CONTROLLERS
from comc_sim.corridor.demand import vtype_xml
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.metrics import ENERGY_METRICS
from comc_sim.sim.runner import simulate

pytestmark = pytest.mark.integration


def test_fuel_and_co2_are_sumo_s_own_per_trip_and_per_vehicle_km(tmp_path: Path) -> None:
    scenario = load_scenario("2C").with_duration(600.0)
    simulate(scenario, CONTROLLERS["comc-oracle"](scenario, 5), 5, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    trips = pd.read_parquet(tmp_path / "sumo_tripinfo.parquet")  # SUMO's own output, read directly
    assert summary["fuel_total_l"] == pytest.approx(trips["emissions_fuel_abs"].sum() / 1000.0)  # ml
    assert summary["co2_total_kg"] == pytest.approx(trips["emissions_CO2_abs"].sum() / 1e6)  # mg
    done = trips[pd.to_numeric(trips["tripinfo_arrival"]) >= 0]
    ramp = done[done["tripinfo_id"].str.startswith("ramp.")]
    km = ramp["tripinfo_routeLength"].sum() / 1000.0
    assert summary["ramp_fuel_l_per_100km"] == pytest.approx(ramp["emissions_fuel_abs"].sum() / 10.0 / km)
    assert summary["ramp_co2_g_per_km"] == pytest.approx(ramp["emissions_CO2_abs"].sum() / 1000.0 / km)
    assert all(summary[key] > 0 for key in ENERGY_METRICS)
    assert 4.0 < summary["mainline_fuel_l_per_100km"] < 20.0  # a petrol car near 120 km/h
    assert summary["emission_class"] == "HBEFA3/PC_G_EU4"
    vehicles = pd.read_parquet(tmp_path / "vehicles.parquet").set_index("veh")
    held = vehicles.loc[ramp["tripinfo_id"]]  # every finished ramp trip: its fuel over its whole route
    assert (held["fuel_ml"] > 0).all() and (held["route_m"] > 700.0).all()


def test_the_emission_class_is_the_vtype_s_and_checked() -> None:
    scenario = load_scenario("2C", overrides=[("sumo.emission_class", "HBEFA4/PC_petrol_Euro-6ab")])
    assert 'emissionClass="HBEFA4/PC_petrol_Euro-6ab"' in vtype_xml(scenario, "main")
    for bad in ("HBEFA9/PC", "HBEFA3"):
        with pytest.raises(ConfigError, match=r"emission_class = .*allowed a SUMO emission class"):
            load_scenario("2C", overrides=[("sumo.emission_class", bad)])
