"""Every bad input is a one-line error naming the file, key or value, and nothing is written.

A catalogue of mistakes a user makes, across every command. Each case runs the command in a fresh
working folder holding the fixtures below and asserts: a non-zero exit, no traceback, exactly one
``error:`` line on stderr that names what was wrong, and no file or folder created or changed
(the working folder and the committed ``networks/`` are snapshot before and after).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from comc_sim.cli import app
from comc_sim.corridor.network import default_network_dir
from comc_sim.planner.inputs import builtin_scenario_dir

RUNNER = CliRunner()
COMC = str(Path(sys.executable).parent / "comc")
DEFAULTS = builtin_scenario_dir() / "defaults.toml"
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


FLOWS = "main_vph = 1800.0\nramp_vph = 500.0\n"


def scenario(body: str, demand: str = FLOWS) -> str:
    """A scenario file extending the shipped defaults, with ``body`` added."""
    return f'extends = "{DEFAULTS}"\n{body}\n[demand]\n{demand}'


TEXT_FILES = {
    "inputs/syntax.toml": "[demand\nmain_vph = ",
    "inputs/nan_w99.toml": scenario("[w99]\ncc2_m = nan"),
    "inputs/inf_main.toml": scenario("", "main_vph = inf\nramp_vph = 500.0\n"),
    "inputs/nan_ramp.toml": scenario("", "main_vph = 1800.0\nramp_vph = nan\n"),
    "inputs/unknown_key.toml": scenario("[run]\nduraton_s = 10.0"),
    "inputs/bad_type.toml": scenario('[run]\nduration_s = "long"'),
    "inputs/neg_ramp.toml": scenario("[network]\nramp_m = -5.0"),
    "inputs/nan_upstream.toml": scenario("[network]\nupstream_m = nan"),
    "inputs/alinea_reserve.toml": scenario("[alinea]\nqueue_reserve_m = 600.0"),
    "inputs/alinea_old_key.toml": scenario("[alinea]\nqueue_override_m = 150.0"),
    "inputs/extends_missing.toml": 'extends = "nowhere.toml"\n[demand]\nmain_vph = 1.0\nramp_vph = 1.0\n',
    "inputs/extends_folder.toml": 'extends = "folder.toml"\n[demand]\nmain_vph = 1.0\nramp_vph = 1.0\n',
    "inputs/no_demand.toml": f'extends = "{DEFAULTS}"\n',
    "inputs/nan_planner.toml": "[planner]\nv_o_kmh = nan\n",
    "inputs/inf_cc1.toml": "[vehicle]\ncc1_s = inf\n",
    "inputs/profile_start.toml": scenario("", FLOWS + "main_profile = [[10.0, 1600.0]]\n"),
    "inputs/profile_order.toml": scenario(
        "", FLOWS + "ramp_profile = [[0.0, 300.0], [3600.0, 500.0], [1800.0, 1.0]]\n"
    ),
    "inputs/profile_flow.toml": scenario("", FLOWS + "main_profile = [[0.0, 6000.0]]\n"),
    "inputs/profile_shape.toml": scenario("", FLOWS + "main_profile = [[0.0, 1.0, 5.0]]\n"),
    "inputs/profile_type.toml": scenario("", FLOWS + 'ramp_profile = [[0.0, "x"]]\n'),
    "inputs/adaptive_hysteresis.toml": scenario("[adaptive]\non_benefit_s = 1.0\noff_benefit_s = 5.0"),
    "inputs/adaptive_window.toml": scenario("[adaptive]\nloop_period_s = 120.0\nplan_window_s = 60.0"),
    "specs/ok.toml": 'scenarios = ["1A"]\ncontrollers = ["base"]\nseeds = 1\nduration_s = 10.0\n',
    "specs/unknown_scenario.toml": 'scenarios = ["1A", "XY"]\n',
    "specs/unknown_controller.toml": 'scenarios = ["1A"]\ncontrollers = ["bse"]\n',
    "specs/nan_duration.toml": 'scenarios = ["1A"]\nduration_s = nan\n',
    "specs/inf_duration.toml": 'scenarios = ["1A"]\nduration_s = inf\n',
    "specs/long_duration.toml": 'scenarios = ["1A"]\nduration_s = 1e6\n',
    "specs/short_duration.toml": 'scenarios = ["1A"]\nduration_s = 0.01\n',
    "specs/zero_seeds.toml": 'scenarios = ["1A"]\nseeds = 0\n',
    "specs/repeated_seeds.toml": 'scenarios = ["1A"]\nseeds = [3, 3]\n',
    "specs/no_scenarios.toml": 'controllers = ["base"]\n',
    "specs/bad_scenario_file.toml": 'scenarios = ["../inputs/nan_w99.toml"]\n',
    "specs/keep_raw_text.toml": 'scenarios = ["1A"]\nkeep_raw = "yes"\n',
    "specs/huge_seed.toml": 'scenarios = ["1A"]\nseeds = [1, 4294967296]\n',
    "taken.txt": "a regular file where a folder is expected\n",
}
"""Text fixtures: path relative to the working folder -> content."""


def make_fixtures(root: Path) -> None:
    """Write every fixture (text files, binary files, folders, fake runs and batches) under ``root``."""
    for rel, text in TEXT_FILES.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    (root / "inputs" / "folder.toml").mkdir()
    (root / "inputs" / "binary.toml").write_bytes(bytes(range(256)) * 4)
    (root / "inputs" / "latin1.toml").write_bytes('name = "Düsseldorf"\n'.encode("latin-1"))
    (root / "specs" / "folder.toml").mkdir()
    (root / "specs" / "binary.toml").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200))
    (root / "pic.png").mkdir()
    make_run(root / "run_ok")
    make_run(root / "run_corrupt_summary")
    (root / "run_corrupt_summary" / "summary.json").write_text('{"scenario": "2C", "se')
    make_run(root / "run_bad_traj")
    (root / "run_bad_traj" / "trajectories.parquet").write_bytes(b"PAR1 this is not parquet PAR1")
    make_run(root / "run_truncated_traj")
    whole = (root / "run_truncated_traj" / "trajectories.parquet").read_bytes()
    (root / "run_truncated_traj" / "trajectories.parquet").write_bytes(whole[: len(whole) // 2])
    make_run(root / "run_no_traj")
    (root / "run_no_traj" / "trajectories.parquet").unlink()
    make_run(root / "run_bad_cs")
    (root / "run_bad_cs" / "cross_sections.parquet").write_bytes(b"\x00" * 64)
    (root / "batch_empty").mkdir()
    make_run(root / "batch_corrupt" / "runs" / "2C-base-s1")
    (root / "batch_corrupt" / "runs" / "2C-base-s1" / "summary.json").write_text('{"scenario": ')
    make_run(root / "batch_list" / "runs" / "2C-base-s1")
    (root / "batch_list" / "runs" / "2C-base-s1" / "summary.json").write_text("[1, 2]")
    make_run(root / "batch_bad_task" / "runs" / "2C-base-s1")
    (root / "batch_bad_task" / "runs" / "2C-base-s1" / "task.json").write_bytes(b"\xff\xfe{")
    make_run(root / "batch_bad_table" / "runs" / "2C-base-s1")
    (root / "batch_bad_table" / "runs" / "2C-base-s1" / "trajectories.parquet").write_text("truncated")
    if not IS_ROOT:
        (root / "readonly").mkdir()
        (root / "readonly").chmod(0o555)


def make_run(folder: Path) -> None:
    """A finished run folder with small, valid tables (600 s of two vehicles)."""
    folder.mkdir(parents=True)
    times = [float(t) for t in range(0, 600, 10)]
    traj = pd.DataFrame(
        {
            "time_s": times * 2,
            "veh": ["main.0"] * len(times) + ["ramp.0"] * len(times),
            "stream": ["main"] * len(times) + ["ramp"] * len(times),
            "x_m": [-1000.0 + 2 * t for t in times] * 2,
            "speed_mps": [30.0] * (2 * len(times)),
        }
    )
    traj.to_parquet(folder / "trajectories.parquet", index=False)
    cs = pd.DataFrame(
        {"begin_s": [0.0, 0.0, 300.0, 300.0], "dist_m": [500.0, 600.0] * 2, "speed_kmh": [100.0] * 4}
    )
    cs.to_parquet(folder / "cross_sections.parquet", index=False)
    (folder / "summary.json").write_text('{"scenario": "2C", "seed": 1, "duration_s": 600.0}\n')
    (folder / "task.json").write_text('{"scenario": "2C", "controller": "base", "seed": 1}\n')


@dataclass(frozen=True)
class Bad:
    """A bad command line and what its one-line error must name."""

    argv: tuple[str, ...]
    names: tuple[str, ...]
    """Substrings the error line must contain (the file, key or value, and what is allowed)."""
    not_named: tuple[str, ...] = ()
    """Substrings the error line must not contain."""


def bad(*argv: str, names: str | tuple[str, ...], not_named: tuple[str, ...] = ()) -> Bad:
    return Bad(tuple(argv), (names,) if isinstance(names, str) else names, not_named)


RUN_PLOTS = ("plot", "trajectories", "run_ok")
CATALOGUE: dict[str, Bad] = {
    # ---- comc run: scenario files that are not TOML text, or not valid scenarios
    "run-scenario-is-a-folder": bad("run", "inputs/folder.toml", names=("folder.toml", "is a folder")),
    "run-scenario-is-binary": bad("run", "inputs/binary.toml", names=("binary.toml", "not UTF-8")),
    "run-scenario-not-utf8": bad("run", "inputs/latin1.toml", names=("latin1.toml", "not UTF-8")),
    "run-scenario-toml-syntax": bad("run", "inputs/syntax.toml", names=("syntax.toml", "not valid TOML")),
    "run-scenario-missing": bad("run", "inputs/missing.toml", names=("missing.toml", "not found")),
    "run-unknown-builtin": bad(
        "run",
        "2D",
        names=("2D", "built-in: 1A, 1B, 1C, 2A, 2B, 2C"),
        not_named=("batch", "defaults", "paper"),
    ),
    "run-nan-w99": bad("run", "inputs/nan_w99.toml", names=("nan_w99.toml", "cc2_m", "nan", "[0.0, 50.0] m")),
    "run-inf-flow": bad("run", "inputs/inf_main.toml", names=("main_vph", "inf", "veh/h")),
    "run-nan-flow": bad("run", "inputs/nan_ramp.toml", names=("ramp_vph", "nan")),
    "run-unknown-key": bad("run", "inputs/unknown_key.toml", names=("unknown_key.toml", "duraton_s")),
    "run-wrong-type": bad("run", "inputs/bad_type.toml", names=("duration_s", "'long'")),
    "run-out-of-range": bad("run", "inputs/neg_ramp.toml", names=("ramp_m", "-5.0", "[50.0, 5000.0] m")),
    "run-alinea-no-storage": bad(
        "run", "inputs/alinea_reserve.toml", "--controller", "alinea",
        names=("alinea_reserve.toml", "queue_reserve_m = 600", "queue_reserve_m <= ramp_m - 10"),
    ),
    "run-alinea-old-key": bad(
        "run", "inputs/alinea_old_key.toml",
        names=("alinea_old_key.toml", "queue_override_m", "queue_reserve_m"),
    ),
    "run-extends-missing": bad("run", "inputs/extends_missing.toml", names="nowhere.toml"),
    "run-extends-folder": bad("run", "inputs/extends_folder.toml", names=("folder.toml", "is a folder")),
    "run-no-demand": bad("run", "inputs/no_demand.toml", names=("no_demand.toml", "[demand]")),
    # ---- comc run: time-varying demand and the adaptive controller's settings
    "run-profile-late-start": bad(
        "run", "inputs/profile_start.toml", names=("profile_start.toml", "main_profile[0]", "10", "0 s")
    ),
    "run-profile-unordered": bad(
        "run", "inputs/profile_order.toml", names=("ramp_profile[2]", "1800", "(3600, 86400] s")
    ),
    "run-profile-flow-range": bad(
        "run", "inputs/profile_flow.toml", names=("main_profile[0]", "6000", "[0.0, 5000] veh/h")
    ),
    "run-profile-shape": bad("run", "inputs/profile_shape.toml", names=("main_profile[0]", "two numbers")),
    "run-profile-type": bad(
        "run", "inputs/profile_type.toml", names=("ramp_profile[0][1]", "'x'", "a number")
    ),
    "run-adaptive-hysteresis": bad(
        "run",
        "inputs/adaptive_hysteresis.toml",
        names=("[adaptive]", "off_benefit_s = 5", "on_benefit_s = 1"),
    ),
    "run-adaptive-window": bad(
        "run",
        "inputs/adaptive_window.toml",
        names=("[adaptive]", "plan_window_s = 60", "loop_period_s = 120"),
    ),
    # ---- comc run: options against the same limits as the file keys
    "run-duration-nan": bad(
        "run", "2C", "--duration", "nan", names=("--duration", "nan", "(0.0, 86400.0] s")
    ),
    "run-duration-inf": bad("run", "2C", "--duration", "inf", names=("--duration", "inf")),
    "run-duration-negative": bad("run", "2C", "--duration", "-5", names=("--duration", "-5")),
    "run-duration-zero": bad("run", "2C", "--duration", "0", names=("--duration", "0.0", "(0.0, 86400.0]")),
    "run-duration-above-max": bad("run", "2C", "--duration", "100000", names=("100000", "86400")),
    "run-duration-below-a-step": bad(
        "run", "2C", "--duration", "0.01", names=("0.01", "step_length_s = 0.1")
    ),
    "run-seed-negative": bad("run", "2C", "--seed", "-1", names=("--seed -1", "[0, 2147483647]")),
    "run-seed-too-large": bad("run", "2C", "--seed", "4294967296", names="--seed 4294967296"),
    "run-unknown-controller": bad("run", "2C", "--controller", "nope", names=("'nope'", "base, comc")),
    "run-out-is-a-file": bad("run", "2C", "--out", "taken.txt", names=("taken.txt", "existing file")),
    "run-out-under-a-file": bad("run", "2C", "--out", "taken.txt/run", names=("taken.txt", "is a file")),
    # ---- comc network build
    "network-scenario-binary": bad(
        "network", "build", "inputs/binary.toml", "--out", "net", names="binary.toml"
    ),
    "network-nan-length": bad(
        "network", "build", "inputs/nan_upstream.toml", "--out", "net", names=("upstream_m", "nan")
    ),
    "network-unknown-scenario": bad("network", "build", "2D", "--out", "net", names="2D"),
    "network-out-is-a-file": bad("network", "build", "2C", "--out", "taken.txt", names="taken.txt"),
    # ---- comc batch: specs that are not TOML text or not valid specs; refused before a batch folder
    "batch-spec-folder": bad("batch", "specs/folder.toml", names=("folder.toml", "is a folder")),
    "batch-spec-binary": bad("batch", "specs/binary.toml", names=("binary.toml", "not UTF-8")),
    "batch-spec-missing": bad("batch", "specs/missing.toml", names=("missing.toml", "not found")),
    "batch-unknown-scenario": bad(
        "batch", "specs/unknown_scenario.toml", names=("unknown_scenario.toml", "'XY'", "built-in: 1A")
    ),
    "batch-unknown-controller": bad("batch", "specs/unknown_controller.toml", names=("controllers", "'bse'")),
    "batch-nan-duration": bad("batch", "specs/nan_duration.toml", names=("duration_s", "nan")),
    "batch-inf-duration": bad("batch", "specs/inf_duration.toml", names=("duration_s", "inf")),
    "batch-duration-above-max": bad("batch", "specs/long_duration.toml", names=("duration_s", "1000000.0")),
    "batch-duration-below-a-step": bad(
        "batch", "specs/short_duration.toml", names=("duration_s = 0.01", "step")
    ),
    "batch-zero-seeds": bad("batch", "specs/zero_seeds.toml", names=("zero_seeds.toml", "seeds = 0")),
    "batch-repeated-seeds": bad("batch", "specs/repeated_seeds.toml", names=("seeds repeat", "[3, 3]")),
    "batch-no-scenarios": bad("batch", "specs/no_scenarios.toml", names=("no_scenarios.toml", "scenarios")),
    "batch-invalid-scenario-file": bad(
        "batch", "specs/bad_scenario_file.toml", names=("nan_w99.toml", "cc2_m")
    ),
    "batch-keep-raw-text": bad("batch", "specs/keep_raw_text.toml", names=("keep_raw", "'yes'")),
    "batch-jobs-zero": bad("batch", "specs/ok.toml", "--jobs", "0", names="--jobs 0"),
    "batch-jobs-negative": bad("batch", "specs/ok.toml", "--jobs", "-2", names="--jobs -2"),
    "batch-out-is-a-file": bad(
        "batch", "specs/ok.toml", "--out", "taken.txt", names=("taken.txt", "existing file")
    ),
    "batch-unreachable-scheduler": bad(
        "batch",
        "specs/ok.toml",
        "--scheduler",
        "tcp://127.0.0.1:9",
        names=("tcp://127.0.0.1:9", "within 5 s"),
    ),
    "batch-scheduler-not-an-address": bad(
        "batch",
        "specs/ok.toml",
        "--scheduler",
        "localhost",
        names=("--scheduler localhost", "tcp://HOST:PORT"),
    ),
    "batch-seed-too-large": bad("batch", "specs/huge_seed.toml", names=("huge_seed.toml", "4294967296")),
    # ---- comc reproduce
    "reproduce-jobs-zero": bad("reproduce", "--quick", "--jobs", "0", names="--jobs 0"),
    "reproduce-jobs-negative": bad("reproduce", "--jobs", "-1", names="--jobs -1"),
    "reproduce-out-is-a-file": bad("reproduce", "--quick", "--out", "taken.txt", names="taken.txt"),
    "reproduce-out-under-a-file": bad("reproduce", "--quick", "--out", "taken.txt/b", names="taken.txt"),
    # ---- comc report: earlier outputs missing, truncated or corrupt
    "report-missing-folder": bad("report", "nowhere", names="nowhere"),
    "report-on-a-file": bad("report", "taken.txt", names="taken.txt"),
    "report-empty-batch": bad("report", "batch_empty", names=("batch_empty", "no completed runs")),
    "report-truncated-summary": bad("report", "batch_corrupt", names=("summary.json", "not valid JSON")),
    "report-summary-not-an-object": bad("report", "batch_list", names=("summary.json", "JSON object")),
    "report-corrupt-task": bad("report", "batch_bad_task", names=("task.json", "not UTF-8")),
    "report-corrupt-table": bad("report", "batch_bad_table", names=("trajectories.parquet", "Parquet")),
    # ---- comc plot trajectories / contour
    "plot-missing-run": bad("plot", "trajectories", "nowhere", "-o", "t.png", names="nowhere"),
    "plot-unsupported-format": bad(*RUN_PLOTS, "-o", "t.xyz", names=("t.xyz", ".xyz", ".png")),
    "plot-no-extension": bad(*RUN_PLOTS, "-o", "t", names=("-o t", "no extension")),
    "plot-out-is-a-folder": bad(*RUN_PLOTS, "-o", "pic.png", names=("pic.png", "existing folder")),
    "plot-out-in-missing-folder": bad(*RUN_PLOTS, "-o", "figs/t.png", names=("figs", "does not exist")),
    "plot-window-after-run": bad(
        *RUN_PLOTS, "-o", "t.png", "--window", "9000", "9300", names=("9000", "0-590 s")
    ),
    "plot-window-before-run": bad(
        *RUN_PLOTS, "-o", "t.png", "--window", "-900", "-600", names=("-900", "outside")
    ),
    "plot-window-reversed": bad(*RUN_PLOTS, "-o", "t.png", "--window", "50", "10", names="END must be after"),
    "plot-window-nan": bad(*RUN_PLOTS, "-o", "t.png", "--window", "nan", "100", names=("--window", "nan")),
    "plot-corrupt-summary": bad(
        "plot", "trajectories", "run_corrupt_summary", "-o", "t.png", names=("summary.json", "not valid JSON")
    ),
    "plot-corrupt-table": bad(
        "plot", "trajectories", "run_bad_traj", "-o", "t.png", names="trajectories.parquet"
    ),
    "plot-truncated-table": bad(
        "plot", "trajectories", "run_truncated_traj", "-o", "t.png", names="trajectories.parquet"
    ),
    "plot-missing-table": bad(
        "plot", "trajectories", "run_no_traj", "-o", "t.png", names=("trajectories.parquet", "not found")
    ),
    "contour-corrupt-table": bad(
        "plot", "contour", "run_bad_cs", "--source", "loops", "-o", "c.png", names="cross_sections.parquet"
    ),
    "contour-missing-config": bad(
        "plot", "contour", "run_ok", "-o", "c.png", names=("config.json", "not found")
    ),
    "contour-unknown-source": bad(
        "plot", "contour", "run_ok", "--source", "radar", "-o", "c.png", names="radar"
    ),
    "contour-bad-cell": bad(
        "plot", "contour", "run_ok", "--cell", "0", "50", "-o", "c.png", names="--cell 0 50"
    ),
    "trajectories-unknown-colour": bad(*RUN_PLOTS, "--colour-by", "mood", "-o", "t.png", names="mood"),
    "contour-unsupported-format": bad("plot", "contour", "run_ok", "-o", "c.gif", names=".gif"),
    # ---- comc plan and the planner plots
    "plan-main-nan": bad("plan", "--main", "nan", "--ramp", "500", names=("--main", "nan")),
    "plan-ramp-inf": bad("plan", "--main", "1800", "--ramp", "inf", names=("--ramp", "inf")),
    "plan-main-negative": bad("plan", "--main", "-100", "--ramp", "500", names=("-100", "allowed")),
    "plan-params-folder": bad("plan", "--table4", "--params", "inputs/folder.toml", names="folder.toml"),
    "plan-params-not-utf8": bad("plan", "--table4", "--params", "inputs/latin1.toml", names="latin1.toml"),
    "plan-params-nan": bad(
        "plan",
        "--main",
        "1800",
        "--ramp",
        "500",
        "--params",
        "inputs/nan_planner.toml",
        names=("v_o_kmh", "nan"),
    ),
    "plan-params-inf": bad("plan", "--table4", "--params", "inputs/inf_cc1.toml", names=("cc1_s", "inf")),
    "plan-unknown-variant": bad("plan", "--main", "1800", "--ramp", "500", "--variant", "x", names="'x'"),
    "vc-curve-unsupported-format": bad("plot", "vc-curve", "-o", "v.bmp", names=".bmp"),
    "vc-curve-main-nan": bad("plot", "vc-curve", "-o", "v.png", "--main", "nan", names=("--main", "nan")),
    "vc-curve-params-binary": bad(
        "plot", "vc-curve", "-o", "v.png", "--params", "inputs/binary.toml", names="binary.toml"
    ),
    "capacity-unsupported-format": bad("plot", "capacity", "-o", "c.txt", names=".txt"),
    "capacity-params-nan": bad(
        "plot", "capacity", "-o", "c.png", "--params", "inputs/nan_planner.toml", names="v_o_kmh"
    ),
}
"""The catalogue of bad inputs: case id -> command line and what its error must name."""

if not IS_ROOT:  # root writes into read-only folders, so these cases need an ordinary user
    CATALOGUE["run-out-read-only"] = bad(
        "run", "2C", "--out", "readonly/run", names=("readonly", "permission")
    )
    CATALOGUE["batch-out-read-only"] = bad("batch", "specs/ok.toml", "--out", "readonly/b", names="readonly")
    CATALOGUE["plot-out-read-only"] = bad(*RUN_PLOTS, "-o", "readonly/t.png", names="readonly")

if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):  # else sumo-gui would open
    CATALOGUE["run-gui-without-display"] = bad("run", "2C", "--gui", names=("--gui", "DISPLAY"))


def snapshot(*roots: Path) -> dict[str, tuple[bool, str]]:
    """Every file and folder under ``roots``: (is a folder, content hash and modification time)."""
    state: dict[str, tuple[bool, str]] = {}
    for root in roots:
        for path in [root, *root.rglob("*")]:
            stat = path.lstat()
            if path.is_dir():
                state[str(path)] = (True, str(stat.st_mtime_ns))
            else:
                digest = hashlib.sha256(path.read_bytes()).hexdigest()
                state[str(path)] = (False, f"{digest}:{stat.st_mtime_ns}")
    return state


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("bad-inputs")
    make_fixtures(root)
    return root


def test_the_catalogue_is_large_and_distinct() -> None:
    assert len(CATALOGUE) >= 40
    assert len({case.argv for case in CATALOGUE.values()}) == len(CATALOGUE)
    commands = {case.argv[0] if case.argv[0] != "plot" else case.argv[1] for case in CATALOGUE.values()}
    assert {"run", "network", "batch", "reproduce", "report", "plan", "trajectories", "contour"} <= commands


@pytest.mark.parametrize("case_id", list(CATALOGUE))
def test_bad_input_is_refused_with_one_line_and_nothing_written(
    case_id: str, workdir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    case = CATALOGUE[case_id]
    monkeypatch.chdir(workdir)
    before = snapshot(workdir, default_network_dir())
    result = RUNNER.invoke(app, list(case.argv))
    after = snapshot(workdir, default_network_dir())
    assert result.exit_code != 0, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    for name in case.names:
        assert name in lines[0], f"{name!r} not in {lines[0]!r}"
    for name in case.not_named:
        assert name not in lines[0], f"{name!r} in {lines[0]!r}"
    assert after == before, f"files changed: {sorted(set(after.items()) ^ set(before.items()))}"


@pytest.mark.integration
@pytest.mark.parametrize(
    "case_id", ["run-scenario-is-binary", "batch-unknown-scenario", "plot-corrupt-table"]
)
def test_the_console_script_prints_one_line_too(case_id: str, workdir: Path) -> None:
    case = CATALOGUE[case_id]
    before = snapshot(workdir)
    done = subprocess.run([COMC, *case.argv], cwd=workdir, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("error: ") and done.stdout == ""
    assert snapshot(workdir) == before


def test_a_read_only_place_is_refused_even_where_the_user_is_root(
    workdir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # root may write anywhere, so the read-only cases above need an ordinary user; here the
    # permission check itself is made to say no
    from comc_sim.cli import checks

    monkeypatch.chdir(workdir)
    monkeypatch.setattr(checks.os, "access", lambda path, mode: not mode & os.W_OK)  # reads still allowed
    before = snapshot(workdir)
    for argv in (["run", "2C", "--out", "ro/run"], ["batch", "specs/ok.toml", "--out", "ro/b"]):
        result = RUNNER.invoke(app, argv)
        assert result.exit_code == 2 and "permission denied" in result.stderr, result.output
        assert workdir.name in result.stderr
    assert snapshot(workdir) == before
