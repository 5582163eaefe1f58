"""The controller interface: the narrow facade a controller sees, and the do-nothing base controller.

Controllers never import libsumo; :class:`comc_sim.sim.runner.Simulation` implements :class:`Facade`, and
tests can implement it with a fake.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Protocol

from comc_sim.corridor.network import CorridorGeometry

if TYPE_CHECKING:  # only in signatures: a run imports pandas once SUMO runs (comc_sim.sim.sumo_files)
    import pandas as pd


class LaneChanges(Enum):
    """Which lane changes a vehicle makes (the facade maps them to SUMO's lane-change modes)."""

    NONE = "none"
    """No lane changes at all (a ramp vehicle before its merge)."""
    COMMANDED = "commanded"
    """Only the changes the controller requests, each checked against immediate collisions; none of
    the vehicle's own (strategic, cooperative, speed-gain, keep-right)."""
    COURTEOUS = "courteous"
    """Only the changes the controller requests, each made only into a gap that respects the
    other drivers' speeds and braking (no cut-in); none of the vehicle's own. On more than one
    lane: courtesy moves, and vehicles that keep their lane for the controller."""
    DEFAULT = "default"
    """The lane-change model's own behaviour (SUMO's default mode)."""


class Role(Enum):
    """What a vehicle is doing for the controller (the facade may show it, e.g. colour it in sumo-gui)."""

    HELD = "held"
    """A ramp vehicle queued at a hold."""
    FACILITATOR = "facilitator"
    """The mainline vehicle F that creates the gap."""
    MEMBER = "member"
    """A released platoon member."""
    NONE = "none"
    """No role (back to normal driving)."""


@dataclass(frozen=True)
class ControlLoop:
    """An induction loop a controller reads: ``x_m`` from MP, ``period_s`` intervals.

    On a through lane (``stream`` "main", mainline lane ``lane``) or on the on-ramp (``stream``
    "ramp", x_m < 0).
    """

    loop_id: str
    x_m: float
    period_s: float
    stream: str = "main"
    lane: int = 0
    """Mainline lane (0 the merge lane) of a loop on the through lanes."""


@dataclass(frozen=True)
class SumoNeeds:
    """What a controller needs in the network besides the corridor: a ramp meter, loops to read."""

    ramp_meter_m: float = 0.0
    """Stop line of a ramp meter this far upstream of MP (0: none)."""
    loops: tuple[ControlLoop, ...] = ()
    acts: bool = True
    """Whether the controller reads or commands anything while SUMO runs. False (the base case): the
    run is SUMO's alone, and the plain ``sumo`` binary runs it in a process of its own, at SUMO's
    own cost (:mod:`comc_sim.sim.sumo_process`)."""


class Signal(Enum):
    """What a ramp meter shows."""

    GREEN = "green"
    AMBER = "amber"
    """Stop if you can stop safely (between green and red)."""
    RED = "red"


NO_NEEDS = SumoNeeds()
"""The corridor as it is."""
NEVER_ACTS = SumoNeeds(acts=False)
"""The corridor as it is, and nothing to do while SUMO runs."""


class Facade(Protocol):
    """What a controller may read and command in the running simulation."""

    def time_s(self) -> float:
        """Current simulation time (s)."""
        ...

    def step_length_s(self) -> float:
        """Simulation step (s)."""
        ...

    def vehicles(self, stream: str) -> list[str]:
        """Vehicles of ``stream`` ("main" or "ramp") now on the merge lane's path, downstream-first.

        The path is the ramp, the acceleration lane and mainline lane 0 (the merge lane): on a
        one-lane freeway the whole network.
        """
        ...

    def lane_vehicles(self, lane: int, from_x_m: float, to_x_m: float) -> list[str]:
        """Vehicles on mainline lane ``lane`` (0: merge lane) in the range, downstream first."""
        ...

    def main_lane(self, veh: str) -> int:
        """Mainline lane of the vehicle (0 the merge lane); -1 on ramp or acceleration lane, or once gone."""
        ...

    def approaching(self, stream: str) -> list[str]:
        """Vehicles of ``stream`` not yet at MP, upstream-first (:meth:`vehicles` before MP, reversed)."""
        ...

    def stream(self, veh: str) -> str:
        """Stream of the vehicle: main or ramp."""
        ...

    def is_cav(self, veh: str) -> bool:
        """Whether the vehicle is a CAV (it takes commands); False for a human-driven one."""
        ...

    def x_m(self, veh: str) -> float:
        """Front bumper's signed distance along its own path to MP (negative upstream); NaN once gone."""
        ...

    def speed_mps(self, veh: str) -> float:
        """Current speed (m/s)."""
        ...

    def acceleration_mps2(self, veh: str) -> float:
        """Acceleration over the last simulation step (m/s^2; negative when braking)."""
        ...

    def on_acceleration_lane(self, veh: str) -> bool:
        """True on the dead-end lane 0 of the acceleration-lane edge."""
        ...

    def leader(self, veh: str) -> tuple[str, float] | None:
        """(id, net gap m) of the leader on the own lane, or None."""
        ...

    def through_lane_neighbours(self, veh: str) -> tuple[tuple[str, float] | None, tuple[str, float] | None]:
        """(leader, follower) on the lane to the left, each (id, net bumper-to-bumper gap m) or None."""
        ...

    def departed(self) -> list[str]:
        """Vehicles that entered the network in the last simulation step."""
        ...

    def waiting_to_enter(self, stream: str) -> int:
        """Vehicles of ``stream`` due in the network that SUMO could not insert yet.

        They wait because the queue reaches the network's entry: a detector upstream of that
        spill-back would already have counted them as arrived.
        """
        ...

    def left(self) -> list[str]:
        """Vehicles that left the network or SUMO began to teleport in the last simulation step.

        Either way they are out of the controller's hands: a teleporting vehicle is on no road
        until it reappears further on, an arrived one is no longer known to SUMO.
        """
        ...

    def hold(self, veh: str, x_m: float) -> bool:
        """Stop a ramp vehicle with its front bumper at ``x_m`` via a SUMO stop.

        ``x_m`` lies on the ramp (x < 0) or on the acceleration lane (0 < x < its length).

        False when SUMO refuses (too close to brake for it); the vehicle then drives on unheld.
        """
        ...

    def move_hold(self, veh: str, x_m: float) -> bool:
        """Move a held vehicle's stop downstream to ``x_m`` (a queue moving up); False if refused."""
        ...

    def release(self, veh: str) -> None:
        """Resume a vehicle standing at its hold, or drop a hold it has not reached yet."""
        ...

    def is_stopped(self, veh: str) -> bool:
        """True while the vehicle stands at its hold."""
        ...

    def set_speed(self, veh: str, speed_mps: float | None) -> None:
        """Command a speed; None hands the vehicle back to the car-following model."""
        ...

    def slow_down(self, veh: str, speed_mps: float, duration_s: float) -> None:
        """Change speed linearly to ``speed_mps`` over ``duration_s``, then drive normally."""
        ...

    def set_acceleration(self, veh: str, accel_mps2: float, duration_s: float) -> None:
        """Hold a constant acceleration for ``duration_s``."""
        ...

    def set_safe_speed(self, veh: str, on: bool) -> None:
        """Whether commanded speeds are capped by the car-following model's safe speed.

        Off, the vehicle holds its commanded speed or acceleration exactly (its acceleration and
        deceleration limits and right of way still apply); on is the default.
        """
        ...

    def cap_speed(self, veh: str) -> None:
        """From now on commanded speeds only cap the car-following model's: it may brake harder.

        Under a command the vehicle brakes at most at its decel otherwise, even when the model would
        brake harder for its leader. :meth:`set_safe_speed` (on) restores the default.
        """
        ...

    def set_lane_changes(self, veh: str, changes: LaneChanges) -> None:
        """Which lane changes the vehicle makes from now on."""
        ...

    def change_lane(self, veh: str, lane: int, duration_s: float) -> None:
        """Request a change to ``lane`` and stay there for ``duration_s``.

        ``lane`` is SUMO's index on the vehicle's edge, from the right: on the acceleration-lane
        edge 0 is the acceleration lane and 1 the merge lane; elsewhere it is the mainline lane.
        """
        ...

    def geometry(self) -> CorridorGeometry:
        """The corridor's lengths and design speeds."""
        ...

    def mark(self, veh: str, role: Role) -> None:
        """Show ``veh``'s role to someone watching the run (no effect on the simulation)."""
        ...

    def set_ramp_signal(self, signal: Signal) -> None:
        """What the ramp meter shows (a controller whose needs include one)."""
        ...

    def loop_occupancy_pct(self, loop_id: str) -> float:
        """Occupancy (%) of one of the controller's loops over its last completed interval."""
        ...

    def loop_vehicles(self, loop_id: str) -> int:
        """Vehicles that passed one of the controller's loops in its last completed interval."""
        ...

    def loop_speed_mps(self, loop_id: str) -> float:
        """Mean speed (m/s) at one of the controller's loops over its last completed interval (NaN: none)."""
        ...


class Controller(Protocol):
    """An upper-level controller, called every ``decision_period_s`` of simulation time."""

    decision_period_s: float
    needs: SumoNeeds
    """A ramp meter and loops the run must provide (:data:`NO_NEEDS` for none)."""

    def start(self, sim: Facade) -> None:
        """Called once, after SUMO has started and before the first step."""
        ...

    def step(self, sim: Facade) -> None:
        """Called every ``decision_period_s`` (after the simulation step that reached that time)."""
        ...

    def summary(self) -> dict[str, object]:
        """Controller figures merged into ``summary.json``."""
        ...

    def tables(self) -> dict[str, pd.DataFrame]:
        """Extra per-run tables, written as ``NAME.parquet`` into the run directory."""
        ...


class BaseController:
    """The base case: no upper-level control; SUMO runs alone (on libsumo, in 60 s chunks)."""

    decision_period_s: float = 60.0
    needs: SumoNeeds = NEVER_ACTS

    def start(self, sim: Facade) -> None:
        """Nothing to set up."""

    def step(self, sim: Facade) -> None:
        """Nothing to decide."""

    def summary(self) -> dict[str, object]:
        """Nothing to add."""
        return {"controller": "base"}

    def tables(self) -> dict[str, pd.DataFrame]:
        """No extra tables."""
        return {}
