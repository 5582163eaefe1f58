"""Loop readings and the vehicles that left, for :class:`comc_sim.sim.runner.Simulation`, and SUMO's modes.

A mixin over the SUMO handle the simulation holds (libsumo or traci): it imports neither, so
``sim`` stays the only module that imports libsumo.
"""

from __future__ import annotations

import math
from types import ModuleType

from comc_sim.controllers.base import LaneChanges
from comc_sim.corridor.demand import stream_of
from comc_sim.sim.command_log import CommandLog

SPEED_MODE_SAFE = 31
"""SUMO's default speed mode: every check, the car-following safe speed (bit 0) included."""
SPEED_MODE_UNCAPPED = 30
"""SUMO speed mode without the safe speed (bit 0): acceleration and deceleration limits and right of
way only. A controlled vehicle then holds its commanded speed or acceleration exactly."""
SPEED_MODE_CAP = 27
"""SUMO speed mode without the deceleration limit (bit 2): a commanded speed is an upper bound on
the car-following model's, which may brake harder than the vehicle's decel (as without a command,
up to its emergency decel). Under mode 31 a command also holds W99 to the decel, and commanded W99
followers ran into their leaders (fifo-optimal, 2C, seed 1, 1800 s: 515 collisions)."""
LANE_CHANGE_MODES = {
    LaneChanges.NONE: 0,
    LaneChanges.COMMANDED: 256,
    LaneChanges.COURTEOUS: 768,
    LaneChanges.DEFAULT: 1621,
}
"""SUMO lane-change modes: 0 none; 256 follow TraCI requests avoiding immediate collisions (bits 8-9
= 1) with no strategic, cooperative, speed-gain or keep-right changes; 768 the same, made only into a
gap that respects the other drivers' speeds and brake gaps, without adapting the own speed to find
one (bits 8-9 = 3: with 2, 512, a vehicle asked to move slows down on its lane until a gap comes,
and a courtesy zone's movers jammed the merge lane); 1621 SUMO's default."""


class LoopReadings:
    """Counts and mean speeds of E1 loops over their last completed interval (the facade's loop reads)."""

    _sumo: ModuleType
    calls: int
    """Calls into SUMO's domains so far (``libsumo_calls``), counted where they are made."""
    commands: CommandLog
    """What each vehicle was commanded (set by the facade)."""
    _teleporting: tuple[str, ...] = ()
    """The vehicles SUMO began to teleport in the last step (read once a step by the hand-back)."""

    def left(self) -> list[str]:
        """Vehicles that arrived, or that SUMO began to teleport, in the last simulation step."""
        self.calls += 1
        return [*self._sumo.simulation.getArrivedIDList(), *self._teleporting]

    def waiting_to_enter(self, stream: str) -> int:
        """Vehicles of ``stream`` due in the network that SUMO could not insert yet (its pending ones)."""
        self.calls += 1
        return sum(stream_of(veh) == stream for veh in self._sumo.simulation.getPendingVehicles())

    def _hand_back_teleported(self) -> None:
        """Give every vehicle SUMO began to teleport in the last step back to SUMO's own driving.

        It reappears further on, out of any controller's hands (:meth:`left`): no speed command, its
        safe speed, SUMO's lane changes. Else a queued vehicle would keep "no lane changes" and a
        platoon member its speed without the safe speed wherever it reappears. A vehicle teleported
        beyond its arrival edge has arrived at once and is no longer known: nothing to give back.
        """
        self.calls += 1
        self._teleporting = starting = tuple(self._sumo.simulation.getStartingTeleportIDList())
        if not starting:
            return
        self.calls += 2
        known = {*self._sumo.vehicle.getIDList(), *self._sumo.vehicle.getTeleportingIDList()}
        for veh in (v for v in starting if v in known):
            self.calls += 3
            self._sumo.vehicle.setSpeed(veh, -1.0)
            self._sumo.vehicle.setSpeedMode(veh, SPEED_MODE_SAFE)
            self._sumo.vehicle.setLaneChangeMode(veh, LANE_CHANGE_MODES[LaneChanges.DEFAULT])
            if self.commands.knows(veh):  # teleports are rare: the time is read, not kept
                self.calls += 1
                now_s = float(self._sumo.simulation.getTime())
                given_back = {"speed": False, "held": False, "own_speed_mode": True, "own_lane_changes": True}
                self.commands.note(veh, now_s, "teleport", **given_back)

    def loop_vehicles(self, loop_id: str) -> int:
        """Vehicles that passed the loop in its last completed interval."""
        self.calls += 1
        return int(self._sumo.inductionloop.getLastIntervalVehicleNumber(loop_id))

    def loop_speed_mps(self, loop_id: str) -> float:
        """Mean speed (m/s) at the loop over its last completed interval; NaN when nobody passed."""
        self.calls += 1
        speed = float(self._sumo.inductionloop.getLastIntervalMeanSpeed(loop_id))
        return speed if speed >= 0 else math.nan
