"""``comc regenerate``: every results folder rebuilt from the code, in dependency order.

Each step makes one folder of ``results/`` with the same commands a user would type (``comc
batch``, ``comc report``, a script), printed before anything runs. Batches work in
``runs/regenerate/NAME`` and resume like any batch; a step that completed leaves a stamp there, so
running the same command again after an interruption goes on where it stopped. ``--only NAME``
rebuilds that folder and every folder made from it. The calibration is a step like the others but
runs only when asked for by name: it writes the default driver profile that every other result is
made with.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from comc_sim.config import ConfigError
from comc_sim.experiments.steps import (
    BATCH_RUNS_FAILED,
    REQUEST_FILE,
    WORK_DIR,
    Action,
    Context,
    Copy,
    Publish,
    Reuse,
    Step,
    action_text,
    batch_actions,
    command_line,
    map_actions,
)

MIXED_SAFETY = ("mixed_safety.csv", "mixed_collisions.csv")
"""scripts/mixed_safety.py's tables."""

PAPER_SCENARIOS = ("1A", "1B", "1C", "2A", "2B", "2C")
"""Table IV's scenarios."""


def _base_plots(scenario: str) -> tuple[Action, ...]:
    """The trajectories (3600-3900 s) and the speed contour of one base run of ``experiments/base.toml``."""
    run = f"{{work}}/base/runs/{scenario}-base-s1"
    return (
        ("comc", "plot", "trajectories", run, "--window", "3600", "3900",
         "-o", f"results/base/trajectories_{scenario}.png"),
        ("comc", "plot", "contour", run, "-o", f"results/base/contour_{scenario}.png"),
    )


CALIBRATION_FILES = (
    "calibration.toml", "convergence.png", "fit.csv", "fit.md", "front.png", "seed_noise.csv", "trials.csv",
)  # fmt: skip
"""What results/calibration keeps of a calibration study."""

MULTILANE_BATCHES = (
    "multilane-no-courtesy", "multilane-adaptive", "multilane-adaptive-on", "multilane-adaptive-warm",
)  # fmt: skip
"""The multi-lane batches beside ``multilane`` (its variants of CoMC)."""

ADAPTIVE_BATCHES = ("adaptive-peak", "adaptive-peak-on", "adaptive-1a", "adaptive-steady", "adaptive-surge")
"""The adaptive controller's batches (scripts/adaptive_results.py reads them by these names)."""

