"""Unit tier: TOML loading names the file, the key and the allowed range."""

from __future__ import annotations

from pathlib import Path

import pytest

from comc_sim.config import ConfigError, read_toml
from comc_sim.planner.inputs import load_paper, parse_params

GOOD = (Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml").read_text()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def test_unknown_key_names_file_table_and_key(tmp_path: Path) -> None:
    path = write(tmp_path, GOOD.replace("v_o_kmh = 120.0", "v_o_kmh = 120.0\nv_0_kmh = 110.0"))
    with pytest.raises(ConfigError) as err:
        load_paper(path)
    message = str(err.value)
    assert str(path) in message and "[planner]" in message and "'v_0_kmh'" in message
    assert "v_o_kmh" in message  # the allowed keys are listed


def test_out_of_range_value_names_key_and_range(tmp_path: Path) -> None:
    path = write(tmp_path, GOOD.replace("b_mps2 = 2.75", "b_mps2 = -1.0"))
    with pytest.raises(ConfigError, match=r"b_mps2: -1.0 is out of range; allowed \(0.0, 10.0\] m/s\^2"):
        load_paper(path)


def test_v_crit_not_below_v_o(tmp_path: Path) -> None:
    path = write(tmp_path, GOOD.replace("v_crit_kmh = 75.0", "v_crit_kmh = 120.0"))
    with pytest.raises(ConfigError, match=r"v_crit_kmh = 120\.0 must be below v_o_kmh = 120\.0"):
        load_paper(path)


def test_wrong_type(tmp_path: Path) -> None:
    path = write(tmp_path, GOOD.replace("cc1_s = 0.9", 'cc1_s = "0.9"'))
    with pytest.raises(ConfigError, match=r"\[vehicle\]\.cc1_s: expected a number"):
        load_paper(path)


def test_negative_demand_in_table4(tmp_path: Path) -> None:
    path = write(tmp_path, GOOD.replace("ramp_vph = 500", "ramp_vph = -500", 1))
    with pytest.raises(ConfigError, match=r"\[table4.1C\]\.ramp_vph: -500.0 is out of range"):
        load_paper(path)


def test_syntax_error_names_file(tmp_path: Path) -> None:
    path = write(tmp_path, "[planner\nv_o_kmh = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        read_toml(path)


def test_partial_file_takes_table_iii_defaults(tmp_path: Path) -> None:
    path = write(tmp_path, "[planner]\nv_crit_kmh = 70.0\n")
    params = parse_params(read_toml(path), str(path))
    assert params.v_crit == pytest.approx(70 / 3.6)
    assert params.cc0 == 1.5
