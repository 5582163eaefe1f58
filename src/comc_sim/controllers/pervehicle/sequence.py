"""What both per-vehicle strategies share: one merging sequence, the ramp vehicles' merges, hand-back.

Vehicles of both roads join the sequence in the order they pass their road's control point (the
strategy says where: the same distance from MP, or the same free-flow time). A strategy
(:class:`SequenceController` subclass) says what speed a vehicle of the sequence is given and when
it is done. Commanded speeds brake at most at :data:`COMMAND_DECEL_MPS2` and are upper bounds
only: W99 still follows the real leader and may brake harder than a command for it, as without one
(:meth:`~comc_sim.controllers.base.Facade.cap_speed`). A ramp vehicle makes no lane change of its
own before its merge; past MP it is asked to merge whenever CoMC's merge rules find the gap beside
it free, the through-lane vehicle behind it makes room, and near the acceleration lane's end it is
handed back to SUMO's own lane changing; one left standing at the lane's end gets a stop from the
through lane. Every uncommanded vehicle of the corridor in a queue is kept off W99's last-moment
braking and from creeping (:mod:`.guards`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import pandas as pd

from comc_sim.config import ConfigError
from comc_sim.controllers.base import NO_NEEDS, Facade, LaneChanges, Role, SumoNeeds
from comc_sim.controllers.comc.guards import merge_gap_ahead_m, merge_gap_m
from comc_sim.controllers.pervehicle.guards import COMMAND_DECEL_MPS2, CREEP_MPS, QueueGuard
from comc_sim.controllers.pervehicle.profile import Bounds, clamp_speed_mps, crossing_time_s, follow_speed_mps
from comc_sim.planner.inputs import PlannerParams

PROJECTION_MARGIN_M = 3.0
"""A gap kept by a speed command to a vehicle ahead (a projection, or a ramp vehicle waiting for its
merge) is W99's following distance CC0 + CC1 v plus this (m): W99 itself follows about 3 m above it
(cc2 = 8 m, SUMO-NOTES), and a ramp vehicle merges only with the whole following distance ahead and
behind; at CC0 + CC1 v exactly, half the ramp vehicles waited for a gap to the lane's end
(virtual-platoon, 2C, seed 1, 1800 s: 104 of 221)."""

ROOM_RELAX_S = 2.0
"""A through-lane vehicle making room for a ramp vehicle beside it closes the error of its gap in
about this time (s; virtual-platoon's default ``gap_relax_s``)."""

HAND_BACK_M = 80.0
"""A ramp vehicle still on the acceleration lane this far before its end is handed back to SUMO's own
lane changing (counted as a late merge) (m): LC2013 then merges it as in the base case."""

STRANDED_SEARCH_M = 500.0
"""The through lane is searched this far behind a stranded ramp vehicle for one that can stop short of
it braking at :data:`COMMAND_DECEL_MPS2` (m): from 30 m/s that takes 450 m."""


@dataclass
class Entry:
    """One vehicle of the merging sequence and what happened to it (a row of ``sequence.parquet``)."""

    veh: str
    stream: str
    order: int
    entered_s: float
    """When it passed its road's control point (estimated from where it was found)."""
    slot_s: float = math.nan
    """fifo-optimal: its assigned merging-zone entry time."""
    fits: bool = True
    """fifo-optimal: whether its profile kept the bounds at the assigned time."""
    reached_mp_s: float = math.nan
    merged_s: float = math.nan
    merged_x_m: float = math.nan
    late_merge: bool = False
    released_s: float = math.nan
    commanded: bool = False
    asked_merge: bool = False
    done: bool = False


class SequenceController:
    """Base of the per-vehicle strategies: registration at the control points, merges, hand-back."""

    name = "sequence"
    decision_period_s = 0.1
    needs: SumoNeeds = NO_NEEDS

    def __init__(self, params: PlannerParams, zone_m: float, main_zone_m: float) -> None:
        """``zone_m``, ``main_zone_m``: the ramp's and the mainline's control points, upstream of MP (m)."""
        self.params = params
        self.zone_m = zone_m
        self.main_zone_m = main_zone_m
        self.accepting = True
        """Whether vehicles join the sequence (adaptive CoMC turns it off while CoMC runs)."""
        self.excluded: Callable[[str], bool] = lambda veh: False
        """Vehicles another controller drives (adaptive CoMC's queue): never joined."""
        self.order: list[Entry] = []
        """The sequence from its oldest entry not done, in order."""
        self.log: list[Entry] = []
        self._known: dict[str, Entry] = {}
        self._count = 0
        self._dt_s = 0.1
        self.guard = QueueGuard(params, self._dt_s)
        self._making_room: set[str] = set()
        """Through-lane vehicles slowed for a ramp vehicle past MP."""
        self.room_steps = 0
        self._late: list[str] = []
        """Ramp vehicles handed back, while on the acceleration lane."""
        self._stranded: tuple[str, str] | None = None
        """(stranded ramp vehicle, the through-lane vehicle stopping for it)."""
        self._asked_stranded: set[str] = set()
        """Handed-back ramp vehicles asked to merge from the lane's end (lane changes on request only)."""
        self.stranded_rooms = 0
        """Stops given: each time a through-lane vehicle is chosen to stop for a stranded ramp vehicle."""

    # ---- set-up and the step ---------------------------------------------------------------------
    def start(self, sim: Facade) -> None:
        """One mainline lane only, and the control points on the corridor."""
        self._dt_s = max(sim.step_length_s(), self.decision_period_s)
        self.guard.dt_s = self._dt_s
        geo = sim.geometry()
        if geo.multilane:
            raise ConfigError(
                f"controller {self.name!r} drives a one-lane freeway only ([network] main_lanes = "
                f"{geo.main_lanes}); allowed main_lanes = 1"
            )
        if self.main_zone_m > geo.upstream_m:
            most_m = geo.upstream_m * self.zone_m / self.main_zone_m
            raise ConfigError(
                f"the ramp's control point {self.zone_m:g} m upstream of MP puts the mainline's "
                f"{self.main_zone_m:g} m upstream: before the mainline's start ([network] upstream_m = "
                f"{geo.upstream_m:g} m); allowed a ramp control point <= {most_m:g} m"
            )

    @property
    def idle(self) -> bool:
        """No vehicle in the strategy's hands (a through-lane vehicle stopping for a stranded one too)."""
        if self._stranded is not None:
            return False
        return not any(e.commanded or (e.stream == "ramp" and not e.done) for e in self.order)

    def step(self, sim: Facade) -> None:
        """Forget who left, register who passed a control point, then command the sequence."""
        now = sim.time_s()
        for veh in sim.left():
            self.guard.left(veh)
            self._making_room.discard(veh)
            entry = self._known.get(veh)
            if entry is not None and not entry.done:
                entry.done, entry.released_s = True, now
        if self.accepting:
            self._register(sim, now)
        room = self._room_caps(sim)
        for index, entry in enumerate(self.order):
            if entry.done:
                continue
            if entry.stream == "ramp":
                self._merge(sim, now, entry)
                if entry.done:
                    continue
            if self._finished(sim, entry):
                self._release(sim, now, entry)
                continue
            speed = self._command(sim, now, index, entry)
            cap = room.pop(entry.veh, None)
            if cap is not None:
                speed = cap if speed is None else min(speed, cap)
            slow = speed is not None and sim.speed_mps(entry.veh) < CREEP_MPS
            if slow and self.guard.creeping(sim, entry.veh):  # a command keeps W99 from creeping no more
                speed = max(0.0, sim.speed_mps(entry.veh) - COMMAND_DECEL_MPS2 * self._dt_s)
            if speed is not None:
                sim.set_speed(entry.veh, self.guard.cap_command(sim, entry.veh, speed))
                entry.commanded = True
                self.guard.forget(entry.veh)
            elif entry.commanded:
                sim.set_speed(entry.veh, None)
                entry.commanded = False
        for veh, cap in room.items():  # vehicles out of the sequence's hands
            sim.set_speed(veh, self.guard.cap_command(sim, veh, cap))
            self.guard.forget(veh)

        def commanded() -> set[str]:
            return {e.veh for e in self.order if e.commanded} | self._making_room

        self.guard.step(sim, now, commanded, self.excluded, lambda veh: self._let_go(sim, veh))
        while self.order and self.order[0].done and self._may_forget(self.order[0]):
            self.order.pop(0)

    def _let_go(self, sim: Facade, veh: str) -> None:
        """A creep stop of ``veh`` ended: back to the strategy's speed mode if it is in its hands."""
        entry = self._known.get(veh)
        if entry is not None and not entry.done:
            sim.cap_speed(veh)

    # ---- the strategy's part ---------------------------------------------------------------------
    def _admit(self, sim: Facade, now: float, entry: Entry) -> None:
        """A vehicle has joined the sequence (fifo-optimal assigns its time here)."""

    def _command(self, sim: Facade, now: float, index: int, entry: Entry) -> float | None:
        """The speed to command now; None for none (SUMO's own driving)."""
        raise NotImplementedError

    def _finished(self, sim: Facade, entry: Entry) -> bool:
        """Whether the vehicle is done with (mainline) or has merged and is done (ramp)."""
        raise NotImplementedError

    def _may_forget(self, entry: Entry) -> bool:
        """Whether a done entry at the sequence's head may leave it (a virtual leader may still lead)."""
        return True

    def bounds(self, sim: Facade, veh: str) -> Bounds:
        """Speed and acceleration bounds of a vehicle where it is (the ramp's speed on the ramp)."""
        geo = sim.geometry()
        on_ramp = sim.stream(veh) == "ramp" and sim.x_m(veh) < 0
        v_max = geo.ramp_speed_mps if on_ramp else geo.main_speed_mps
        return Bounds(v_max, self.params.a_max, COMMAND_DECEL_MPS2)

    # ---- registration, merges, hand-back -------------------------------------------------------
    def _register(self, sim: Facade, now: float) -> None:
        found: list[tuple[float, str, str]] = []
        for stream, veh in self._candidates(sim):
            if veh in self._known or self.excluded(veh) or not sim.is_cav(veh):
                continue
            point = -self.main_zone_m if stream == "main" else -self.zone_m
            found.append((crossing_time_s(now, sim.x_m(veh), point, sim.speed_mps(veh)), stream, veh))
        for entered, stream, veh in sorted(found):
            entry = Entry(veh, stream, self._count, entered)
            self._count += 1
            self._known[veh] = entry
            self.order.append(entry)
            self.log.append(entry)
            sim.cap_speed(veh)
            if stream == "ramp":
                sim.set_lane_changes(veh, LaneChanges.NONE)  # it merges when asked to, in its turn
            sim.mark(veh, Role.MEMBER)
            self._admit(sim, now, entry)

    def _candidates(self, sim: Facade) -> list[tuple[str, str]]:
        """(stream, vehicle) between each road's control point and MP."""
        out = [("main", veh) for veh in sim.lane_vehicles(0, -self.main_zone_m, 0.0)]
        for veh in sim.approaching("ramp"):
            x = sim.x_m(veh)
            if -self.zone_m <= x < 0:
                out.append(("ramp", veh))
        return out

    def _merge(self, sim: Facade, now: float, entry: Entry) -> None:
        """A ramp vehicle past MP: ask for its merge, for one step, whenever the through lane's gap is free.

        Free by CoMC's rules for a late merger: the whole W99 following distance ahead, closing
        speed shed at b (:func:`~comc_sim.controllers.comc.guards.merge_gap_ahead_m`), and behind
        (:meth:`_gap_behind_m`). With half of it, W99
        followers braked at 9 m/s^2 behind ramp vehicles that merged just ahead of them
        (fifo-optimal, 2C, seed 1, 1800 s); with SUMO's own gap rules (a standing request in the
        courteous mode) ramp vehicles waited beside the gaps made for them: 8 of 49 in 400 s reached
        the lane's end (virtual-platoon, 2C, seed 1).
        """
        veh = entry.veh
        x = sim.x_m(veh)
        if x < 0 or not math.isfinite(x):
            return
        if math.isnan(entry.reached_mp_s):
            entry.reached_mp_s = now
        if not math.isnan(entry.merged_s):
            return
        if not sim.on_acceleration_lane(veh):
            entry.merged_s, entry.merged_x_m = now, x
            return
        if x >= sim.geometry().acc_lane_m - HAND_BACK_M:
            entry.late_merge = True
            self._release(sim, now, entry)
            self._late.append(veh)
            return
        if self._gap_free(sim, veh):
            if not entry.asked_merge:
                sim.set_lane_changes(veh, LaneChanges.COMMANDED)
                entry.asked_merge = True
            sim.change_lane(veh, 1, self._dt_s)

    def _gap_free(self, sim: Facade, veh: str) -> bool:
        """Whether the through lane beside ``veh`` has CoMC's merge gaps ahead and behind."""
        ahead, behind = sim.through_lane_neighbours(veh)
        v = sim.speed_mps(veh)
        if not self._free_ahead(sim, ahead, v):
            return False
        return behind is None or behind[1] >= self._gap_behind_m(sim.speed_mps(behind[0]), v)

    def _free_ahead(self, sim: Facade, ahead: tuple[str, float] | None, veh_mps: float) -> bool:
        """Whether the through-lane gap ahead of a ramp vehicle is CoMC's merge gap ahead."""
        if ahead is None:
            return True
        return ahead[1] >= merge_gap_ahead_m(veh_mps, sim.speed_mps(ahead[0]), True, self.params)

    def _gap_behind_m(self, follower_mps: float, veh_mps: float) -> float:
        """The gap a merge needs behind: CoMC's late-merge gap, its closing speed shed by the follower alone.

        The follower is W99, which does not know the merger will accelerate: closing in on a new
        leader within CC0 + CC1 v plus the distance to shed the closing speed at b, W99 brakes at
        d v^2 / 2 over what is left of it, and at 9 m/s^2 with nothing left. With CoMC's 2 b, a
        ramp vehicle that merged into such a gap ahead of another that had merged and was
        accelerating behind it braked that one at 9 m/s^2 (virtual-platoon, 1A, seed 305,
        t = 1013.4 s). One step of closing and of the follower's acceleration is added: SUMO makes
        the change in the next step.
        """
        p = self.params
        closing = max(0.0, follower_mps - veh_mps)
        step_m = (closing + p.cc1 * p.a_max) * self._dt_s
        return merge_gap_m(follower_mps, veh_mps, True, p, leader_free=False) + step_m

    def _room_caps(self, sim: Facade) -> dict[str, float]:
        """Speed caps of the through-lane vehicles behind the sequence's ramp vehicles past MP, not merged.

        Each keeps W99's following distance (plus :data:`PROJECTION_MARGIN_M`) to the ramp vehicle
        beside it, braking at most at :data:`COMMAND_DECEL_MPS2`, as a virtual-platoon follower keeps
        it to a projection, until the ramp vehicle has merged or is handed back (room also for those
        handed back, standing at the lane's end, stopped the through lane behind them: virtual-platoon,
        2C, seed 7, overall delay 115 s against 15 s, and a teleport). Without it a ramp vehicle that had
        missed its turn stopped at the lane's end beside a through lane at 30 m/s and waited there
        for SUMO's teleport (fifo-optimal, 2C, seed 1, t = 1839-2147 s), and the ramp vehicles
        behind it queued. Only while the gap ahead of the ramp vehicle is free: room behind one that
        cannot merge for the vehicle ahead held through-lane vehicles each for the ramp vehicle beside
        it, standing, until SUMO's teleport (virtual-platoon, 1B, seed 1, t = 4240-4543 s).
        """
        p, caps = self.params, dict[str, float]()
        for entry in self.order:
            ramp = entry.veh
            x = sim.x_m(ramp) if entry.stream == "ramp" and not entry.done else math.nan
            if not (math.isfinite(x) and x >= 0 and math.isnan(entry.merged_s)):
                continue
            ahead, behind = sim.through_lane_neighbours(ramp)
            if behind is None or self.excluded(behind[0]):
                continue
            if not self._free_ahead(sim, ahead, sim.speed_mps(ramp)):
                continue
            veh, gap = behind
            speed, lead_v = sim.speed_mps(veh), sim.speed_mps(ramp)
            bounds = self.bounds(sim, veh)
            target = follow_speed_mps(
                gap, speed, lead_v, p.cc0 + PROJECTION_MARGIN_M, p.cc1, ROOM_RELAX_S, bounds.b_mps2
            )
            if target >= bounds.v_max_mps and veh not in self._making_room:
                continue
            cap = clamp_speed_mps(target, speed, self._dt_s, bounds)
            if cap < caps.get(veh, math.inf):  # behind two of them: room for the nearer one too
                caps[veh] = cap
        self._stranded_room(sim, caps)
        for veh in self._making_room - set(caps):
            known = self._known.get(veh)
            if math.isfinite(sim.x_m(veh)) and (known is None or known.done):
                sim.set_speed(veh, None)
                sim.set_safe_speed(veh, True)
        for veh in set(caps) - self._making_room:
            known = self._known.get(veh)
            if known is None or known.done:
                sim.cap_speed(veh)
        self._making_room = set(caps)
        self.room_steps += len(caps)
        return caps

    def _stranded_room(self, sim: Facade, caps: dict[str, float]) -> None:
        """A stop for the handed-back ramp vehicle standing at the acceleration lane's end, and its merge.

        LC2013's followers did not let it in beside a through lane flowing at 20 m/s: it stood there
        until SUMO's teleport (fifo-optimal, 1C, seed 10, t = 6255-6562 s; 2C, seeds 1, 3, 5), and
        the handed-back vehicles that stood at the lane's end in 2C stood there for 46-88 s (median of
        a run). The nearest through-lane vehicle behind it that can still stop short of it (W99's
        following distance plus :data:`PROJECTION_MARGIN_M`) braking at :data:`COMMAND_DECEL_MPS2` is
        capped so that it can, until the ramp vehicle has merged or it has passed; the vehicles nearer,
        that cannot, drive by, and the gap they leave is usually CoMC's merge gap before it has had to
        brake. The ramp vehicle is asked to merge whenever CoMC's merge rules find its gaps free, as
        before hand-back. Only the vehicle at the lane's end: the next one moves up after it.
        """
        still: list[str] = []
        for veh in self._late:
            if math.isfinite(sim.x_m(veh)) and sim.on_acceleration_lane(veh):
                still.append(veh)
                continue
            if veh in self._asked_stranded and math.isfinite(sim.x_m(veh)):
                sim.set_lane_changes(veh, LaneChanges.DEFAULT)  # merged
            self._asked_stranded.discard(veh)
        self._late = still
        # only the front one is ever asked: on one lane the front changes only when it has merged or left
        front = max(self._late, key=sim.x_m, default=None)
        held = self._stranded
        if front is None or (held is not None and held[0] != front):
            held = self._stranded = None
        if front is None or (held is None and sim.speed_mps(front) >= CREEP_MPS):
            return
        if self._gap_free(sim, front):
            if front not in self._asked_stranded:
                sim.set_lane_changes(front, LaneChanges.COMMANDED)
                self._asked_stranded.add(front)
            sim.change_lane(front, 1, self._dt_s)
        p, x = self.params, sim.x_m(front)
        stand_m = p.cc0 + PROJECTION_MARGIN_M

        def gap_m(veh: str) -> float:
            return x - p.length - sim.x_m(veh)

        maker = held[1] if held is not None else None
        if maker is not None and (gap_m(maker) <= 0 or self.excluded(maker)):
            maker = None  # it has passed, or another controller has taken it
        if maker is None:
            for veh in sim.lane_vehicles(0, x - STRANDED_SEARCH_M, x):
                v = sim.speed_mps(veh)
                room = gap_m(veh) - stand_m - p.cc1 * v
                if room <= 0 or self.excluded(veh) or not sim.is_cav(veh):
                    continue
                if v**2 <= 2 * COMMAND_DECEL_MPS2 * room:
                    maker = veh
                    break
        if maker is None:
            self._stranded = None
            return
        if held is None:
            self.stranded_rooms += 1
        self._stranded = (front, maker)
        speed, bounds = sim.speed_mps(maker), self.bounds(sim, maker)
        target = follow_speed_mps(gap_m(maker), speed, 0.0, stand_m, p.cc1, ROOM_RELAX_S, COMMAND_DECEL_MPS2)
        caps[maker] = min(caps.get(maker, math.inf), clamp_speed_mps(target, speed, self._dt_s, bounds))

    def _release(self, sim: Facade, now: float, entry: Entry) -> None:
        """Back to SUMO's own driving: no speed command, its own lane changes."""
        veh = entry.veh
        if entry.commanded:
            sim.set_speed(veh, None)
            entry.commanded = False
        sim.set_safe_speed(veh, True)
        if entry.stream == "ramp":
            sim.set_lane_changes(veh, LaneChanges.DEFAULT)
        sim.mark(veh, Role.NONE)
        entry.done, entry.released_s = True, now

    # ---- results -------------------------------------------------------------------------------------
    def tables(self) -> dict[str, pd.DataFrame]:
        """``sequence``: every vehicle of the sequence, in order, and what happened to it."""
        internal = ("commanded", "asked_merge", "done")
        rows = [{k: v for k, v in asdict(e).items() if k not in internal} for e in self.log]
        return {"sequence": pd.DataFrame(rows)}

    def summary(self) -> dict[str, object]:
        """How many were sequenced, how many ramp vehicles merged late (handed back)."""
        ramp = [e for e in self.log if e.stream == "ramp"]
        return {
            "controller": self.name,
            "sequenced": len(self.log),
            "sequence_late_merges": sum(e.late_merge for e in ramp),
            "sequence_merged": sum(not math.isnan(e.merged_s) for e in ramp),
            "creep_stops": self.guard.creep_stops,
            "room_steps": self.room_steps,
            "stranded_rooms": self.stranded_rooms,
            "approach_stops": self.guard.approach_stops,
        }