STEPS: tuple[Step, ...] = (
    Step(
        "calibration",
        "The base case's driver behaviour fitted to the paper's base case (docs/testbed.md); writes the "
        "default profile scenarios/behaviours/calibrated.toml.",
        (
            (
                "comc", "calibrate", "experiments/calibration.toml", "--out", "{work}/calibration",
                "--profile-out", "scenarios/behaviours/calibrated.toml", "--jobs", "{jobs}", "--no-progress",
            ),
            Publish("calibration", "calibration", CALIBRATION_FILES[1:]),
            Copy("experiments/calibration.toml", "calibration"),
            Copy("experiments/calibration-seeds.toml", "calibration"),
        ),
        on_purpose=True,
    ),
    Step(
        "planner",
        "The planner's figures: Fig. 5 (D against v_C, 1800/500 veh/h) and Fig. 6 (the largest ramp flow).",
        (
            ("comc", "plot", "vc-curve", "--main", "1800", "--ramp", "500",
             "-o", "results/planner/fig5_vc_curve.png"),
            ("comc", "plot", "capacity", "-o", "results/planner/fig6_capacity.png"),
        ),
    ),
    Step(
        "paper",
        "The paper's experiment: six scenarios x {base, CoMC, ALINEA} x 10 seeds x 7200 s; Tables V and "
        "VI, Figs. 5-9, safety (experiments/paper.toml), and the collisions and emergency brakes by class.",
        (
            *batch_actions("paper"),
            ("python", "scripts/base_safety.py", "{work}/paper", "--compare", "comc-oracle", "alinea"),
            Publish("paper", "paper", ("base_safety.csv", "base_safety.md")),
        ),
        after=("calibration",),
        notes=(
            "- `base_safety.csv`, `base_safety.md`: every collision and emergency brake of the base runs,",
            "  classed by place, streams and lane changes (scripts/base_safety.py; docs/testbed.md), and the",
            "  counts by class for base, CoMC and ALINEA.",
        ),
    ),
    Step(
        "reference",
        "The regression reference that tests/test_regression.py compares with (experiments/reference.toml).",
        (("python", "scripts/update_reference.py"),),
        after=("calibration",),
    ),
    Step(
        "heldout",
        "The calibrated profile on held-out seeds 201-203, base and CoMC (experiments/heldout.toml).",
        batch_actions("heldout"),
        after=("calibration",),
    ),
    Step(
        "base",
        "The base case alone, seed 1 x 7200 s per scenario, with its trajectories (3600-3900 s) and "
        "speed contours (experiments/base.toml).",
        (*batch_actions("base"), *(plot for scenario in PAPER_SCENARIOS for plot in _base_plots(scenario))),
        after=("calibration",),
    ),
    Step(
        "mixed",
        "The penetration sweep: 2B and 2C at 20-100 % CAVs, base, ALINEA and CoMC as it ships "
        "(experiments/mixed.toml), CoMC at every share (mixed-any-share.toml), and CoMC's collisions "
        "by the vehicles involved and their command states.",
        (
            *batch_actions("mixed"),
            ("python", "scripts/mixed_safety.py", "{work}/mixed"),
            Publish("mixed", "mixed", MIXED_SAFETY),
            ("comc", "batch", "mixed-any-share", "--out", "{work}/mixed-any-share", "--jobs", "{jobs}",
             "--no-progress"),
            ("comc", "report", "{work}/mixed-any-share"),
            ("python", "scripts/mixed_safety.py", "{work}/mixed-any-share"),
            Publish("mixed-any-share", "mixed/any-share"),
        ),
        after=("calibration",),
        notes=(
            "- `penetration.csv`, `fig_penetration.png`: delays (means with the 95 % CI over seeds), the",
            "  ramp's 95th-percentile delay against the 240 s wait limit and safety sums against the CAV",
            "  share, per demand and controller; docs/mixed-traffic.md.",
            "- `mixed_safety.csv`, `mixed_collisions.csv`: CoMC's collisions by the vehicles involved and",
            "  their command states at contact (near control: under a command or handed back within 10 s).",
            "- The batch's report (Tables V and VI, Figs. 7-9, safety) with a row per demand and share.",
            "- `any-share/`: the same for CoMC at every share (`[comc] min_cav_share = 0`) against base.",
        ),
    ),
    Step(
        "paper-sumo-default",
        "The paper's experiment under SUMO's LC2013 defaults (experiments/paper-sumo-default.toml).",
        batch_actions("paper-sumo-default"),
    ),
    Step(
        "adaptive",
        "Adaptive CoMC against uncontrolled merging (off_mode = base): its benefit table from "
        "results/paper, then its five batches, then its tables.",
        (
            ("python", "scripts/adaptive_benefit.py"),
            *(
                ("comc", "batch", name, "--out", f"{{work}}/{name}", "--jobs", "{jobs}", "--no-progress")
                for name in ADAPTIVE_BATCHES
            ),
            ("python", "scripts/adaptive_results.py", "--runs", "{work}", "--out", "results/adaptive"),
        ),
        after=("paper",),
        notes=(
            "- `report.md`: the tables (delays and safety per batch, the estimator's error, step following,",
            "  the peak's emergency brakes by controller mode); docs/adaptive.md discusses them.",
            "- `delays.csv`, `delays.png`: overall, mainline and ramp delay (mean, 95 % CI), throughput,",
            "  safety sums.",
            "- `estimator.csv`: per adaptive steady run, the mean absolute error of the 5-minute estimates",
            "  against the nominal rate and against the vehicles demanded in each window.",
            "- `step_follow.csv`: ramp-surge, seconds from each demand step until the plan's ramp input is",
            "  within 15 % of the new demand.",
            "- `plan_trace_{peak,ramp_surge}_s1.{csv,png}`: one plan trace each, as a table and over time.",
            "- `peak_emergency_brakes_by_mode.csv`: the adaptive peak runs' emergency-brake warnings",
            "  (sumo.log), by what the controller was doing then.",
        ),
    ),
    Step(
        "map",
        "Where CoMC pays: base against CoMC over a demand grid, both driver profiles "
        "(experiments/benefit-map.toml).",
        map_actions("experiments/benefit-map.toml", "map", "map"),
        after=("calibration",),
    ),
    Step(
        "service-margin",
        "Serving the ramp near capacity on one lane: comc-oracle with the plan for the demand or for "
        "10 % more, late mergers called off or given a gap (experiments/service-margin.toml), against "
        "the map's base.",
        (
            ("comc", "batch", "service-margin", "--out", "{work}/service-margin", "--jobs", "{jobs}",
             "--no-progress"),
            ("python", "scripts/service_margin_results.py", "{work}/service-margin",
             "--out", "results/service-margin"),
        ),
        after=("map",),
        notes=(
            "- `service.md`, `service.csv`, `fig_service.png`: per cell and variant the delays, the ramp's",
            "  backlog at the end, late-merge gaps, call-offs and safety; docs/controller.md discusses them.",
        ),
    ),
    Step(
        "multilane-map",
        "Where CoMC pays on two lanes (with and without courtesy lane changes) and three, over demand "
        "grids (experiments/benefit-map-2l.toml, benefit-map-3l.toml); from them the adaptive "
        "controller's benefit tables on two and three lanes (scenarios/adaptive/benefit-2L.csv, -3L.csv).",
        (
            *map_actions("experiments/benefit-map-2l.toml", "multilane-map", "multilane-map"),
            *map_actions("experiments/benefit-map-3l.toml", "multilane-map-3l", "multilane-map/three-lanes"),
            ("python", "scripts/adaptive_benefit.py", "--map", "results/multilane-map/map.csv",
             "--lanes", "2"),
            ("python", "scripts/adaptive_benefit.py", "--map", "results/multilane-map/three-lanes/map.csv",
             "--lanes", "3"),
        ),
        after=("calibration",),
        notes=(
            "- `map.md`, `map.csv`, `map.png`: two lanes, CoMC with courtesy changes and without, each",
            "  against the same base runs; `three-lanes/`: the same on three lanes, CoMC with courtesy",
            "  changes. docs/multilane.md discusses them.",
        ),
    ),
    Step(
        "multilane",
        "CoMC on two and three lanes: base, CoMC with and without courtesy lane changes, the adaptive "
        "CoMC (as its benefit tables decide, started on, and on throughout) and ALINEA "
        "(experiments/multilane.toml, multilane-no-courtesy.toml, multilane-adaptive.toml, "
        "multilane-adaptive-on.toml, multilane-adaptive-warm.toml), beside the one-lane paper batch.",
        (
            *batch_actions("multilane"),
            *(
                ("comc", "batch", name, "--out", f"{{work}}/{name}", "--jobs", "{jobs}", "--no-progress")
                for name in MULTILANE_BATCHES
            ),
            ("python", "scripts/multilane_results.py", "--runs", "{work}", "--out", "results/multilane"),
        ),
        after=("paper", "multilane-map"),
        notes=(
            "- `multilane.md`, `comparison.csv`: per scenario and variant the delays (means with their 95 %",
            "  CIs), throughput, the merge lane's flow 200 m before MP, the courtesy moves made, and the",
            "  safety counts and gap intrusions summed over the seeds; docs/multilane.md discusses them.",
            "- `changes.csv`, `fig_changes.png`: each variant's delay change against base, beside CoMC's",
            "  change on one lane at the same per-lane demand (results/paper).",
            "- The variants: base, CoMC (`comc-oracle`) without and with courtesy changes, the adaptive",
            "  `comc` as its benefit tables decide (`comc`), started on with the scenario's demand",
            "  (`comc-warm-start`, 3L-2C) and with CoMC on throughout (`comc-always-on`), and ALINEA.",
            "- `lane_contours_<scenario>_<variant>.png`: loop speeds per lane, seed 1.",
            "- The batch's report (Tables V and VI, Figs. 7-9, safety): base, CoMC with courtesy, ALINEA.",
        ),
    ),
    Step(
        "strategies",
        "CoMC against the per-vehicle strategies fifo-optimal and virtual-platoon, base and ALINEA, in the "
        "six paper scenarios (experiments/strategies.toml; the paper batch's runs reused); from them the "
        "activation rule's tables over the strategies, then adaptive CoMC with its default off mode "
        "(strategies-adaptive.toml), every strategy on the peak and in 1A on held-out seeds "
        "(adaptive-off-mode.toml) and adaptive CoMC handing over to virtual-platoon "
        "(adaptive-handover.toml).",
        (
            Reuse("paper", "strategies", "*-s*"),
            *batch_actions("strategies"),
            ("python", "scripts/strategies_results.py", "{work}/strategies", "--out", "results/strategies"),
            *(
                ("python", "scripts/adaptive_benefit.py", "--strategies", "results/strategies/comparison.csv",
                 "--against", strategy)
                for strategy in ("virtual-platoon", "fifo-optimal")
            ),
            *(
                ("comc", "batch", name, "--out", f"{{work}}/{name}", "--jobs", "{jobs}", "--no-progress")
                for name in ("strategies-adaptive", "adaptive-off-mode", "adaptive-handover")
            ),
            ("python", "scripts/strategies_results.py", "{work}/strategies", "{work}/strategies-adaptive",
             "--off-mode", "{work}/adaptive-off-mode", "{work}/adaptive-handover",
             "--out", "results/strategies"),
            ("python", "scripts/base_safety.py", "{work}/strategies", "--controller", "fifo-optimal",
             "--compare", "virtual-platoon", "base"),
            Publish("strategies", "strategies", ("fifo-optimal_safety.csv", "fifo-optimal_safety.md")),
        ),
        after=("paper",),
        notes=(
            "- `strategies.md`, `comparison.csv`: per scenario and strategy the delays, throughput, fuel and",
            "  CO2 (means with their 95 % CIs), the safety counts summed over the seeds, the rank by overall",
            "  delay; `best.csv`: the best strategy per scenario; docs/strategies.md discusses them.",
            "- `fig_strategies.png`: overall delay and fuel per scenario, the strategies side by side.",
            "- `fifo-optimal_safety.csv`, `.md`: every emergency brake of the fifo-optimal runs classed by",
            "  place, streams and lane changes (scripts/base_safety.py), and the counts by class for",
            "  virtual-platoon and base.",
            "- `off_mode.csv`: every strategy on the peak and in 1A (seeds 301-305), and adaptive CoMC",
            "  handing over to virtual-platoon and back on the peak, its emergency brakes split by whether",
            "  CoMC ran.",
            "- The batch's report (Tables V and VI, Figs. 7-9, safety, fuel and CO2) of every strategy.",
        ),
    ),
)  # fmt: skip
"""Every results folder, in dependency order (the quicker ones first where the order is free)."""


