"""The SUMO runner: ``with Simulation(scenario, controller, seed, out_dir) as sim: sim.run()``.

This is the only module that imports libsumo (and traci, for ``sumo-gui``): the step loop and the
controller facade. Both share one API, so the facade drives either (:class:`Backend`) and the
controllers cannot tell which. The run
folder's files are written by :mod:`comc_sim.sim.run_folder`. Every measurement is a SUMO output
declared in the run's ``sumo.sumocfg`` (tripinfo, 1 s FCD, instant induction loops at the
measured-section ends, E1 cross-sections, collisions, statistics), so the plain ``sumo`` binary
replays the same uncontrolled run with the same files, and the Python loop stays thin: without a
controller that needs every step it advances SUMO in chunks of the controller's decision period.
A controller that never acts (the base case) has the plain binary run the configuration alone
(:mod:`comc_sim.sim.sumo_process`), and libsumo and the table libraries load only when a run needs them.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import importlib
import importlib.metadata
import io
import math
import re
import shutil
import subprocess
import tempfile
import time
from enum import Enum
from pathlib import Path
from types import ModuleType, TracebackType
from typing import TYPE_CHECKING

from tqdm import tqdm

from comc_sim.controllers.base import Controller
from comc_sim.corridor.demand import Arrival, routes_xml, write_routes
from comc_sim.corridor.network import network_for, sumo_tool
from comc_sim.corridor.scenario import RunScenario
from comc_sim.sim import run_folder, sumo_log
from comc_sim.sim.command_log import COLLISION_CONTROL, CollisionControl
from comc_sim.sim.facade import SumoFacade
from comc_sim.sim.sumo_process import SumoProcess

if TYPE_CHECKING:  # pandas and pyarrow: loaded by the run, while SUMO runs where it can (SumoProcess)
    from comc_sim.sim import metrics, records

PROGRESS_EVERY_S = 60.0
"""Simulation seconds between progress-bar updates."""

GUI_VIEW = "View #0"
"""sumo-gui's first view."""
GUI_ZOOM_PCT = 800.0
"""sumo-gui zoom (%): about 700 m across a 1400-pixel view, the ramp queue to the acceleration lane's end."""
GUI_CENTRE_X_M = -100.0
"""Where the sumo-gui view is centred, relative to MP (m): between the ramp's waiting area and the
acceleration lane."""
GUI_WINDOW_PX = (1400, 600)
"""sumo-gui's window (pixels, width and height): the view :data:`GUI_ZOOM_PCT` is chosen for."""
GUI_DELAY_MS = 20.0
"""sumo-gui delay per step (ms), so the run can be watched; the user can change it in the window."""


class Backend(Enum):
    """How a run drives SUMO: in-process through libsumo, through TraCI's socket, or not at all."""

    LIBSUMO = "libsumo"
    """In-process, fastest for a controller; no GUI (the default when the controller acts)."""
    SUMO = "sumo"
    """The plain ``sumo`` binary alone in its own process, for a controller that never acts
    (``needs.acts`` false; the default then): SUMO's own speed, and no facade."""
    TRACI = "traci"
    """The plain ``sumo`` binary through TraCI (what the GUI uses, headless)."""
    GUI = "gui"
    """``sumo-gui`` through TraCI, the view on the merge, the controller's roles coloured."""


@functools.cache
def _libsumo() -> ModuleType:
    """libsumo, imported on first use (0.2 s, and a run on the plain binary never needs it)."""
    with contextlib.redirect_stdout(io.StringIO()):
        # libsumo prints a pyarrow version notice on import; SUMO writes Parquet with its own Arrow
        return importlib.import_module("libsumo")


def sumo_version(backend: Backend = Backend.LIBSUMO) -> str:
    """The version of the SUMO that ``backend`` runs, e.g. ``1.28.0``: libsumo's, or the binary's wheel's."""
    package = "libsumo" if backend is Backend.LIBSUMO else "eclipse-sumo"
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:  # a SUMO not installed from its wheels
        if backend is Backend.LIBSUMO:
            return str(_libsumo().__version__)
        banner = subprocess.run([sumo_binary(), "--version"], capture_output=True, text=True).stdout
        found = re.search(r"\d+\.\d+\.\d+", banner)  # "Eclipse SUMO sumo 1.28.0"
        return found.group(0) if found else "unknown"


def sumo_binary() -> str:
    """The plain ``sumo`` binary of the eclipse-sumo wheel (or on PATH)."""
    return sumo_tool("sumo")


