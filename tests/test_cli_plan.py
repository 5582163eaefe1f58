"""The ``comc plan`` and planner-plot commands, through the real console entry point."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from comc_sim.cli import app

RUNNER = CliRunner()


def test_plan_json_has_the_promised_keys() -> None:
    result = RUNNER.invoke(app, ["plan", "--main", "1800", "--ramp", "500", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    for key in ("feasible", "n", "v_c_kmh", "d_m", "a_mps2", "wait_position_m", "delay_veh_s_per_h"):
        assert key in data
    assert data["feasible"] is True and data["n"] == 15


def test_plan_text_lists_the_execution_quantities() -> None:
    result = RUNNER.invoke(app, ["plan", "--main", "1600", "--ramp", "300"])
    assert result.exit_code == 0
    for label in ("platoon size n", "waiting position S", "G_create", "binding constraints", "T_sw"):
        assert label in result.stdout


def test_infeasible_plan_exits_2_with_reason() -> None:
    result = RUNNER.invoke(app, ["plan", "--main", "1800", "--ramp", "1500", "--json"])
    assert result.exit_code == 2
    data = json.loads(result.stdout)
    assert data["feasible"] is False and "more than CoMC can serve" in data["reason"]


def test_bad_input_is_one_line_not_a_traceback() -> None:
    result = RUNNER.invoke(app, ["plan", "--main", "-1", "--ramp", "300"])
    assert result.exit_code == 2
    assert "mainline flow must be positive" in result.stderr
    assert "Traceback" not in result.output


def test_unknown_variant() -> None:
    result = RUNNER.invoke(app, ["plan", "--main", "1800", "--ramp", "300", "--variant", "typo"])
    assert result.exit_code == 2 and "allowed: tabulated, printed" in result.stderr


def test_bad_params_file_names_file_and_key(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text("[planner]\nspeed = 3\n")
    result = RUNNER.invoke(app, ["plan", "--main", "1800", "--ramp", "300", "--params", str(path)])
    assert result.exit_code == 2 and str(path) in result.stderr and "'speed'" in result.stderr


def test_table4_lists_six_scenarios() -> None:
    result = RUNNER.invoke(app, ["plan", "--table4"])
    assert result.exit_code == 0
    lines = [line for line in result.stdout.splitlines() if line[:2] in ("1A", "1B", "1C", "2A", "2B", "2C")]
    assert len(lines) == 6 and "15    15" in lines[-1]


def test_planner_plots_write_images(tmp_path: Path) -> None:
    for args in (["plot", "vc-curve", "--main", "1800", "--ramp", "500"], ["plot", "capacity"]):
        out = tmp_path / f"{args[1]}.png"
        result = RUNNER.invoke(app, [*args, "-o", str(out)])
        assert result.exit_code == 0, result.output
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_plan_says_where_the_ramps_storage_binds_and_what_it_costs() -> None:
    binds = RUNNER.invoke(app, ["plan", "--main", "2200", "--ramp", "400"])
    assert binds.exit_code == 0 and "f: ramp storage" in binds.stdout
    said = "ramp storage (f) binds: the optimum without it, n = 14, needs 28 places and the ramp has 26.3"
    assert said in binds.stdout
    assert "(+187 veh s/h, +0.4 %)" in binds.stdout
    as_json = json.loads(RUNNER.invoke(app, ["plan", "--main", "2200", "--ramp", "400", "--json"]).stdout)
    assert as_json["without_storage"]["delay_veh_s_per_h"] < as_json["delay_veh_s_per_h"]
    stall = RUNNER.invoke(app, ["plan", "--main", "2000", "--ramp", "500"])
    assert stall.exit_code == 2 and "does not fit on the 700 m ramp" in stall.stdout
    assert RUNNER.invoke(app, ["plan", "--main", "2000", "--ramp", "500", "--no-storage"]).exit_code == 0
    longer = RUNNER.invoke(app, ["plan", "--main", "2000", "--ramp", "500", "--ramp-m", "1200"])
    assert longer.exit_code == 0 and "ramp storage" not in longer.stdout.split("binding constraints")[1]
    bad = RUNNER.invoke(app, ["plan", "--main", "2000", "--ramp", "500", "--ramp-m", "0"])
    assert bad.exit_code == 2 and "--ramp-m 0: allowed (0, 10000] m" in bad.output
