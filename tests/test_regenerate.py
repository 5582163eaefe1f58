"""``comc regenerate``: the plan, its order and dependents, and a real resumable step."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from comc_sim.cli import app
from comc_sim.config import ConfigError
from comc_sim.experiments.regenerate import STEPS, dependents, plan, readme, regenerate, step_names
from comc_sim.experiments.steps import Context

REPO = Path(__file__).resolve().parents[1]


def test_every_results_folder_has_a_step_and_every_step_a_folder() -> None:
    folders = {p.name for p in (REPO / "results").iterdir() if p.is_dir()}
    assert set(step_names()) == folders


def test_steps_come_after_what_they_are_made_from() -> None:
    seen: set[str] = set()
    for step in STEPS:
        assert set(step.after) <= seen, f"{step.name} runs before {set(step.after) - seen}"
        seen.add(step.name)


def test_the_calibration_runs_only_on_purpose_and_remakes_everything_after_it() -> None:
    assert "calibration" not in [s.name for s in plan()]
    assert {s.name for s in plan(["calibration"])} >= {"calibration", "paper", "adaptive", "map", "reference"}
    assert dependents("paper") == {"paper", "adaptive", "multilane", "strategies"}
    assert [s.name for s in plan(["paper"])] == ["paper", "adaptive", "multilane", "strategies"]


def test_an_unknown_folder_is_refused_naming_the_known_ones() -> None:
    with pytest.raises(
        ConfigError, match="--only papers: no such results folder; known: calibration, planner"
    ):
        plan(["papers"])


def test_a_folder_s_readme_names_the_commands_that_made_it() -> None:
    paper = next(s for s in STEPS if s.name == "paper")
    text = readme(paper, Context(REPO, 2))
    assert "comc regenerate --only paper" in text
    assert "comc batch paper --out runs/regenerate/paper --jobs 2" in text
    assert "comc report runs/regenerate/paper" in text


def test_the_dry_run_prints_the_plan_and_runs_nothing(tmp_path: Path) -> None:
    lines: list[str] = []
    assert regenerate(Context(tmp_path, 2), dry_run=True, echo=lines.append) == []
    assert lines[0].startswith("comc regenerate: 13 steps")
    assert any("comc batch mixed --out runs/regenerate/mixed --jobs 2" in line for line in lines)
    assert not (tmp_path / "runs").exists()


@pytest.mark.integration
def test_a_step_runs_its_commands_writes_its_readme_and_is_not_run_twice(tmp_path: Path) -> None:
    ctx = Context(tmp_path, 1)
    (tmp_path / "results" / "planner").mkdir(parents=True)
    (tmp_path / "results" / "planner" / "stale.png").write_bytes(b"left by an earlier make")
    assert regenerate(ctx, only=["planner"], echo=lambda _: None) == ["planner"]
    folder = tmp_path / "results" / "planner"
    assert {p.name for p in folder.iterdir()} == {"fig5_vc_curve.png", "fig6_capacity.png", "README.md"}
    assert (folder / "fig5_vc_curve.png").stat().st_size > 10_000
    lines: list[str] = []
    assert regenerate(ctx, echo=lines.append, dry_run=True) == []
    assert any(line.startswith("- planner (done, skipped)") for line in lines)


def test_the_command_refuses_to_run_outside_the_repository(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    done = CliRunner().invoke(app, ["regenerate", "--dry-run"])
    assert done.exit_code != 0
    assert "not the repository's root" in done.output


@pytest.mark.integration
def test_the_same_request_again_resumes_and_a_new_one_rebuilds(tmp_path: Path) -> None:
    ctx = Context(tmp_path, 1)
    (tmp_path / "results").mkdir()
    quiet: list[str] = []
    (tmp_path / "runs" / "regenerate").mkdir(parents=True)
    # an interrupted `--only planner` that had finished its one step: the same call goes on
    (tmp_path / "runs" / "regenerate" / "request.json").write_text('{"only": ["planner"], "fresh": false}')
    (tmp_path / "runs" / "regenerate" / "planner.done").write_text("earlier\n")
    assert regenerate(ctx, only=["planner"], echo=quiet.append) == []
    assert not (tmp_path / "runs" / "regenerate" / "request.json").exists()
    # a new request for the folder rebuilds it
    assert regenerate(ctx, only=["planner"], echo=quiet.append) == ["planner"]
