"""CoMC on more than one mainline lane: who keeps their lane, the protected gap, courtesy changes.

Beside the five steps, on a freeway of N > 1 lanes (docs/multilane.md):

- **F keeps the merge lane** from its appointment to EM (no change of its own): its slowdown is
  what creates the gap there. Merged members keep it from their merge to EM
  (:attr:`.merge.Merging.hold_lane`).
- **The protected gap.** From SC to EM, the lane-1 vehicles beside the stretch between F and the
  leader it had at SC make no change of their own, so none cuts into the gap; they get their own
  lane changes back once they are past it. Every vehicle that nevertheless appears on the merge
  lane in that stretch, not a member and not there at SC, is counted as an intrusion.
- **Courtesy changes.** At the plan's flow c, merge-lane CAVs in a zone upstream of F's braking
  point are asked to move one lane left, into a gap that respects the other drivers' braking
  (:attr:`LaneChanges.COURTEOUS`); a request not carried out by the zone's end is given up and
  counted. A vehicle that moved keeps lane 1 until EM: LC2013 would keep right again at once
  (SUMO #14221).
- Merge-lane followers of F may still move left on their own: they are not controlled.

Nothing here runs on one lane: the controller builds it only for N > 1.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from comc_sim.controllers.base import Facade
from comc_sim.controllers.comc.locks import LaneLocks
from comc_sim.controllers.comc.state import Cycle, CyclePhase, FacilitatorState

PROTECT_BEHIND_M = 10.0
"""The protected stretch begins this far behind F's front bumper (m): a lane-1 vehicle that far back
closes about 1.5 m a decision step at a 15 m/s speed difference, and is held before it is beside F."""

PROTECT_AHEAD_M = 5.0
"""... and ends this far ahead of the front bumper of F's leader at SC (m)."""

PROTECT_MAX_M = 600.0
"""Longest stretch protected ahead of F (m), when F had no leader at SC or it has gone: longer
than any created gap (G_create at most about 25 s at v_C); ``sim.lanes.PROTECTED_AHEAD_M`` checks it."""

COURTESY_CREDIT_CAP = 2.0
"""Courtesy requests that may pile up while no candidate is in the zone (vehicles)."""

COURTESY_MIN_ZONE_M = 50.0
"""A courtesy zone shorter than this, after fitting it on the upstream mainline, is not used (m)."""

ENTRY_CLEAR_M = 100.0
"""The courtesy zone and the lane discipline begin at least this far from the mainline entry (m):
insertion and the first lane choices happen there."""


@dataclass
class LaneCounters:
    """What the multi-lane rules did, for ``summary.json``."""

    courtesy_asked: int = 0
    courtesy_moved: int = 0
    courtesy_failed: int = 0
    """Requests not carried out by the zone's end (no gap on lane 1), given up."""
    courtesy_first_s: float = math.nan
    courtesy_last_s: float = math.nan
    gap_held_vehicles: int = 0
    """Lane-1 vehicles whose own lane changes were suspended beside a protected gap."""
    discipline_held: int = 0
    """Lane-1 vehicles held off the merge lane from the mainline's entry to EM (:class:`LaneDiscipline`)."""
    gap_intrusions: int = 0
    intruders: list[str] = field(default_factory=list)


@dataclass
class _Watch:
    """One protected gap: its cycle and who may be in it."""

    allowed: set[str]
    """Merge-lane vehicles ahead of F at SC (within ``PROTECT_MAX_M``), and the members."""
    beside: set[str] = field(default_factory=set)


