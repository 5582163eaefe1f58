"""The SUMO runner: ``with Simulation(scenario, controller, seed, out_dir) as sim: sim.run()``.

This is the only module that imports libsumo (and traci, for ``sumo-gui``): the step loop and the
controller facade. Both share one API, so the facade drives either (:class:`Backend`) and the
controllers cannot tell which. The run
folder's files are written by :mod:`comc_sim.run_folder`. Every measurement is a SUMO output
declared in the run's ``sumo.sumocfg`` (tripinfo, 1 s FCD, instant induction loops at the
measured-section ends, E1 cross-sections, collisions, statistics), so the plain ``sumo`` binary
replays the same uncontrolled run with the same files, and the Python loop stays thin: without a
controller that needs every step it advances SUMO in chunks of the controller's decision period.
A controller that never acts (the base case) has the plain binary run the configuration alone
(:mod:`comc_sim.sumo_process`), and libsumo and the table libraries load only when a run needs them.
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

from comc_sim import run_folder, sumo_log
from comc_sim.controllers.base import Controller, LaneChanges, Role, Signal
from comc_sim.demand import Arrival, routes_xml, stream_of, write_routes
from comc_sim.network import ACC, MAIN_DOWN, METER_NODE, CorridorGeometry, network_for, sumo_tool
from comc_sim.run_scenario import RunScenario
from comc_sim.sim_loops import LANE_CHANGE_MODES, SPEED_MODE_SAFE, SPEED_MODE_UNCAPPED, LoopReadings
from comc_sim.sumo_process import SumoProcess

if TYPE_CHECKING:  # pandas and pyarrow: loaded by the run, while SUMO runs where it can (SumoProcess)
    from comc_sim import metrics, records

HOLD_DURATION_S = 1e5
"""Duration of a hold (s): until released."""

HOLD_MARGIN_M = 1.0
"""A moving vehicle's hold is refused unless it can brake for it at its decel with this to spare (m)."""
LEADER_LOOKAHEAD_M = 1000.0
"""How far :meth:`Simulation.leader` looks for a leader."""
PROGRESS_EVERY_S = 60.0
"""Simulation seconds between progress-bar updates."""

SIGNAL_STATES = {Signal.GREEN: "G", Signal.AMBER: "y", Signal.RED: "r"}
"""SUMO's state letters of a one-link traffic light."""

ROLE_COLOURS = {
    Role.HELD: (255, 140, 0, 255),
    Role.FACILITATOR: (0, 120, 255, 255),
    Role.MEMBER: (220, 0, 220, 255),
    Role.NONE: (255, 255, 0, 255),
}
"""sumo-gui colour (RGBA) of each controller role: held ramp vehicles orange, F blue, platoon
members magenta; SUMO's default vehicle yellow otherwise."""
GUI_VIEW = "View #0"
"""sumo-gui's first view."""
GUI_ZOOM_PCT = 800.0
"""sumo-gui zoom (%): about 700 m across a 1400-pixel view, the ramp queue to the acceleration lane's end."""
GUI_CENTRE_X_M = -100.0
"""Where the sumo-gui view is centred, relative to MP (m): between the ramp's waiting area and the
acceleration lane."""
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