def step_names() -> list[str]:
    """The steps' names (the results folders), in order."""
    return [step.name for step in STEPS]


def dependents(name: str) -> set[str]:
    """``name`` and every step made from it, directly or not."""
    found = {name}
    for step in STEPS:  # in dependency order, so one pass finds every descendant
        if found & set(step.after):
            found.add(step.name)
    return found


def plan(only: Sequence[str] = ()) -> list[Step]:
    """The steps to run: all but the on-purpose ones, or ``only``'s and their dependents."""
    known = step_names()
    for name in only:
        if name not in known:
            raise ConfigError(f"--only {name}: no such results folder; known: {', '.join(known)}")
    if not only:
        return [step for step in STEPS if not step.on_purpose]
    chosen = set().union(*(dependents(name) for name in only))
    return [step for step in STEPS if step.name in chosen]


def stamp(ctx: Context, step: Step) -> Path:
    """The file that marks a step as complete."""
    return ctx.work / f"{step.name}.done"


def readme(step: Step, ctx: Context) -> str:
    """The results folder's README: what it holds and the commands that made it."""
    lines = [
        f"# results/{step.name}",
        "",
        step.description,
        "",
        f"Made by `comc regenerate --only {step.name}`:",
        "",
    ]
    lines += [f"    {line}" for line in step.lines(ctx)]
    lines += ["", *step.notes] if step.notes else []
    return "\n".join([*lines, ""])


