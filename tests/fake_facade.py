"""A kinematic stand-in for the SUMO facade, for unit tests of controller logic (not of traffic).

Vehicles move at their commanded speed, or else at the design speed of their stream, never closer
than one standstill spacing to the vehicle ahead; a held ramp vehicle stops exactly at its hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from comc_sim.controllers.base import LaneChanges, Role, Signal
from comc_sim.corridor.network import CorridorGeometry

SPACING_M = 6.0
"""Front-to-front spacing of queued vehicles in the fake (m)."""


@dataclass
class FakeVehicle:
    stream: str
    x_m: float
    speed_mps: float
    lane: int = 0
    """As SUMO counts on the acceleration-lane edge: 0 the acceleration lane (and the ramp), 1 the
    merge lane, k + 1 mainline lane k."""
    hold_x_m: float | None = None
    command_mps: float | None = None
    accel_mps2: float = 0.0
    accel_until_s: float = -1.0
    lane_changes: LaneChanges = LaneChanges.DEFAULT
    safe_speed: bool = True
    capped: bool = False
    """Commands only cap the model's speed (:meth:`FakeFacade.cap_speed`)."""
    accel_now_mps2: float = 0.0
    """Acceleration over the last step (set by the test to model a braking vehicle)."""
    calls: list[str] = field(default_factory=list)


