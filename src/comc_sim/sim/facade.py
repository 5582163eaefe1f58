"""The controller facade over a running SUMO (libsumo or traci), for :class:`comc_sim.sim.runner.Simulation`.

What a controller may read and command (:class:`comc_sim.controllers.base.Facade`): a mixin over
the SUMO handle the simulation holds. It imports neither libsumo nor traci, so the runner alone
chooses which drives the run. Reads are kept until SUMO steps, or until a stop command may change
what it reports (a resumed vehicle is no longer stopped at once); speed, mode and lane-change
commands take effect in SUMO's next step and change no read before it.
"""

from __future__ import annotations

import bisect
import math
from types import ModuleType

from comc_sim.controllers.base import LaneChanges, Role, Signal
from comc_sim.corridor.demand import stream_of
from comc_sim.corridor.network import ACC, MAIN_DOWN, MAIN_ROUTE, METER_NODE, CorridorGeometry
from comc_sim.sim.command_log import CommandLog
from comc_sim.sim.loops import (
    LANE_CHANGE_MODES,
    SPEED_MODE_CAP,
    SPEED_MODE_SAFE,
    SPEED_MODE_UNCAPPED,
    LoopReadings,
)

HOLD_DURATION_S = 1e5
"""Duration of a hold (s): until released."""

HOLD_MARGIN_M = 1.0
"""A moving vehicle's hold is refused unless it can brake for it at its decel with this to spare (m)."""
LEADER_LOOKAHEAD_M = 1000.0
"""How far :meth:`Simulation.leader` looks for a leader."""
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