def run_step(step: Step, ctx: Context, echo: Callable[[str], None]) -> None:
    """Run a step's actions in order, into its results folder emptied first.

    A failing command stops the regeneration: no stamp is left, and git still holds the folder.
    """
    folder = ctx.results / step.name
    shutil.rmtree(folder, ignore_errors=True)  # nothing of an earlier make survives a rebuild
    folder.mkdir(parents=True)
    for action in step.actions:
        echo(f"  $ {action_text(action, ctx)}")
        if isinstance(action, tuple):
            command = command_line(action, ctx)
            if command[0] == "comc":  # the command line of this interpreter's install
                command = [sys.executable, "-c", "from comc_sim.cli import main; main()", *command[1:]]
            elif command[0] == "python":
                command = [sys.executable, *command[1:]]
            with subprocess.Popen(command, cwd=ctx.root) as child:
                try:
                    status = child.wait()
                except KeyboardInterrupt:  # Ctrl-C reached the child too: let it clean up first
                    child.wait()
                    raise
            if status == BATCH_RUNS_FAILED and action[:2] == ("comc", "batch"):
                echo(f"  {step.name}: some runs failed (the batch's failed/ folder); the report lists them")
            elif status != 0:
                raise RuntimeError(f"{step.name}: {action_text(action, ctx)} exited with status {status}")
        else:
            action(ctx)
    (folder / "README.md").write_text(readme(step, ctx))