class GapProtection:
    """The protected gap of every released cycle, from SC to EM."""

    def __init__(self, locks: LaneLocks, counters: LaneCounters) -> None:
        self._locks = locks
        self._counters = counters
        self._watches: dict[int, _Watch] = {}

    def step(self, sim: Facade, cycles: list[Cycle]) -> None:
        """Hold the lane-1 vehicles beside each protected gap; count intruders; release the rest."""
        live: set[int] = set()
        for c in cycles:
            if c.phase is not CyclePhase.RELEASED or c.facilitator_state is FacilitatorState.DONE:
                continue
            x_f = sim.x_m(c.facilitator)
            if math.isnan(x_f):
                continue
            top = self._top_m(sim, c, x_f)
            watch = self._watches.get(c.index)
            if watch is None:  # F has just passed SC
                ahead = set(sim.lane_vehicles(0, x_f + 0.01, x_f + PROTECT_MAX_M))
                watch = self._watches[c.index] = _Watch(ahead | {m.veh for m in c.members})
            live.add(c.index)
            beside = set(sim.lane_vehicles(1, x_f - PROTECT_BEHIND_M, top))
            for veh in beside - watch.beside:
                if not self._locks.locked(veh, "gap"):
                    self._counters.gap_held_vehicles += 1
                self._locks.lock(sim, veh, "gap")
            self._let_go(sim, watch.beside - beside, except_in=watch)
            watch.beside = beside
            for veh in sim.lane_vehicles(0, x_f + 0.01, top):
                if veh not in watch.allowed and veh != c.facilitator:
                    watch.allowed.add(veh)  # counted once
                    self._counters.gap_intrusions += 1
                    self._counters.intruders.append(veh)
        for index in [i for i in self._watches if i not in live]:
            self._let_go(sim, self._watches.pop(index).beside)

    def _top_m(self, sim: Facade, c: Cycle, x_f: float) -> float:
        """Where the protected stretch ends: ahead of F's leader at SC, at most ``PROTECT_MAX_M`` past F."""
        x_l = sim.x_m(c.facilitator_leader) if c.facilitator_leader is not None else math.nan
        if math.isnan(x_l) or x_l < x_f:
            return x_f + PROTECT_MAX_M
        return min(x_l + PROTECT_AHEAD_M, x_f + PROTECT_MAX_M)

    def _let_go(self, sim: Facade, vehicles: set[str], except_in: _Watch | None = None) -> None:
        """Give ``vehicles`` their lane changes back, unless another protected gap still holds them."""
        for veh in vehicles:
            if not any(veh in w.beside for w in self._watches.values() if w is not except_in):
                self._locks.release(sim, veh, "gap")


class LaneDiscipline:
    """No change into the merge lane from ``ENTRY_CLEAR_M`` after the mainline entry to EM.

    The lane-1 vehicles there make no lane change of their own, so the merge lane carries the flow
    the plan is made for: the demand's share of it less the courtesy moves. Without it LC2013's
    keep-right refills the merge lane behind the courtesy zone (2L-1A, 10 seeds: 1396-1491 veh/h
    200 m before MP against the plan's 791, and a ramp queue that grew all run); from the zone's
    start only, the stretch before it still did (seed 1: 1242 veh/h).
    """

    def __init__(self, from_m: float, to_m: float, locks: LaneLocks, counters: LaneCounters) -> None:
        self.from_m = from_m
        self.to_m = to_m
        self._locks = locks
        self._counters = counters
        self.held: set[str] = set()

    def step(self, sim: Facade) -> None:
        """Hold the lane-1 vehicles now in the stretch; give the others their lane changes back."""
        now = set(sim.lane_vehicles(1, self.from_m, self.to_m))
        for veh in now - self.held:
            self._locks.lock(sim, veh, "discipline")
            self._counters.discipline_held += 1
        for veh in self.held - now:
            self._locks.release(sim, veh, "discipline")
        self.held = now

    def forget(self, veh: str) -> None:
        """The vehicle has left."""
        self.held.discard(veh)


