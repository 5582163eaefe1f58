"""``comc plan --lanes N``: one lane prints what it always did, more lanes add the courtesy moves."""

from __future__ import annotations

import dataclasses
import json

import pytest
from typer.testing import CliRunner

from comc_sim.cli import app
from comc_sim.cli.plan_cmds import format_plan
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.planner.inputs import load_paper
from comc_sim.planner.model import plan_for

RUNNER = CliRunner()
PARAMS = dataclasses.replace(load_paper().params, ramp_m=CorridorGeometry().ramp_m)
"""Table III on the built-in corridor's ramp, as ``comc plan`` plans by default (constraint f)."""


@pytest.mark.parametrize(
    "args",
    [
        ["--main", "1800", "--ramp", "500"],
        ["--main", "1800", "--ramp", "1500"],
        ["--main", "1600", "--ramp", "300"],
    ],
)
def test_one_lane_output_is_byte_identical(args: list[str]) -> None:
    plain = RUNNER.invoke(app, ["plan", *args])
    main, ramp = float(args[1]), float(args[3])
    assert plain.stdout == format_plan(plan_for(PARAMS, main, ramp)) + "\n"
    for extra in (["--lanes", "1"], ["--lanes", "1", "--no-courtesy"]):
        again = RUNNER.invoke(app, ["plan", *extra, *args])
        assert (again.stdout.encode(), again.exit_code) == (plain.stdout.encode(), plain.exit_code)
    by_lane = RUNNER.invoke(app, ["plan", "--lane-flows", args[1], *args[2:]])
    assert by_lane.stdout.encode() == plain.stdout.encode()
    as_json = RUNNER.invoke(app, ["plan", "--lanes", "1", *args, "--json"])
    assert json.loads(as_json.stdout) == json.loads(json.dumps(plan_for(PARAMS, main, ramp).as_json()))


def test_two_lanes_make_an_infeasible_demand_feasible() -> None:
    """3600 veh/h on 2 lanes, ramp 700: one lane at 1800 cannot serve it; moving 609 veh/h left can.

    Not on the 700 m ramp, though: the merge lane's plan needs n = 23, a queue of 46 places.
    """
    stored = RUNNER.invoke(app, ["plan", "--lanes", "2", "--main", "3600", "--ramp", "700"])
    assert stored.exit_code == 2 and "does not fit on the 700 m ramp" in stored.stdout
    result = RUNNER.invoke(app, ["plan", "--lanes", "2", "--main", "3600", "--ramp", "700", "--no-storage"])
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert text.startswith("CoMC plan for 2 mainline lanes, ramp 700 veh/h (tabulated)")
    for needle in (
        "1800, 1800 veh/h",
        "608.7 veh/h",
        "1191, 2409 veh/h",
        "total delay D(c)",
        "merge lane (lane 0)",
    ):
        assert needle in text
    assert "  CoMC plan for mainline 1191 veh/h" in text and "platoon size n" in text
    off = RUNNER.invoke(
        app, ["plan", "--lanes", "2", "--main", "3600", "--ramp", "700", "--no-courtesy", "--no-storage"]
    )
    assert off.exit_code == 2 and "infeasible: ramp demand 700 veh/h" in off.stdout


def test_two_lanes_json() -> None:
    result = RUNNER.invoke(
        app, ["plan", "--lanes", "2", "--lane-flows", "2000,2200", "--ramp", "500", "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["n_lanes"] == 2 and data["lane_flows_vph"] == [2000, 2200]
    assert data["bound_by"] == "lane 1 share of capacity"
    assert data["courtesy_vph"] == pytest.approx(208.7, abs=0.05) == data["courtesy_bound_vph"]
    assert data["merge_lane"]["n"] == 15 and data["merge_lane"]["main_vph"] == pytest.approx(1791.3, abs=0.05)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (
            ["--lanes", "2", "--lane-flows", "1600,1700,1500"],
            "--lane-flows '1600,1700,1500': 3 flows for --lanes 2",
        ),
        (["--lane-flows", "1600,1700"], "--lane-flows '1600,1700': 2 flows for --lanes 1"),
        (["--lanes", "3", "--lane-flows", "1600,x,1"], "'x' is not a number; give 3 flows in veh/h"),
        (["--lanes", "5", "--main", "3000"], "--lanes 5: allowed whole numbers 1-4"),
        (["--lanes", "0", "--main", "3000"], "--lanes 0: allowed whole numbers 1-4"),
        (["--lanes", "2", "--main", "-100"], "--main -100 over 2 lanes: lane 0 = -50 veh/h is out of range"),
        (["--lanes", "2", "--lane-flows", "1600,3400"], "allowed [0, 3345) veh/h"),
        (["--lanes", "2", "--main", "3000", "--lane-flows", "1600,1600"], "(sum 3200) disagree"),
        (["--lanes", "2", "--table4"], "--table4 is the single-lane Table IV"),
    ],
)
def test_bad_lane_options_are_one_line_errors(args: list[str], needle: str) -> None:
    result = RUNNER.invoke(app, ["plan", *args, "--ramp", "400"])
    assert result.exit_code == 2
    assert needle in result.stderr and "Traceback" not in result.output