class SumoFacade(LoopReadings):
    """The facade's reads and commands on the SUMO handle ``_sumo`` of a run on ``_geometry``."""

    _sumo: ModuleType
    _geometry: CorridorGeometry
    _dt_s: float
    _hdvs: set[str]
    _colour_roles: bool
    """Colour vehicles by their role (sumo-gui only)."""

    def _init_facade(self) -> None:
        """The corridor's edge tables and the empty read caches (the geometry is set)."""
        self._edge_start = {e: self._geometry.edge_start_x_m(e) for e in self._geometry.edge_lengths_m()}
        self._edges_before_mp = {  # each stream's edges upstream of MP, downstream-first
            stream: tuple(reversed(self._geometry.route(stream)[:-2])) for stream in ("main", "ramp")
        }
        self._edges_down_first = {  # the acceleration lane and downstream, then the route's first edges
            stream: (MAIN_DOWN, ACC, *before) for stream, before in self._edges_before_mp.items()
        }
        self._shared_edges = frozenset(self._geometry.route("main")) & frozenset(self._geometry.route("ramp"))
        """Edges both streams drive on; every other edge carries one stream only (its route's)."""
        geo = self._geometry
        self._merge_path: dict[str, tuple[str, ...]] = {}
        """On more than one lane, the SUMO lanes of each edge on the merge lane's path: the ramp, the
        acceleration lane and the merge lane (mainline lane 0); on one lane every edge is read whole."""
        if geo.multilane:
            for edge in self._edge_start:
                if edge in MAIN_ROUTE:
                    indices = (0, geo.acc_lane_index(0)) if edge == ACC else (0,)
                    self._merge_path[edge] = tuple(f"{edge}_{k}" for k in indices)
        lanes_read = {e: len(self._merge_path.get(e, ())) or geo.lanes(e) for e in self._edge_start}
        self._in_lane_order = frozenset(edge for edge, lanes in lanes_read.items() if lanes == 1)
        """Edges read as one lane, whose vehicles SUMO lists upstream first (:meth:`lane_vehicles`)."""
        self._x_start: dict[str, float] = {}
        """Where the edge starts that each vehicle listed on one of ``_in_lane_order`` is on (m from MP),
        until SUMO steps: its position is then one read away (:meth:`_read_x_m`)."""
        self._main_edges_down_first = tuple(reversed(MAIN_ROUTE))
        self._edge_length = geo.edge_lengths_m()
        self._x: dict[str, float] = {}
        self._speed: dict[str, float] = {}
        self._stopped: dict[str, bool] = {}
        """What the facade read of a vehicle since SUMO last stepped or a stop command was given
        (:meth:`_fresh`): a controller reads the same vehicle several times in one decision (stop
        states about 2 times in 3, positions and speeds 1 in 8-14; leaders never, so not kept)."""
        self._now_s: float | None = None
        """The time SUMO last stepped to (s); None before its first step."""
        self._whole_ms_steps = abs(self._dt_s * 1000.0 - round(self._dt_s * 1000.0)) < 1e-9
        """Whether the step is a whole number of milliseconds, so that the time can be kept, not read."""
        self._min_gap: dict[str, float] = {}
        """Each vehicle's minGap, read once: half the reads of a leader were of this constant."""
        self.calls = 0
        """Calls into SUMO's domains (reads, commands) so far: each read or command counts itself where it
        is made, a call a vehicle where a list is read (``libsumo_calls``; :mod:`.call_count` checks it)."""
        self.commands = CommandLog()
        """What each vehicle was commanded, for the collisions (:mod:`comc_sim.sim.command_log`)."""

    def _fresh(self) -> None:
        """Forget every vehicle read: SUMO has stepped, or a command may have changed what it reports."""
        self._x.clear()
        self._speed.clear()
        self._stopped.clear()

    def time_s(self) -> float:
        """Current simulation time (s), as SUMO reports it (kept by the runner, :meth:`_stepped`)."""
        if self._now_s is None:
            self.calls += 1
            return float(self._sumo.simulation.getTime())
        return self._now_s

    def _stepped(self, time_s: float) -> None:
        """SUMO has stepped to ``time_s`` (s): forget every vehicle read, and keep the time as SUMO has it.

        SUMO counts time in whole milliseconds (``TIME2STEPS``: x * 1000 + 0.5, truncated) and reports
        ms / 1000 (``STEPS2TIME``), so the time need not be read; with a step that is not a whole
        number of milliseconds SUMO steps past the target, and the time is read.
        """
        self._fresh()
        self._x_start.clear()
        self._now_s = math.floor(time_s * 1000.0 + 0.5) / 1000.0 if self._whole_ms_steps else None

    def step_length_s(self) -> float:
        """Simulation step (s)."""
        return self._dt_s

    def vehicles(self, stream: str) -> list[str]:
        """Vehicles of ``stream`` now on the merge lane's path, downstream-first.

        On one lane that is the whole network; on more, the ramp, the acceleration lane and the
        merge lane (mainline lane 0) only.
        """
        return self._on_edges(stream, self._edges_down_first[stream])

    def approaching(self, stream: str) -> list[str]:
        """Vehicles of ``stream`` not yet at MP (on its route's edges before MP), upstream-first."""
        return self._on_edges(stream, self._edges_before_mp[stream])[::-1]

    def _on_edges(self, stream: str, edges: tuple[str, ...]) -> list[str]:
        """Vehicles of ``stream`` on ``edges`` (listed downstream-first), downstream-first.

        An edge read as one lane comes in SUMO's order, reversed: its positions are read only when
        asked for. Any other edge's are read to sort them and kept as what :meth:`x_m` reads (the
        same sum).
        """
        out: list[str] = []
        lane_position = self._sumo.vehicle.getLanePosition
        for edge in edges:
            lanes = self._merge_path.get(edge)
            if lanes is None:
                self.calls += 1
                on_edge = self._sumo.edge.getLastStepVehicleIDs(edge)
            else:
                self.calls += len(lanes)
                on_edge = [v for lane in lanes for v in self._sumo.lane.getLastStepVehicleIDs(lane)]
            if edge in self._shared_edges:
                on_edge = [v for v in on_edge if stream_of(v) == stream]
            start = self._edge_start[edge]
            if edge in self._in_lane_order:
                self._x_start.update(dict.fromkeys(on_edge, start))
                out.extend(reversed(on_edge))
                continue
            self.calls += len(on_edge)
            position = dict(zip(on_edge, map(lane_position, on_edge), strict=True))
            # what _read_x_m would read now (a value already kept was read the same way)
            self._x.update((v, start + pos) for v, pos in position.items())
            out.extend(sorted(on_edge, key=position.__getitem__, reverse=True))
        return out

    def lane_vehicles(self, lane: int, from_x_m: float, to_x_m: float) -> list[str]:
        """Vehicles on mainline lane ``lane`` in the range, downstream first.

        SUMO keeps a lane's vehicles in the order of their positions, upstream first (the order
        ``lane.getLastStepVehicleIDs`` returns; ``tests/test_multilane_corridor.py`` checks it on a
        real run), so the range's ends are found by bisection: a few positions read per edge, not
        every vehicle's, and kept as what :meth:`x_m` reads. Only the edges that overlap the range are
        read.
        """
        geo, out, cache = self._geometry, [], self._x
        lane_position = self._sumo.vehicle.getLanePosition
        for edge in self._main_edges_down_first:
            start = self._edge_start[edge]
            if start > to_x_m or start + self._edge_length[edge] < from_x_m:
                continue
            index = geo.acc_lane_index(lane) if edge == ACC else lane
            self.calls += 1
            on_lane = self._sumo.lane.getLastStepVehicleIDs(f"{edge}_{index}")

            def x_of(veh: str, start: float = start) -> float:
                known = cache.get(veh)
                if known is None:
                    self.calls += 1
                    known = cache[veh] = start + float(lane_position(veh))  # what _read_x_m reads
                return known

            first = bisect.bisect_left(on_lane, from_x_m, key=x_of)
            after = bisect.bisect_right(on_lane, to_x_m, lo=first, key=x_of)
            out.extend(reversed(on_lane[first:after]))
        return out

    def main_lane(self, veh: str) -> int:
        """Mainline lane of the vehicle (0 the merge lane); -1 on ramp or acceleration lane, or once gone."""
        self.calls += 1
        try:
            road = self._sumo.vehicle.getRoadID(veh)
        except self._sumo.TraCIException:
            return -1
        if road not in MAIN_ROUTE:
            return -1
        self.calls += 1
        return self._geometry.main_lane_of(road, int(self._sumo.vehicle.getLaneIndex(veh)))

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
        """:meth:`x_m` read from SUMO (one read for a vehicle listed on a one-lane edge in this step)."""
        start = self._x_start.get(veh)
        if start is not None:
            self.calls += 1
            return start + float(self._sumo.vehicle.getLanePosition(veh))
        self.calls += 1
        try:
            road = self._sumo.vehicle.getRoadID(veh)
        except self._sumo.TraCIException:  # no longer in the network
            return math.nan
        start = self._edge_start.get(road)
        if start is None:
            return math.nan
        self.calls += 1
        return start + float(self._sumo.vehicle.getLanePosition(veh))

    def speed_mps(self, veh: str) -> float:
        """Current speed (m/s)."""
        known = self._speed.get(veh)
        if known is None:
            self.calls += 1
            known = self._speed[veh] = float(self._sumo.vehicle.getSpeed(veh))
        return known

    def acceleration_mps2(self, veh: str) -> float:
        """Acceleration over the last simulation step (m/s^2)."""
        self.calls += 1
        return float(self._sumo.vehicle.getAcceleration(veh))

    def on_acceleration_lane(self, veh: str) -> bool:
        """True on the dead-end lane 0 of the acceleration-lane edge."""
        self.calls += 1
        if self._sumo.vehicle.getRoadID(veh) != ACC:
            return False
        self.calls += 1
        return bool(self._sumo.vehicle.getLaneIndex(veh) == 0)

    def leader(self, veh: str) -> tuple[str, float] | None:
        """(id, net bumper-to-bumper gap m) of the leader on the own lane, or None."""
        self.calls += 1
        found = self._sumo.vehicle.getLeader(veh, LEADER_LOOKAHEAD_M)
        if not found or not found[0]:
            return None
        # TraCI reports the gap minus the follower's minGap; add it back for the physical gap.
        return str(found[0]), float(found[1]) + self._min_gap_m(veh)

    def _min_gap_m(self, veh: str) -> float:
        """The vehicle's minGap (m): its vType's, which no controller changes, so read once a run."""
        known = self._min_gap.get(veh)
        if known is None:
            self.calls += 1
            known = self._min_gap[veh] = float(self._sumo.vehicle.getMinGap(veh))
        return known

    def departed(self) -> list[str]:
        """Vehicles that entered the network in the last simulation step."""
        self.calls += 1
        return list(self._sumo.simulation.getDepartedIDList())

    def through_lane_neighbours(self, veh: str) -> tuple[tuple[str, float] | None, tuple[str, float] | None]:
        """(leader, follower) on the lane to the left, each (id, net bumper-to-bumper gap m) or None."""
        found: list[tuple[str, float] | None] = []
        for mode, gap_owner in ((0b010, veh), (0b000, None)):  # left leaders, then left followers
            self.calls += 1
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
        self.calls += 1
        speed = float(self._sumo.vehicle.getSpeed(veh))
        room = x_m - self.x_m(veh)
        margin = HOLD_MARGIN_M if speed > 0.1 else 0.0
        if room < 0:
            return False
        self.calls += 1
        if room < speed**2 / (2.0 * float(self._sumo.vehicle.getDecel(veh))) + margin:
            return False  # SUMO would accept it but later skip a stop it cannot brake for
        self._fresh()
        self.calls += 1
        try:
            self._sumo.vehicle.setStop(veh, edge, pos=pos, laneIndex=0, duration=HOLD_DURATION_S)
        except self._sumo.TraCIException:
            return False
        self.commands.note(veh, self.time_s(), "hold", held=True)
        return True

    def move_hold(self, veh: str, x_m: float) -> bool:
        """Move a held vehicle's stop downstream to ``x_m`` (resuming it first if it stands there)."""
        self._fresh()
        self.calls += 1
        if self._sumo.vehicle.isStopped(veh):
            self.calls += 1
            self._sumo.vehicle.resume(veh)
            self.commands.note(veh, self.time_s(), "resume", held=False)  # until the new hold is taken
            return self.hold(veh, x_m)
        edge, pos = self._hold_place(x_m)
        self.calls += 1
        try:
            self._sumo.vehicle.replaceStop(veh, 0, edge, pos=pos, laneIndex=0, duration=HOLD_DURATION_S)
        except self._sumo.TraCIException:
            return False
        self.commands.note(veh, self.time_s(), "move_hold", held=True)
        return True

    def release(self, veh: str) -> None:
        """Resume a vehicle standing at its hold, or drop a hold it has not reached yet."""
        self._fresh()
        self.calls += 2  # whether it stands, then what ends its hold
        if self._sumo.vehicle.isStopped(veh):
            self._sumo.vehicle.resume(veh)
        elif self._sumo.vehicle.getStops(veh, 1):
            self.calls += 1
            self._sumo.vehicle.replaceStop(veh, 0, "")
        self.commands.note(veh, self.time_s(), "release", held=False)

    def is_stopped(self, veh: str) -> bool:
        """True while the vehicle stands at its stop."""
        known = self._stopped.get(veh)
        if known is None:
            self.calls += 1
            known = self._stopped[veh] = bool(self._sumo.vehicle.isStopped(veh))
        return known

    def set_speed(self, veh: str, speed_mps: float | None) -> None:
        """Command a speed; None hands the vehicle back to the model."""
        self.calls += 1
        self._sumo.vehicle.setSpeed(veh, -1.0 if speed_mps is None else speed_mps)
        self.commands.note(veh, self.time_s(), "set_speed", speed=speed_mps is not None)

    def slow_down(self, veh: str, speed_mps: float, duration_s: float) -> None:
        """Linear speed change over ``duration_s``, then normal driving."""
        self.calls += 1
        self._sumo.vehicle.slowDown(veh, speed_mps, duration_s)
        self.commands.note(veh, self.time_s(), "slow_down", timed_speed_s=duration_s)

    def set_acceleration(self, veh: str, accel_mps2: float, duration_s: float) -> None:
        """Constant acceleration for ``duration_s``."""
        self.calls += 1
        self._sumo.vehicle.setAcceleration(veh, accel_mps2, duration_s)
        self.commands.note(veh, self.time_s(), "set_acceleration", timed_speed_s=duration_s)

    def set_safe_speed(self, veh: str, on: bool) -> None:
        """Speed mode 31 (all checks) or 30 (all but the car-following safe speed, bit 0)."""
        self.calls += 1
        self._sumo.vehicle.setSpeedMode(veh, SPEED_MODE_SAFE if on else SPEED_MODE_UNCAPPED)
        self.commands.note(veh, self.time_s(), "set_safe_speed", own_speed_mode=on)

    def cap_speed(self, veh: str) -> None:
        """Speed mode 27 (:data:`SPEED_MODE_CAP`): commands cap the model's speed, braking unlimited."""
        self.calls += 1
        self._sumo.vehicle.setSpeedMode(veh, SPEED_MODE_CAP)
        self.commands.note(veh, self.time_s(), "cap_speed", own_speed_mode=False)

    def set_lane_changes(self, veh: str, changes: LaneChanges) -> None:
        """The SUMO lane-change mode for ``changes`` (:data:`LANE_CHANGE_MODES`)."""
        self.calls += 1
        self._sumo.vehicle.setLaneChangeMode(veh, LANE_CHANGE_MODES[changes])
        own = changes is LaneChanges.DEFAULT
        self.commands.note(veh, self.time_s(), f"lane_changes {changes.value}", own_lane_changes=own)

    def change_lane(self, veh: str, lane: int, duration_s: float) -> None:
        """Request a change to SUMO lane index ``lane`` of the vehicle's edge for ``duration_s``."""
        self.calls += 1
        self._sumo.vehicle.changeLane(veh, lane, duration_s)
        self.commands.note(veh, self.time_s(), "change_lane", timed_lane_s=duration_s)

    def geometry(self) -> CorridorGeometry:
        """The corridor's lengths and design speeds."""
        return self._geometry

    def mark(self, veh: str, role: Role) -> None:
        """Colour ``veh`` by its controller role in sumo-gui (:data:`ROLE_COLOURS`); nothing otherwise."""
        if self._colour_roles:
            self.calls += 1
            self._sumo.vehicle.setColor(veh, ROLE_COLOURS[role])

    def set_ramp_signal(self, signal: Signal) -> None:
        """The ramp meter's one signal (:data:`SIGNAL_STATES`)."""
        self.calls += 1
        self._sumo.trafficlight.setRedYellowGreenState(METER_NODE, SIGNAL_STATES[signal])

    def loop_occupancy_pct(self, loop_id: str) -> float:
        """Occupancy (%) of a controller loop over its last completed interval."""
        self.calls += 1
        return float(self._sumo.inductionloop.getLastIntervalOccupancy(loop_id))