class FakeFacade:
    """Implements :class:`comc_sim.controllers.base.Facade` without SUMO."""

    def __init__(self, geometry: CorridorGeometry | None = None, dt_s: float = 0.1) -> None:
        self.geo = geometry or CorridorGeometry()
        self.dt_s = dt_s
        self.now_s = 0.0
        self.fleet: dict[str, FakeVehicle] = {}
        self.log: list[tuple[float, str, str]] = []
        self._departed: list[str] = []
        self._left: list[str] = []
        self.waiting: dict[str, int] = {}
        """Vehicles per stream SUMO could not insert yet (the test sets it)."""
        self.roles: dict[str, Role] = {}
        self.hdvs: set[str] = set()
        """Human-driven vehicles (the test says which)."""
        self.refuse_changes: set[str] = set()
        """Vehicles whose requested lane changes do not happen (no room; the test says which)."""
        self.signals: list[tuple[float, Signal]] = []
        """Every change of the ramp meter's signal: (time, what it shows)."""
        self.occupancy_pct: dict[str, float] = {}
        """What each controller loop reads (set by the test)."""
        self.loop_counts: dict[str, int] = {}
        """Vehicles each controller loop counted in its last interval (set by the test)."""
        self.loop_speeds_mps: dict[str, float] = {}
        """Mean speed at each controller loop in its last interval (set by the test)."""

    # ---- test set-up -------------------------------------------------------------------------
    def add(
        self, veh: str, stream: str, x_m: float, speed_mps: float | None = None, main_lane: int = 0
    ) -> None:
        """A vehicle at ``x_m``; a mainline one on mainline lane ``main_lane`` (0 the merge lane)."""
        free = self.geo.main_speed_mps if stream == "main" else self.geo.ramp_speed_mps
        self.fleet[veh] = FakeVehicle(stream, x_m, free if speed_mps is None else speed_mps, lane=0)
        if stream == "main":
            self.fleet[veh].lane = main_lane + 1
        self._departed.append(veh)

    def add_mainline(self, count: int, first_x_m: float = -1000.0, spacing_m: float = 80.0) -> None:
        """Mainline vehicles main.0, main.1, ... at a fixed spacing, the first at ``first_x_m``.

        80 m at 120 km/h is a 2.4 s headway, above 1A's h_O.
        """
        for i in range(count):
            self.add(f"main.{i}", "main", first_x_m - spacing_m * i)

    def advance(self, controller: object, seconds: float) -> None:
        for _ in range(round(seconds / self.dt_s)):
            self._move()
            self.now_s = round(self.now_s + self.dt_s, 6)
            controller.step(self)  # type: ignore[attr-defined]
            self._departed = []
            self._left = []

    def _move(self) -> None:
        order = sorted(self.fleet.items(), key=lambda kv: -kv[1].x_m)
        for veh, v in order:
            if self.now_s < v.accel_until_s - 1e-9:
                speed = v.speed_mps + v.accel_mps2 * self.dt_s
            elif v.command_mps is not None:
                speed = v.command_mps
            else:
                speed = (
                    self.geo.main_speed_mps if v.stream == "main" or v.x_m >= 0 else self.geo.ramp_speed_mps
                )
            new_x = v.x_m + speed * self.dt_s
            if v.hold_x_m is not None:
                new_x = min(new_x, v.hold_x_m)
            ahead = self.leader(veh)
            if ahead is not None:
                new_x = min(new_x, self.fleet[ahead[0]].x_m - SPACING_M)
            v.speed_mps = max(0.0, (new_x - v.x_m) / self.dt_s)
            v.x_m = max(v.x_m, new_x)
        end = self.geo.acc_lane_m + self.geo.downstream_m
        for veh in [k for k, v in self.fleet.items() if v.x_m > end]:
            del self.fleet[veh]
            self._left.append(veh)

    def drift(self, veh: str, main_lane: int) -> bool:
        """The vehicle's own lane change to ``main_lane``: only if its lane changes are the model's own."""
        v = self.fleet[veh]
        if v.lane_changes is not LaneChanges.DEFAULT:
            return False
        v.lane = main_lane + 1
        return True

    def _lane_key(self, v: FakeVehicle) -> str:
        if v.lane >= 2:
            return f"lane{v.lane}"
        if v.x_m < 0:
            return v.stream
        return "acc0" if v.lane == 0 else "through"

    # ---- the facade --------------------------------------------------------------------------
    def time_s(self) -> float:
        return self.now_s

    def step_length_s(self) -> float:
        return self.dt_s

    def vehicles(self, stream: str) -> list[str]:
        return sorted(
            (k for k, v in self.fleet.items() if v.stream == stream and v.lane <= 1),
            key=lambda k: -self.fleet[k].x_m,
        )

    def lane_vehicles(self, lane: int, from_x_m: float, to_x_m: float) -> list[str]:
        found = [
            (k, v.x_m) for k, v in self.fleet.items() if v.lane == lane + 1 and from_x_m <= v.x_m <= to_x_m
        ]
        return [k for k, _ in sorted(found, key=lambda kx: -kx[1])]

    def main_lane(self, veh: str) -> int:
        v = self.fleet.get(veh)
        if v is None or v.lane == 0:
            return -1
        return v.lane - 1

    def approaching(self, stream: str) -> list[str]:
        return [veh for veh in reversed(self.vehicles(stream)) if self.fleet[veh].x_m < 0]

    def stream(self, veh: str) -> str:
        return self.fleet[veh].stream

    def is_cav(self, veh: str) -> bool:
        return veh not in self.hdvs

    def x_m(self, veh: str) -> float:
        v = self.fleet.get(veh)
        return math.nan if v is None else v.x_m  # NaN once it has left, as in SUMO

    def speed_mps(self, veh: str) -> float:
        return self.fleet[veh].speed_mps

    def acceleration_mps2(self, veh: str) -> float:
        return self.fleet[veh].accel_now_mps2

    def on_acceleration_lane(self, veh: str) -> bool:
        v = self.fleet[veh]
        return 0 <= v.x_m < self.geo.acc_lane_m and v.lane == 0

    def leader(self, veh: str) -> tuple[str, float] | None:
        """As SUMO's: along the route, so the ramp lane continues into the acceleration lane."""
        me = self.fleet[veh]
        key = self._lane_key(me)
        keys = {key, "acc0"} if key == "ramp" else {key}
        ahead = [
            (k, v.x_m)
            for k, v in self.fleet.items()
            if k != veh and self._lane_key(v) in keys and v.x_m > me.x_m
        ]
        if not ahead:
            return None
        k, x = min(ahead, key=lambda kx: kx[1])
        return k, x - me.x_m - 4.37

    def through_lane_neighbours(self, veh: str) -> tuple[tuple[str, float] | None, tuple[str, float] | None]:
        me = self.fleet[veh]
        others = [(k, v.x_m) for k, v in self.fleet.items() if k != veh and self._lane_key(v) == "through"]
        ahead = [(k, x - me.x_m - 4.37) for k, x in others if x >= me.x_m]
        behind = [(k, me.x_m - 4.37 - x) for k, x in others if x < me.x_m]
        pick = lambda pairs: min(pairs, key=lambda p: p[1]) if pairs else None  # noqa: E731
        return pick(ahead), pick(behind)

    def departed(self) -> list[str]:
        return list(self._departed)

    def left(self) -> list[str]:
        return list(self._left)

    def waiting_to_enter(self, stream: str) -> int:
        return self.waiting.get(stream, 0)

    def remove(self, veh: str) -> None:
        """Take ``veh`` out of the corridor now, as SUMO does with a vehicle it teleports."""
        del self.fleet[veh]
        self._left.append(veh)

    def hold(self, veh: str, x_m: float) -> bool:
        if not (-self.geo.ramp_m < x_m < 0 or 0 < x_m < self.geo.acc_lane_m):
            raise ValueError(f"hold position {x_m} m is neither on the ramp nor on the acceleration lane")
        self.fleet[veh].hold_x_m = x_m
        self.log.append((self.now_s, "hold", veh))
        return True

    def move_hold(self, veh: str, x_m: float) -> bool:
        self.fleet[veh].hold_x_m = x_m
        self.log.append((self.now_s, "move_hold", veh))
        return True

    def release(self, veh: str) -> None:
        self.fleet[veh].hold_x_m = None
        self.log.append((self.now_s, "release", veh))

    def is_stopped(self, veh: str) -> bool:
        v = self.fleet[veh]
        return v.hold_x_m is not None and v.x_m == v.hold_x_m

    def set_speed(self, veh: str, speed_mps: float | None) -> None:
        self.fleet[veh].command_mps = speed_mps

    def slow_down(self, veh: str, speed_mps: float, duration_s: float) -> None:
        self.fleet[veh].command_mps = speed_mps

    def set_acceleration(self, veh: str, accel_mps2: float, duration_s: float) -> None:
        self.fleet[veh].accel_mps2 = accel_mps2
        self.fleet[veh].accel_until_s = self.now_s + duration_s

    def set_safe_speed(self, veh: str, on: bool) -> None:
        self.fleet[veh].safe_speed = on
        self.fleet[veh].capped = False

    def cap_speed(self, veh: str) -> None:
        self.fleet[veh].safe_speed = True
        self.fleet[veh].capped = True

    def set_lane_changes(self, veh: str, changes: LaneChanges) -> None:
        self.fleet[veh].lane_changes = changes

    def change_lane(self, veh: str, lane: int, duration_s: float) -> None:
        v = self.fleet[veh]
        on_acc_edge = 0 <= v.x_m < self.geo.acc_lane_m
        self.log.append((self.now_s, "change_lane", veh))
        if veh in self.refuse_changes:
            return
        v.lane = lane if on_acc_edge else lane + 1  # SUMO's index on the vehicle's edge

    def geometry(self) -> CorridorGeometry:
        return self.geo

    def mark(self, veh: str, role: Role) -> None:
        self.roles[veh] = role

    def set_ramp_signal(self, signal: Signal) -> None:
        self.signals.append((self.now_s, signal))

    def loop_occupancy_pct(self, loop_id: str) -> float:
        return self.occupancy_pct.get(loop_id, 0.0)

    def loop_vehicles(self, loop_id: str) -> int:
        return self.loop_counts.get(loop_id, 0)

    def loop_speed_mps(self, loop_id: str) -> float:
        return self.loop_speeds_mps.get(loop_id, float("nan"))