class Courtesy:
    """Courtesy changes at the plan's flow c: merge-lane CAVs asked to move to lane 1 upstream of SC."""

    def __init__(
        self,
        rate_vph: float,
        zone_m: tuple[float, float],
        em_x_m: float,
        locks: LaneLocks,
        counters: LaneCounters,
        busy: Callable[[str], bool],
        reserve: Callable[[str, bool], None],
    ) -> None:
        """Courtesy at ``rate_vph`` in ``zone_m`` (from, to; m from MP), movers held to ``em_x_m``.

        ``em_x_m``: where the movers get their lane changes back;
        ``busy(veh)``: whether ``veh`` is F of an open cycle (not asked); ``reserve(veh, on)``: a
        vehicle is not asked to facilitate while its courtesy request is pending.
        """
        self.rate_vph = rate_vph
        self.zone_m = zone_m
        self._em_x_m = em_x_m
        self._locks = locks
        self._counters = counters
        self._busy = busy
        self.reserve = reserve
        self._credit = 0.0
        self._last_s = math.nan
        self.pending: dict[str, float] = {}
        """Asked, not yet on lane 1: when asked (s)."""
        self.moved: set[str] = set()
        """On lane 1 for the controller, until EM."""
        self.asked_ever: set[str] = set()

    def step(self, sim: Facade, now: float, request_s: float) -> None:
        """Follow the requests made, then ask for as many new moves as the rate has earned.

        ``request_s``: how long a request stands (until the next call).
        """
        if self.rate_vph <= 0:
            return
        elapsed_s = 0.0 if math.isnan(self._last_s) else now - self._last_s
        self._last_s = now
        self._credit = min(COURTESY_CREDIT_CAP, self._credit + self.rate_vph * elapsed_s / 3600.0)
        self._follow(sim, now, request_s)
        if self._credit < 1.0:
            return
        for veh in reversed(sim.lane_vehicles(0, *self.zone_m)):  # the merge lane's zone, upstream first
            x = sim.x_m(veh)
            if x > self.zone_m[1] - sim.speed_mps(veh) * request_s:
                break  # too close to the zone's end to be asked now
            if veh in self.asked_ever or not sim.is_cav(veh) or self._busy(veh):
                continue
            self._ask(sim, now, veh, request_s)
            if self._credit < 1.0:
                break

    def _ask(self, sim: Facade, now: float, veh: str, request_s: float) -> None:
        self._credit -= 1.0
        self.asked_ever.add(veh)
        self.reserve(veh, True)
        self.pending[veh] = now
        self._counters.courtesy_asked += 1
        self._locks.lock(sim, veh, "courtesy")
        sim.change_lane(veh, 1, request_s)

    def _follow(self, sim: Facade, now: float, request_s: float) -> None:
        """Pending requests: moved, renewed or given up at the zone's end; movers let go at EM."""
        for veh in list(self.pending):
            if sim.main_lane(veh) >= 1:
                del self.pending[veh]
                self.reserve(veh, False)
                self.moved.add(veh)
                self._counters.courtesy_moved += 1
                if math.isnan(self._counters.courtesy_first_s):
                    self._counters.courtesy_first_s = now
                self._counters.courtesy_last_s = now
                continue
            x = sim.x_m(veh)
            if math.isnan(x) or x >= self.zone_m[1]:
                del self.pending[veh]
                self.reserve(veh, False)
                self._counters.courtesy_failed += 1
                self._credit = min(COURTESY_CREDIT_CAP, self._credit + 1.0)  # the rate counts moves made
                self._locks.release(sim, veh, "courtesy")
                continue
            sim.change_lane(veh, 1, request_s)
        for veh in list(self.moved):
            x = sim.x_m(veh)
            if math.isnan(x) or x >= self._em_x_m:
                self.moved.discard(veh)
                self._locks.release(sim, veh, "courtesy")

    def forget(self, veh: str) -> None:
        """The vehicle has left."""
        self.pending.pop(veh, None)
        self.moved.discard(veh)

    def pause(self) -> None:
        """CoMC is off: the requests are dropped (their locks released by the caller), the credit too."""
        for veh in self.pending:
            self.reserve(veh, False)
        self.pending.clear()
        self.moved.clear()
        self._credit = 0.0
        self._last_s = math.nan


_NO_ZONE = "no room for the courtesy zone upstream of F's braking point"


def courtesy_zone_m(
    braking_x_m: float, upstream_m: float, zone_m: float, lead_m: float
) -> tuple[float, float] | None:
    """(from, to) of the courtesy zone in m from MP, or None when less than ``COURTESY_MIN_ZONE_M`` fits.

    It ends ``lead_m`` upstream of F's braking point ``braking_x_m`` and is ``zone_m`` long, cut
    to begin ``ENTRY_CLEAR_M`` after the mainline entry.
    """
    to_m = braking_x_m - lead_m
    from_m = max(to_m - zone_m, -upstream_m + ENTRY_CLEAR_M)
    return (from_m, to_m) if to_m - from_m >= COURTESY_MIN_ZONE_M else None