class Simulation(SumoFacade):
    """One SUMO run through libsumo; implements the controller :class:`~comc_sim.controllers.base.Facade`."""

    def __init__(
        self,
        scenario: RunScenario,
        controller: Controller,
        seed: int,
        out_dir: Path | None = None,
        arrivals: list[Arrival] | None = None,
        backend: Backend | None = None,
        verbose: bool = False,
    ) -> None:
        """``arrivals`` replaces the Poisson demand by an explicit list (probes, tests of lone vehicles).

        ``backend`` None: libsumo, or the plain binary alone for a controller that never acts.
        ``verbose`` shows SUMO's own warnings live on the console (they are in ``sumo.log`` always).
        """
        needs = controller.needs
        if backend is None:
            backend = Backend.LIBSUMO if needs.acts else Backend.SUMO
        if backend is Backend.SUMO and needs.acts:
            raise ValueError(f"{type(controller).__name__} acts during the run: it needs libsumo or TraCI")
        if needs.ramp_meter_m and scenario.network.ramp_meter_m != needs.ramp_meter_m:
            network = dataclasses.replace(scenario.network, ramp_meter_m=needs.ramp_meter_m)
            scenario = dataclasses.replace(scenario, network=network)
        self.scenario = scenario
        """The scenario as run (with the controller's ramp meter, if it needs one)."""
        self.backend = backend
        self._sumo: ModuleType
        """libsumo or traci, once started (not for the plain binary alone)."""
        self._alone: SumoProcess | None = None
        """The plain binary running alone (:data:`Backend.SUMO`)."""
        self._verbose = verbose
        self._console = contextlib.ExitStack()
        self._arrivals = arrivals
        self.controller = controller
        self.seed = seed
        self._given_dir = out_dir
        self.out_dir: Path = out_dir if out_dir is not None else Path()
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self._geometry = scenario.network
        self._started = False
        self._hdvs: set[str] = set()
        self.realised_cav_share = 1.0
        """Share of CAVs among the run's demanded vehicles."""
        self._wall_start_s = 0.0
        self.control_cpu_s = 0.0
        """CPU time of the controller's steps, and of the runner's own work between SUMO's steps (s)."""
        self.sumo_cpu_s = math.nan
        """CPU time of SUMO's steps (s): libsumo's in this process, or the binary's alone; NaN through
        TraCI (SUMO is another process)."""
        self._dt_s = scenario.run.step_length_s
        self._steps_per_update = max(1, round(PROGRESS_EVERY_S / self._dt_s))
        """Simulation steps between two progress-bar updates."""
        self._colour_roles = backend is Backend.GUI
        self._init_facade()
        self.collision_control = CollisionControl()
        """Each colliding pair's command states (``collision_control.csv``; none for the binary alone)."""

    # --- set-up and tear-down -------------------------------------------------------------------
    def prepare(self) -> Path:
        """Write net, routes, detectors and ``sumo.sumocfg`` into the run directory; return the cfg."""
        if self._given_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="comc-run-")
            self.out_dir = Path(self._tmp.name)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        net = network_for(self._geometry, self.out_dir / "net-build")
        shutil.copyfile(net, self.out_dir / run_folder.NET_FILE)
        routes = self.out_dir / run_folder.ROUTES_FILE
        if self._arrivals is None:
            demand = write_routes(self.scenario, self._geometry, self.seed, routes)
        else:
            demand = self._arrivals
            routes.write_text(routes_xml(self.scenario, self._geometry, demand))
        self._hdvs = {a.veh_id for a in demand if not a.cav}
        self.realised_cav_share = 1.0 - len(self._hdvs) / len(demand) if demand else 1.0
        return run_folder.write_sumo_inputs(
            self.out_dir,
            self.scenario,
            self.seed,
            sumo_version(self.backend),
            type(self.controller).__name__,
            self.controller.needs.loops,
        )

    def __enter__(self) -> Simulation:
        self._wall_start_s = time.perf_counter()
        cfg = self.prepare()
        if not self._verbose:
            self._console.enter_context(sumo_log.sumo_console_quiet())
        try:
            self._start(cfg)
        except BaseException:
            self._console.close()
            raise
        self._started = True
        return self

    def _start(self, cfg: Path) -> None:
        """Start SUMO on ``cfg``: in-process, the ``sumo`` / ``sumo-gui`` binary through TraCI, or alone."""
        if self.backend is Backend.SUMO:
            self._alone = SumoProcess(sumo_binary(), cfg, self._steps_per_update)
            return
        if self.backend is Backend.LIBSUMO:
            self._sumo = _libsumo()
            self._sumo.start(["sumo", "-c", str(cfg)])
            return
        import traci

        self._sumo = traci
        if self.backend is Backend.TRACI:
            command = [sumo_binary(), "-c", str(cfg)]
        else:
            gui_options = ["--start", "--quit-on-end", "--delay", f"{GUI_DELAY_MS:g}"]
            gui_options += ["--window-size", ",".join(map(str, GUI_WINDOW_PX))]
            command = [sumo_tool("sumo-gui"), "-c", str(cfg), *gui_options]
        with contextlib.redirect_stdout(io.StringIO()) if not self._verbose else contextlib.nullcontext():
            # traci prints its connection retries
            traci.start(command, stdout=subprocess.DEVNULL, label=f"comc-{id(self)}")
        if self.backend is Backend.TRACI:
            return
        traci.gui.setZoom(GUI_VIEW, GUI_ZOOM_PCT)
        traci.gui.setOffset(GUI_VIEW, GUI_CENTRE_X_M, 0.0)  # MP is the network's origin

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
        if self._tmp is not None and exc_type is not None:
            self._tmp.cleanup()
            self._tmp = None

    def close(self) -> None:
        """Stop SUMO (this flushes its output files; the binary alone is stopped if it still runs)."""
        if self._started:
            if self._alone is not None:
                self._alone.stop()
            else:
                self._sumo.close()
            self._started = False
        self._console.close()

    def cleanup(self) -> None:
        """Delete a temporary run directory (only when no ``out_dir`` was given)."""
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    # --- the loop ---------------------------------------------------------------------------------
    def run(self, progress: bool = False) -> records.RunRecords:
        """Run to the horizon, calling the controller every decision period; return the raw records."""
        if not self._started:
            raise RuntimeError("Simulation.run() needs the context manager: with Simulation(...) as sim")
        with tqdm(
            total=int(self.scenario.run.duration_s),
            unit="sim s",
            disable=not progress,
            desc=f"{self.scenario.name} seed {self.seed}",
        ) as bar:
            if self._alone is not None:
                # the table libraries load while SUMO runs (read_run and write_outputs need them)
                importlib.import_module("comc_sim.sim.metrics")
                self._alone.follow(lambda time_s: bar.update(int(time_s) - bar.n))
                self.sumo_cpu_s = self._alone.cpu_s
                bar.update(bar.total - bar.n)
            else:
                self._step_to_the_end(bar)
        self.close()
        wall_s = time.perf_counter() - self._wall_start_s
        from comc_sim.sim import records

        return records.read_run(self.out_dir, self.scenario, self.seed, sumo_version(self.backend), wall_s)

    def _step_to_the_end(self, bar: tqdm[object]) -> None:
        """Step SUMO to the horizon, calling the controller after every decision period."""
        dt = self._dt_s
        total_steps = round(self.scenario.run.duration_s / dt)
        per_decision = max(1, round(self.controller.decision_period_s / dt))
        # The main thread's CPU time: libsumo steps on it (over a 1800 s 2C run it equals the
        # process's to 10 us), and it is read in half the time of the process's (0.9 against 1.8 us).
        clock = time.thread_time
        started = clock()
        self.controller.start(self)
        step = 0
        shown = 0
        sumo_s = 0.0
        while step < total_steps:
            step = min(step + per_decision, total_steps)
            before = clock()
            target_s = round(step * dt, 6)
            self._sumo.simulationStep(target_s)
            sumo_s += clock() - before
            self._stepped(target_s)
            self._keep_collisions(target_s)
            self._hand_back_teleported()
            self.controller.step(self)
            if step - shown >= self._steps_per_update or step == total_steps:
                bar.update(int(step * dt) - bar.n)
                shown = step
        self.control_cpu_s = clock() - started - sumo_s
        self.sumo_cpu_s = sumo_s if self.backend is Backend.LIBSUMO else math.nan

    def _keep_collisions(self, now_s: float) -> None:
        """Both vehicles' command states at the first step of each pair's contact (before control acts)."""
        self.calls += 1
        for hit in self._sumo.simulation.getCollisions():
            self.collision_control.add(self.commands, now_s, hit.collider, hit.victim, hit.type)

    @property
    def libsumo_calls(self) -> int:
        """Calls into SUMO's domains while the controller ran, counted where they are made (:attr:`calls`)."""
        return self.calls


def simulate(
    scenario: RunScenario,
    controller: Controller,
    seed: int,
    out_dir: Path,
    progress: bool = False,
    arrivals: list[Arrival] | None = None,
    backend: Backend | None = None,
    verbose: bool = False,
) -> metrics.RunSummary:
    """Run one simulation and write everything into ``out_dir``; return the summary."""
    wall_start_s = time.perf_counter()
    with Simulation(scenario, controller, seed, out_dir, arrivals, backend, verbose) as sim:
        rec = sim.run(progress=progress)
    mix: dict[str, object] = {"cav_share": scenario.demand.cav_share}
    mix["realised_cav_share"] = sim.realised_cav_share
    mix["control_cpu_s"] = round(sim.control_cpu_s, 3)
    mix["sumo_cpu_s"] = round(sim.sumo_cpu_s, 3)
    mix["libsumo_calls"] = sim.libsumo_calls
    table = sim.collision_control.frame()
    table.to_csv(out_dir / COLLISION_CONTROL, index=False)
    mix["collisions_near_control"] = int(table["near_control"].sum())
    return run_folder.write_outputs(rec, controller, wall_start_s, mix)
