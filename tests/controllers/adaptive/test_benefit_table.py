"""The activation rule's benefit table: a data file from the paper results, validated on load."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.config import ConfigError
from comc_sim.controllers.adaptive.activation import BENEFIT_COLUMNS, BenefitMap, load_benefit

REPO = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(REPO / "scripts"))
from adaptive_benefit import benefit_table, map_benefit_table  # noqa: E402

HEADER = ",".join(BENEFIT_COLUMNS)
GRID = [  # name, main, ramp, base, comc
    ("1A", 1600, 300, 5.0, 10.0),
    ("1B", 1600, 500, 9.0, 15.0),
    ("2A", 1800, 300, 14.0, 11.0),
    ("2C", 1800, 500, 263.0, 27.0),
]


def write(tmp_path: Path, rows: list[str]) -> Path:
    path = tmp_path / "benefit.csv"
    path.write_text("\n".join([HEADER, *rows]) + "\n")
    return path


def rows(grid: list[tuple[str, int, int, float, float]] = GRID) -> list[str]:
    return [f"{n},{m},{r},{b},{c},{b - c}" for n, m, r, b, c in grid]


def test_the_builtin_table_is_the_paper_results() -> None:
    """The shipped file is base - comc-oracle of results/paper/table6_delay.csv (to 1 ms) and the script's."""
    table = load_benefit()
    paper = pd.read_csv(REPO / "results" / "paper" / "table6_delay.csv").set_index(["scenario", "controller"])
    delay = paper["overall_delay_s"]
    assert table.main_vph == (1600.0, 1800.0)
    assert table.ramp_vph == (300.0, 400.0, 500.0)
    expected_2c = delay[("2C", "base")] - delay[("2C", "comc-oracle")]
    assert table.at(1800, 500) == pytest.approx(expected_2c, abs=2e-3)  # 236.26 s
    expected_1a = delay[("1A", "base")] - delay[("1A", "comc-oracle")]
    assert table.at(1600, 300) == pytest.approx(expected_1a, abs=2e-3)  # -5.26 s
    assert benefit_table(paper.reset_index()).equals(pd.read_csv(REPO / "scenarios/adaptive/benefit.csv"))


def test_the_map_is_bilinear_and_held_at_the_edges(tmp_path: Path) -> None:
    table = load_benefit(write(tmp_path, rows()))
    assert table.at(1600, 300) == pytest.approx(-5.0)
    assert table.at(1700, 400) == pytest.approx((-5.0 - 6.0 + 3.0 + 236.0) / 4)  # 57.0 s
    assert table.at(1650, 300) == pytest.approx(-5.0 + 0.25 * 8.0)
    assert table.at(1000, 100) == pytest.approx(-5.0)
    assert table.at(3000, 900) == pytest.approx(236.0)


def test_a_map_is_plain_data() -> None:
    table = BenefitMap((1.0, 2.0), (1.0, 2.0), ((0.0, 1.0), (2.0, 3.0)))
    assert table.at(1.5, 1.5) == pytest.approx(1.5)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda r: [r[0], "1A,1600,400,x,10,0", *r[2:]], r"row 3: base_delay_s = 'x'; allowed \[0, 3600\] s"),
        (lambda r: ["1A,-5,300,5,10,-5", *r[1:]], r"row 2: main_vph = '-5'; allowed \[1, 10000\] veh/h"),
        (lambda r: ["1A,1600,300,5.0,10.0,4.0", *r[1:]], "row 2: benefit_s = 4 s is not base_delay_s - comc"),
        (lambda r: [*r, r[0]], "row 6: main_vph = 1600, ramp_vph = 300 appears twice"),
        (lambda r: r[:3], r"full grid of at least 2 x 2; missing \[\(1800.0, 500.0\)\]"),
        (lambda r: r[:2], "full grid of at least 2 x 2"),
    ],
)
def test_a_bad_table_names_the_file_row_key_and_range(tmp_path: Path, edit: object, message: str) -> None:
    path = write(tmp_path, edit(rows()))  # type: ignore[operator]
    with pytest.raises(ConfigError, match=message) as err:
        load_benefit(path)
    assert str(path) in str(err.value)


def test_a_missing_file_or_wrong_columns_is_named(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read the benefit table"):
        load_benefit(tmp_path / "none.csv")
    path = tmp_path / "cols.csv"
    path.write_text("scenario,main_vph,ramp_vph,benefit_s\n1A,1600,300,-5\n")
    with pytest.raises(ConfigError, match=r"columns \['scenario', 'main_vph', 'ramp_vph', 'benefit_s'\]"):
        load_benefit(path)


def test_a_multilane_table_is_made_from_a_map_with_no_benefit_where_comc_stalls_or_has_no_plan(
    tmp_path: Path,
) -> None:
    cells = pd.DataFrame(
        [  # behaviour, variant, main, ramp, base, comc, feasible, stalls
            ("calibrated", "courtesy=true", 3200.0, 300.0, 2.0, 5.0, True, False),
            ("calibrated", "courtesy=true", 3200.0, 700.0, 9.0, 3.0, True, True),
            ("calibrated", "courtesy=true", 4400.0, 300.0, 10.0, 4.0, True, False),
            ("calibrated", "courtesy=true", 4400.0, 700.0, 60.0, 60.5, False, False),
            ("calibrated", "courtesy=false", 3200.0, 300.0, 2.0, 7.0, True, False),
        ],
        columns=["behaviour", "variant", "main_vph", "ramp_vph", "base_overall_delay_s",
                 "comc_overall_delay_s", "plan_feasible", "comc_stalls"],
    )  # fmt: skip
    table = map_benefit_table(cells, "calibrated", "courtesy=true")
    assert list(table["scenario"]) == ["m3200-r300", "m3200-r700", "m4400-r300", "m4400-r700"]
    assert list(table["benefit_s"]) == [-3.0, 0.0, 6.0, 0.0]
    path = tmp_path / "benefit-2L.csv"
    table.to_csv(path, index=False)
    assert load_benefit(path).at(3800.0, 300.0) == pytest.approx(1.5)
    with pytest.raises(SystemExit, match="no map cells of behaviour 'calibrated' and variant 'x'"):
        map_benefit_table(cells, "calibrated", "x")


def test_the_table_over_virtual_platoon_is_the_strategies_results() -> None:
    """The shipped benefit-virtual-platoon.csv is virtual-platoon - comc-oracle of results/strategies."""
    comparison = pd.read_csv(REPO / "results" / "strategies" / "comparison.csv")
    shipped = REPO / "scenarios" / "adaptive" / "benefit-virtual-platoon.csv"
    table = load_benefit(against="virtual-platoon")
    delay = comparison.set_index(["scenario", "controller"])["overall_delay_s"]
    expected_2c = delay[("2C", "virtual-platoon")] - delay[("2C", "comc-oracle")]
    assert table.at(1800, 500) == pytest.approx(expected_2c, abs=2e-3)
    assert benefit_table(comparison, against="virtual-platoon").equals(pd.read_csv(shipped))


def test_a_table_over_a_strategy_names_its_delay_column(tmp_path: Path) -> None:
    path = write(tmp_path, rows())  # base_delay_s: not a table over virtual-platoon
    with pytest.raises(ConfigError, match=r"expected \[.*'virtual-platoon_delay_s', 'comc_delay_s'"):
        load_benefit(path, against="virtual-platoon")
    with pytest.raises(ConfigError, match=r"no benefit table over .platoon.*compare_with = .base."):
        load_benefit(against="platoon")
