"""CoMC on the real SUMO and the real network: safety, coordination accuracy, outputs, fallback."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from comc_sim.cli import app
from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.comc.delays import PARTS
from comc_sim.controllers.comc.spacing import BANK_CYCLES
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.metrics import COMC_METRICS, HEADLINE_METRICS, SAFETY_METRICS, RunSummary
from comc_sim.sim.runner import simulate

pytestmark = pytest.mark.integration

HORIZON_S = 900.0
"""Long enough for about seven 2C cycles (I = 108 s) after the corridor has filled."""


@pytest.fixture(scope="module")
def run_2c(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, object], pd.DataFrame, Path]:
    out = tmp_path_factory.mktemp("comc-2c")
    sc = load_scenario("2C").with_duration(HORIZON_S)
    summary = simulate(sc, CONTROLLERS["comc-oracle"](sc, 3), 3, out)
    return summary, pd.read_parquet(out / "cycles.parquet"), out


def test_comc_2c_is_safe(run_2c: tuple[dict[str, object], pd.DataFrame, Path]) -> None:
    summary, _, _ = run_2c
    assert summary["collisions"] == 0
    assert summary["teleports"] == 0
    assert summary["emergency_brakes"] == 0
    assert summary["guard_interventions"] == 0


def test_comc_2c_coordination_accuracy(run_2c: tuple[dict[str, object], pd.DataFrame, Path]) -> None:
    summary, cycles, _ = run_2c
    done = cycles[cycles["phase"] == "finished"]
    assert len(done) >= 5
    plan = summary["plan"]
    assert isinstance(plan, dict)
    extra = load_scenario("2C").comc.extra_members
    assert done["platoon_size"].between(plan["n"], plan["n"] + extra).all()
    assert float(summary["arrival_error_s"]) < 1.0
    assert (done["leader_arrival_error_s"].abs() < 1.0).all()
    assert ((done["leader_speed_at_mp_kmh"] - plan["v_c_kmh"]).abs() < 2.0).all()
    assert ((done["mean_member_speed_at_mp_kmh"] - plan["v_c_kmh"]).abs() < 2.0).all()
    assert (done["max_headway_error_s"] < 0.2).all()
    assert ((done["facilitator_speed_at_sc_kmh"] - plan["v_c_kmh"]).abs() < 2.0).all()
    assert summary["merge_failures"] == 0 and (done["merge_failures"] == 0).all()
    positions = [float(x) for row in done["merge_positions_m"] for x in row.split(",")]
    assert all(0.0 <= x <= 240.0 for x in positions)  # every member merged on the acceleration lane


def test_comc_2c_platoon_and_f_hold_v_c_past_mp(run_2c: tuple[dict[str, object], pd.DataFrame, Path]) -> None:
    """From MP to near EM the merged members and F drive at v_C (W99 alone would brake them)."""
    summary, cycles, out = run_2c
    plan = summary["plan"]
    assert isinstance(plan, dict)
    done = cycles[cycles["phase"] == "finished"]
    traj = pd.read_parquet(out / "trajectories.parquet")
    section = traj[
        (traj["x_m"] >= 20.0) & (traj["x_m"] <= 300.0) & (traj["time_s"] <= done["release_s"].max() + 90)
    ]
    chain = section[(section["stream"] == "ramp") | section["veh"].isin(done["facilitator"])]
    error_kmh = (chain["speed_mps"] * 3.6 - plan["v_c_kmh"]).abs()
    assert len(chain) > 500
    assert float((error_kmh < 1.0).mean()) > 0.95


def test_comc_2c_cycles_respect_the_shockwave_policy(
    run_2c: tuple[dict[str, object], pd.DataFrame, Path],
) -> None:
    summary, cycles, _ = run_2c
    plan = summary["plan"]
    assert isinstance(plan, dict)
    releases = cycles["release_s"].dropna().to_numpy()  # F's passages of SC, released or called off
    t_sw = float(plan["t_sw_s"])
    policy = summary["shockwave_gap"]
    if policy == "strict":
        assert (releases[1:] - releases[:-1] >= t_sw - 1e-6).all()
    elif policy == "paper":  # T_sw apart on average: never more than one cycle ahead of that
        k = np.arange(len(releases))
        assert (releases - releases[0] >= (k - BANK_CYCLES) * t_sw - 1e-6).all()
    else:
        assert policy == "off"


DELAY_TOLERANCE_S = 0.25
"""The split is the controller's: it finds the section's ends by reading positions twice a second and
interpolating (under 0.01 s off at these speeds); SUMO's loops report whole 0.1 s steps (entry times
differ by up to 0.12 s). Two ends, so at most about 0.2 s apart; measured 0.02 s (2C, seed 3)."""


def test_comc_2c_ramp_delay_parts_add_up_to_the_measured_delay(
    run_2c: tuple[dict[str, object], pd.DataFrame, Path],
) -> None:
    summary, _, out = run_2c
    split = pd.read_parquet(out / "ramp_delays.parquet")
    vehicles = pd.read_parquet(out / "vehicles.parquet")
    # the split covers the measured section; the wait to enter the network is reported apart
    section = vehicles[["veh", "section_delay_s"]].rename(columns={"section_delay_s": "delay_s"})
    both = split.merge(section, on="veh", suffixes=("", "_measured"))
    both = both[both["delay_s_measured"].notna()]
    assert len(both) == summary["vehicles_completed_ramp"] > 50  # every ramp vehicle that left is split
    parts = both[[f"{p}_delay_s" for p in PARTS]]
    assert parts.notna().all().all()
    assert ((parts.sum(axis=1) - both["delay_s_measured"]).abs() < DELAY_TOLERANCE_S).all()
    assert float(summary["ramp_delay_parts_sum_s"]) == pytest.approx(  # type: ignore[arg-type]
        float(summary["ramp_section_delay_s"]), abs=DELAY_TOLERANCE_S  # type: ignore[arg-type]
    )
    assert (both["formation_delay_s"] >= 0).all()
    assert summary["model_ramp_delay_s"] == pytest.approx(
        summary["plan"]["sum_ramp_delay_veh_s"] / summary["plan"]["n"]  # type: ignore[index]
    )


def test_comc_2c_releases_only_vehicles_standing_at_sc(
    run_2c: tuple[dict[str, object], pd.DataFrame, Path],
) -> None:
    summary, cycles, _ = run_2c
    released = cycles[cycles["platoon_size"] > 0]
    assert (released["platoon_size"] <= released["standing_at_sc"]).all()
    assert int(summary["anticipated_cycles"]) >= 1  # type: ignore[call-overload]


def test_comc_run_writes_base_outputs_plus_cycles(
    run_2c: tuple[dict[str, object], pd.DataFrame, Path],
) -> None:
    summary, _, out = run_2c
    for name in (
        "vehicles.parquet", "trajectories.parquet", "cross_sections.parquet", "cycles.parquet",
        "ramp_delays.parquet",
    ):  # fmt: skip
        assert (out / name).exists()
    on_disk = json.loads((out / "summary.json").read_text())
    for key in ("cycles", "mean_platoon_size", "arrival_error_s", "merge_failures", "comc_active"):
        assert key in on_disk
    assert on_disk["comc_active"] is True and on_disk["controller"] == "comc-oracle"
    assert summary["vehicles_completed"] == on_disk["vehicles_completed"]


def test_infeasible_plan_runs_as_base_and_says_so(tmp_path: Path) -> None:
    sc = load_scenario("2C").with_duration(120.0).with_demand(1800.0, 1500.0)
    summary = simulate(sc, CONTROLLERS["comc-oracle"](sc, 1), 1, tmp_path)
    assert summary["comc_active"] is False
    assert "more than CoMC can serve" in str(summary["comc_inactive_reason"])
    assert summary["cycles"] == 0 and summary["vehicles_completed"] > 0


def test_cli_runs_comc(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app,
        [
            *("run", "1A", "--controller", "comc-oracle"),
            *("--duration", "200", "--out", str(tmp_path), "--no-progress"),
        ],
    )
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "summary.json").read_text())["controller"] == "comc-oracle"


def test_comc_summary_keys_are_the_declared_ones(
    run_2c: tuple[dict[str, object], pd.DataFrame, Path],
) -> None:
    """summary.json holds the typed schema's keys only, and every CoMC figure the report reads."""
    summary, _, _ = run_2c
    assert set(summary) <= set(RunSummary.__annotations__)
    assert set(COMC_METRICS) <= set(summary)
    assert set(HEADLINE_METRICS) | set(SAFETY_METRICS) <= set(summary)