class MultiLane:
    """The multi-lane rules of one CoMC controller (built for N > 1 lanes only)."""

    def __init__(self, main_lanes: int, courtesy_vph: float) -> None:
        self.main_lanes = main_lanes
        self.courtesy_vph = courtesy_vph
        self.counters = LaneCounters()
        self.locks = LaneLocks()
        self.gaps = GapProtection(self.locks, self.counters)
        self.courtesy: Courtesy | None = None
        self.discipline: LaneDiscipline | None = None
        self.courtesy_off_reason = "" if courtesy_vph > 0 else "the plan moves nobody"
        self._start_args: tuple[float, Callable[[str], bool], Callable[[str, bool], None]] | None = None

    def start(
        self,
        zone_m: tuple[float, float] | None,
        upstream_m: float,
        em_x_m: float,
        busy: Callable[[str], bool],
        reserve: Callable[[str, bool], None],
    ) -> None:
        """Place the courtesy zone (None: no room upstream of F's braking point) and the lane discipline.

        The discipline runs from ``ENTRY_CLEAR_M`` after the entry (``upstream_m`` upstream of MP)
        to EM, with or without courtesy changes (:class:`LaneDiscipline`, :class:`Courtesy`).
        """
        self.discipline = LaneDiscipline(-upstream_m + ENTRY_CLEAR_M, em_x_m, self.locks, self.counters)
        self._start_args = (em_x_m, busy, reserve)
        self.replan(zone_m, self.courtesy_vph)

    def replan(self, zone_m: tuple[float, float] | None, courtesy_vph: float) -> None:
        """The plan's courtesy flow, in its zone: at the start, and with each new plan.

        A new plan is the adaptive controller's, between cycles: pending requests stay pending (and
        reserved under the new plan's facilitation), the movers keep lane 1 to EM.
        """
        self.courtesy_vph = courtesy_vph
        old = self.courtesy
        if courtesy_vph <= 0 or zone_m is None:
            self.courtesy_off_reason = "the plan moves nobody" if courtesy_vph <= 0 else _NO_ZONE
            if old is not None:
                old.rate_vph = 0.0  # no new requests; the pending ones are followed to their end
            return
        self.courtesy_off_reason = ""
        if old is None:
            assert self._start_args is not None
            em_x_m, busy, reserve = self._start_args
            self.courtesy = Courtesy(courtesy_vph, zone_m, em_x_m, self.locks, self.counters, busy, reserve)
            return
        old.rate_vph, old.zone_m = courtesy_vph, zone_m
        for veh in old.pending:
            old.reserve(veh, True)

    def pause(self, sim: Facade) -> None:
        """CoMC is off (the adaptive controller's hand-back): the vehicles held get their lane changes back.

        Courtesy requests are given up (not counted as failed); the rules resume with the next step.
        """
        self.locks.release_everyone(sim)
        if self.discipline is not None:
            self.discipline.held.clear()
        if self.courtesy is not None:
            self.courtesy.pause()

    def appointed(self, sim: Facade, cycle: Cycle) -> None:
        """F keeps the merge lane from now to EM."""
        self.locks.lock(sim, cycle.facilitator, "facilitator")

    def step(self, sim: Facade, now: float, cycles: list[Cycle], slow: bool, request_s: float) -> None:
        """Each decision step: F's lock, the protected gaps; on the slow calls, discipline and courtesy."""
        for c in cycles:
            if c.facilitator_state is FacilitatorState.DONE:
                self.locks.unlock(sim, c.facilitator, "facilitator")
        self.gaps.step(sim, cycles)
        if slow and self.discipline is not None:
            self.discipline.step(sim)
        if slow and self.courtesy is not None:
            self.courtesy.step(sim, now, request_s)

    def forget(self, veh: str) -> None:
        """A vehicle has left the network."""
        self.locks.forget(veh)
        if self.courtesy is not None:
            self.courtesy.forget(veh)
        if self.discipline is not None:
            self.discipline.forget(veh)

    def summary(self) -> dict[str, object]:
        """The multi-lane keys of ``summary.json``."""
        k = self.counters
        zone = self.courtesy.zone_m if self.courtesy is not None else (math.nan, math.nan)
        span_h = (k.courtesy_last_s - k.courtesy_first_s) / 3600.0
        return {
            "comc_main_lanes": self.main_lanes,
            "courtesy_planned_vph": self.courtesy_vph,
            "courtesy_off_reason": self.courtesy_off_reason,
            "courtesy_zone_from_m": zone[0],
            "courtesy_zone_to_m": zone[1],
            "courtesy_asked": k.courtesy_asked,
            "courtesy_moved": k.courtesy_moved,
            "courtesy_failed": k.courtesy_failed,
            "courtesy_moved_vph": (k.courtesy_moved - 1) / span_h if span_h > 0 else math.nan,
            "gap_held_vehicles": k.gap_held_vehicles,
            "discipline_from_m": self.discipline.from_m if self.discipline is not None else math.nan,
            "discipline_held": k.discipline_held,
            "gap_intrusions": k.gap_intrusions,
            "gap_intruders": ",".join(k.intruders),
        }