class Simulation(LoopReadings):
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
        self._dt_s = scenario.run.step_length_s
        self._steps_per_update = max(1, round(PROGRESS_EVERY_S / self._dt_s))
        """Simulation steps between two progress-bar updates."""
        self._edge_start = {e: self._geometry.edge_start_x_m(e) for e in self._geometry.edge_lengths_m()}
        self._edges_before_mp = {  # each stream's edges upstream of MP, downstream-first
            stream: tuple(reversed(self._geometry.route(stream)[:-2])) for stream in ("main", "ramp")
        }
        self._edges_down_first = {  # the acceleration lane and downstream, then the route's first edges
            stream: (MAIN_DOWN, ACC, *before) for stream, before in self._edges_before_mp.items()
        }
        self._shared_edges = frozenset(self._geometry.route("main")) & frozenset(self._geometry.route("ramp"))
        """Edges both streams drive on; every other edge carries one stream only (its route's)."""
        self._x: dict[str, float] = {}
        self._speed: dict[str, float] = {}
        self._stopped: dict[str, bool] = {}
        """What the facade read of a vehicle since SUMO last stepped or was last commanded
        (:meth:`_fresh`): a controller reads the same vehicle several times in one decision (stop
        states about 2 times in 3, positions and speeds 1 in 8-14; leaders never, so not kept)."""
        self._min_gap: dict[str, float] = {}
        """Each vehicle's minGap, read once: half the reads of a leader were of this constant."""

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
                importlib.import_module("comc_sim.metrics")
                self._alone.follow(lambda time_s: bar.update(int(time_s) - bar.n))
                bar.update(bar.total - bar.n)
            else:
                self._step_to_the_end(bar)
        self.close()
        wall_s = time.perf_counter() - self._wall_start_s
        from comc_sim import records

        return records.read_run(self.out_dir, self.scenario, self.seed, sumo_version(self.backend), wall_s)

    def _step_to_the_end(self, bar: tqdm[object]) -> None:
        """Step SUMO to the horizon, calling the controller after every decision period."""
        dt = self._dt_s
        total_steps = round(self.scenario.run.duration_s / dt)
        per_decision = max(1, round(self.controller.decision_period_s / dt))
        self.controller.start(self)
        step = 0
        shown = 0
        while step < total_steps:
            step = min(step + per_decision, total_steps)
            self._sumo.simulationStep(round(step * dt, 6))
            self._fresh()
            self._hand_back_teleported()
            self.controller.step(self)
            if step - shown >= self._steps_per_update or step == total_steps:
                bar.update(int(step * dt) - bar.n)
                shown = step

    def _fresh(self) -> None:
        """Forget every vehicle read: SUMO has stepped, or a command may have changed what it reports."""
        self._x.clear()
        self._speed.clear()
        self._stopped.clear()

    # --- the facade -------------------------------------------------------------------------------
    def time_s(self) -> float:
        """Current simulation time (s)."""
        return float(self._sumo.simulation.getTime())

    def step_length_s(self) -> float:
        """Simulation step (s)."""
        return self._dt_s

    def vehicles(self, stream: str) -> list[str]:
        """Vehicles of ``stream`` now in the network, downstream-first."""
        return self._on_edges(stream, self._edges_down_first[stream])

    def approaching(self, stream: str) -> list[str]:
        """Vehicles of ``stream`` not yet at MP (on its route's edges before MP), upstream-first."""
        return self._on_edges(stream, self._edges_before_mp[stream])[::-1]

    def _on_edges(self, stream: str, edges: tuple[str, ...]) -> list[str]:
        """Vehicles of ``stream`` on ``edges`` (listed downstream-first), downstream-first.

        The positions read to sort them are kept as what :meth:`x_m` reads (the same sum).
        """
        out: list[str] = []
        lane_position = self._sumo.vehicle.getLanePosition
        for edge in edges:
            on_edge = self._sumo.edge.getLastStepVehicleIDs(edge)
            if edge in self._shared_edges:
                on_edge = [v for v in on_edge if stream_of(v) == stream]
            position = dict(zip(on_edge, map(lane_position, on_edge), strict=True))
            start = self._edge_start[edge]
            # what _read_x_m would read now (a value already kept was read the same way)
            self._x.update((v, start + pos) for v, pos in position.items())
            out.extend(sorted(on_edge, key=position.__getitem__, reverse=True))
        return out

    def stream(self, veh: str) -> str:
        """Stream of the vehicle, main or ramp (from its id)."""
        return stream_of(veh)

    def is_cav(self, veh: str) -> bool:
        """Whether the vehicle is a CAV (from the run's demand)."""
        return veh not in self._hdvs

    def x_m(self, veh: str) -> float:
        """Front bumper's signed distance along its path to MP (negative upstream).

        NaN while SUMO teleports the vehicle (it is on no road then) or once it has left.
        """
        known = self._x.get(veh)
        if known is None:
            known = self._x[veh] = self._read_x_m(veh)
        return known

    def _read_x_m(self, veh: str) -> float:
        """:meth:`x_m` read from SUMO."""
        try:
            road = self._sumo.vehicle.getRoadID(veh)
        except self._sumo.TraCIException:  # no longer in the network
            return math.nan
        start = self._edge_start.get(road)
        if start is None:
            return math.nan
        return start + float(self._sumo.vehicle.getLanePosition(veh))

    def speed_mps(self, veh: str) -> float:
        """Current speed (m/s)."""
        known = self._speed.get(veh)
        if known is None:
            known = self._speed[veh] = float(self._sumo.vehicle.getSpeed(veh))
        return known

    def acceleration_mps2(self, veh: str) -> float:
        """Acceleration over the last simulation step (m/s^2)."""
        return float(self._sumo.vehicle.getAcceleration(veh))

    def on_acceleration_lane(self, veh: str) -> bool:
        """True on the dead-end lane 0 of the acceleration-lane edge."""
        return bool(self._sumo.vehicle.getRoadID(veh) == ACC and self._sumo.vehicle.getLaneIndex(veh) == 0)

    def leader(self, veh: str) -> tuple[str, float] | None:
        """(id, net bumper-to-bumper gap m) of the leader on the own lane, or None."""
        found = self._sumo.vehicle.getLeader(veh, LEADER_LOOKAHEAD_M)
        if not found or not found[0]:
            return None
        # TraCI reports the gap minus the follower's minGap; add it back for the physical gap.
        return str(found[0]), float(found[1]) + self._min_gap_m(veh)

    def _min_gap_m(self, veh: str) -> float:
        """The vehicle's minGap (m): its vType's, which no controller changes, so read once a run."""
        known = self._min_gap.get(veh)
        if known is None:
            known = self._min_gap[veh] = float(self._sumo.vehicle.getMinGap(veh))
        return known

    def departed(self) -> list[str]:
        """Vehicles that entered the network in the last simulation step."""
        return list(self._sumo.simulation.getDepartedIDList())

    def through_lane_neighbours(self, veh: str) -> tuple[tuple[str, float] | None, tuple[str, float] | None]:
        """(leader, follower) on the lane to the left, each (id, net bumper-to-bumper gap m) or None."""
        found: list[tuple[str, float] | None] = []
        for mode, gap_owner in ((0b010, veh), (0b000, None)):  # left leaders, then left followers
            near = self._sumo.vehicle.getNeighbors(veh, mode)
            if not near:
                found.append(None)
                continue
            other, gap = min(near, key=lambda pair: pair[1])
            # TraCI reports the gap minus the follower's minGap; add it back for the physical gap.
            follower = gap_owner if gap_owner is not None else other
            found.append((str(other), float(gap) + self._min_gap_m(follower)))
        return found[0], found[1]

    def _hold_place(self, x_m: float) -> tuple[str, float]:
        """(edge, lane position) of a hold at ``x_m``: on the ramp (< 0) or the acceleration lane (> 0)."""
        geo = self._geometry
        if -geo.ramp_m < x_m < 0:
            return geo.ramp_place(x_m)
        if 0 < x_m < geo.acc_lane_m:
            return ACC, x_m
        raise ValueError(
            f"hold position {x_m} m is neither on the ramp (-{geo.ramp_m:g}, 0) "
            f"nor on the acceleration lane (0, {geo.acc_lane_m:g})"
        )

    def hold(self, veh: str, x_m: float) -> bool:
        """Stop a ramp vehicle with its front bumper at ``x_m``, on the ramp or the acceleration lane.

        False (and no stop) when SUMO refuses because the vehicle is too close to brake for it.
        """
        edge, pos = self._hold_place(x_m)
        speed = float(self._sumo.vehicle.getSpeed(veh))
        room = x_m - self.x_m(veh)
        margin = HOLD_MARGIN_M if speed > 0.1 else 0.0
        if room < 0 or room < speed**2 / (2.0 * float(self._sumo.vehicle.getDecel(veh))) + margin:
            return False  # SUMO would accept it but later skip a stop it cannot brake for
        self._fresh()
        try:
            self._sumo.vehicle.setStop(veh, edge, pos=pos, laneIndex=0, duration=HOLD_DURATION_S)
        except self._sumo.TraCIException:
            return False
        return True

    def move_hold(self, veh: str, x_m: float) -> bool:
        """Move a held vehicle's stop downstream to ``x_m`` (resuming it first if it stands there)."""
        self._fresh()
        if self._sumo.vehicle.isStopped(veh):
            self._sumo.vehicle.resume(veh)
            return self.hold(veh, x_m)
        edge, pos = self._hold_place(x_m)
        try:
            self._sumo.vehicle.replaceStop(veh, 0, edge, pos=pos, laneIndex=0, duration=HOLD_DURATION_S)
        except self._sumo.TraCIException:
            return False
        return True

    def release(self, veh: str) -> None:
        """Resume a vehicle standing at its hold, or drop a hold it has not reached yet."""
        self._fresh()
        if self._sumo.vehicle.isStopped(veh):
            self._sumo.vehicle.resume(veh)
        elif self._sumo.vehicle.getStops(veh, 1):
            self._sumo.vehicle.replaceStop(veh, 0, "")

    def is_stopped(self, veh: str) -> bool:
        """True while the vehicle stands at its stop."""
        known = self._stopped.get(veh)
        if known is None:
            known = self._stopped[veh] = bool(self._sumo.vehicle.isStopped(veh))
        return known

    def set_speed(self, veh: str, speed_mps: float | None) -> None:
        """Command a speed; None hands the vehicle back to the model."""
        self._fresh()
        self._sumo.vehicle.setSpeed(veh, -1.0 if speed_mps is None else speed_mps)

    def slow_down(self, veh: str, speed_mps: float, duration_s: float) -> None:
        """Linear speed change over ``duration_s``, then normal driving."""
        self._fresh()
        self._sumo.vehicle.slowDown(veh, speed_mps, duration_s)

    def set_acceleration(self, veh: str, accel_mps2: float, duration_s: float) -> None:
        """Constant acceleration for ``duration_s``."""
        self._fresh()
        self._sumo.vehicle.setAcceleration(veh, accel_mps2, duration_s)

    def set_safe_speed(self, veh: str, on: bool) -> None:
        """Speed mode 31 (all checks) or 30 (all but the car-following safe speed, bit 0)."""
        self._fresh()
        self._sumo.vehicle.setSpeedMode(veh, SPEED_MODE_SAFE if on else SPEED_MODE_UNCAPPED)

    def set_lane_changes(self, veh: str, changes: LaneChanges) -> None:
        """The SUMO lane-change mode for ``changes`` (:data:`LANE_CHANGE_MODES`)."""
        self._fresh()
        self._sumo.vehicle.setLaneChangeMode(veh, LANE_CHANGE_MODES[changes])

    def change_lane(self, veh: str, lane: int, duration_s: float) -> None:
        """Request a change to ``lane`` for ``duration_s``."""
        self._fresh()
        self._sumo.vehicle.changeLane(veh, lane, duration_s)

    def geometry(self) -> CorridorGeometry:
        """The corridor's lengths and design speeds."""
        return self._geometry

    def mark(self, veh: str, role: Role) -> None:
        """Colour ``veh`` by its controller role in sumo-gui (:data:`ROLE_COLOURS`); nothing otherwise."""
        if self.backend is Backend.GUI:
            self._sumo.vehicle.setColor(veh, ROLE_COLOURS[role])

    def set_ramp_signal(self, signal: Signal) -> None:
        """The ramp meter's one signal (:data:`SIGNAL_STATES`)."""
        self._sumo.trafficlight.setRedYellowGreenState(METER_NODE, SIGNAL_STATES[signal])

    def loop_occupancy_pct(self, loop_id: str) -> float:
        """Occupancy (%) of a controller loop over its last completed interval."""
        return float(self._sumo.inductionloop.getLastIntervalOccupancy(loop_id))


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
    return run_folder.write_outputs(rec, controller, wall_start_s, mix)