def regenerate(
    ctx: Context,
    only: Sequence[str] = (),
    fresh: bool = False,
    dry_run: bool = False,
    echo: Callable[[str], None] = print,
) -> list[str]:
    """Print the plan, then run every step not yet complete; return the steps run.

    ``fresh`` first removes the chosen steps' stamps and working folders, so their batches rerun
    every run (after a change of the code); without it a step's completed runs are kept.
    """
    steps = plan(only)
    request = json.dumps({"only": sorted(only), "fresh": fresh})
    pending = ctx.work / REQUEST_FILE
    resuming = pending.is_file() and pending.read_text() == request
    if not dry_run and not resuming:  # a repeated request resumes: nothing is cleared again
        for step in steps if (fresh or only) else ():
            stamp(ctx, step).unlink(missing_ok=True)
            for folder in _work_folders(step) if fresh else ():
                shutil.rmtree(ctx.work / folder, ignore_errors=True)
        ctx.work.mkdir(parents=True, exist_ok=True)
        pending.write_text(request)
    echo(f"comc regenerate: {len(steps)} steps, work in {WORK_DIR}, {ctx.jobs} jobs")
    for step in steps:
        again = dry_run and (fresh or only) and not resuming
        state = "done, skipped" if stamp(ctx, step).exists() and not again else "to run"
        echo(f"- {step.name} ({state}): {step.description}")
        for line in step.lines(ctx):
            echo(f"    {line}")
    skipped = [s.name for s in STEPS if s.on_purpose and s not in steps]
    if skipped:
        echo(f"Not run unless named with --only: {', '.join(skipped)}.")
    if dry_run:
        return []
    ran = []
    ctx.work.mkdir(parents=True, exist_ok=True)
    for step in steps:
        if stamp(ctx, step).exists():
            continue
        started = time.perf_counter()
        echo(f"[{step.name}]")
        run_step(step, ctx, echo)
        stamp(ctx, step).write_text(f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n")
        echo(f"[{step.name}] done in {time.perf_counter() - started:.0f} s")
        ran.append(step.name)
    pending.unlink(missing_ok=True)
    return ran


def _work_folders(step: Step) -> set[str]:
    """The working folders a step's actions write."""
    folders = set()
    for action in step.actions:
        if isinstance(action, tuple) and "--out" in action:
            out = action[action.index("--out") + 1]
            if out.startswith("{work}/"):
                folders.add(out.removeprefix("{work}/"))
        elif isinstance(action, Reuse):
            folders.add(action.target)
    return folders