def test_annotated_plots_of_a_comc_run(
    run_2c: tuple[dict[str, object], pd.DataFrame, Path], tmp_path: Path
) -> None:
    """The time-space diagram finds F, the platoons and the plan's positions; the contours draw."""
    from comc_sim.plots.runs import run_marks, run_title

    _, cycles, out = run_2c
    marks = run_marks(out)
    assert set(marks.positions_m) == {"SC", "WP", "MP", "EM"}
    assert marks.positions_m["SC"] == pytest.approx(-float(cycles["planned_d_m"].iloc[0]))
    assert marks.facilitators == set(cycles["facilitator"])
    released = cycles[cycles["platoon_size"] > 0]
    assert [len(p) for p in marks.platoons] == list(released["platoon_size"])
    assert run_title(out) == "2C CoMC calibrated seed 3"  # every run records its driver profile
    for cmd in (
        ["plot", "trajectories", str(out), "--window", "300", "600", "-o", str(tmp_path / "t.png")],
        ["plot", "trajectories", str(out), "--colour-by", "speed", "-o", str(tmp_path / "s.png")],
        ["plot", "contour", str(out), "--cell", "60", "100", "-o", str(tmp_path / "e.png")],
        ["plot", "contour", str(out), "--source", "loops", "-o", str(tmp_path / "l.png")],
    ):
        result = CliRunner().invoke(app, cmd)
        assert result.exit_code == 0, result.output
        assert Path(cmd[cmd.index("-o") + 1]).stat().st_size > 10_000
    bad = CliRunner().invoke(
        app, ["plot", "contour", str(out), "--source", "radar", "-o", str(tmp_path / "x.png")]
    )
    assert bad.exit_code == 2 and "allowed trajectories, loops" in bad.output
