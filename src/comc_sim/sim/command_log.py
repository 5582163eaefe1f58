"""Whether a vehicle was under a controller's command when it collided, and since when it was not.

The facade notes every command it passes to SUMO (:class:`CommandLog`); the runner asks SUMO for
the step's collisions and keeps, for the first step of each pair's contact, both vehicles' states
(:meth:`CommandLog.state`), written to ``collision_control.csv``. A vehicle is *under control*
while any command is in force: a speed (``setSpeed``), a timed speed or lane change
(``slowDown``, ``setAcceleration``, ``changeLane``) before its end, a hold, or a speed or
lane-change mode other than SUMO's own. It is *handed back* from the moment the last of them
ended. A collision *near control* involves a vehicle under control or handed back within
:data:`HANDED_BACK_WINDOW_S`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd

COLLISION_CONTROL = "collision_control.csv"
"""The run folder's table of colliding pairs with both vehicles' command states."""

HANDED_BACK_WINDOW_S = 10.0
"""A vehicle handed back this recently still counts as the controller's in a collision (s)."""

UNDER_CONTROL = "under control"
HANDED_BACK = "handed back"
NEVER = "never commanded"


@dataclass
class Commanded:
    """What is in force on one vehicle, and its last command."""

    speed: bool = False
    """A ``setSpeed`` value (not -1) is in force, until the next speed command."""
    speed_until_s: float = -math.inf
    """A ``slowDown`` or ``setAcceleration`` is in force until then. SUMO keeps one speed timeline:
    each of ``setSpeed``, ``slowDown`` and ``setAcceleration`` replaces what the others set."""
    lane_until_s: float = -math.inf
    """A ``changeLane`` request is in force until then (a new one replaces it)."""
    held: bool = False
    own_speed_mode: bool = True
    own_lane_changes: bool = True
    ever: bool = False
    """Whether a command has ever held the vehicle (a give-back alone leaves it never commanded)."""
    last: str = ""
    last_s: float = math.nan
    free_since_s: float = math.nan
    """When a give-back last ended the commands in force (NaN before any)."""

    def in_force(self, now_s: float) -> bool:
        """Whether a command holds the vehicle at ``now_s`` (:meth:`holds` names something)."""
        return (
            self.speed or self.held or not self.own_speed_mode or not self.own_lane_changes
            or now_s < self.speed_until_s or now_s < self.lane_until_s
        )  # fmt: skip

    def holds(self, now_s: float) -> str:
        """What holds the vehicle at ``now_s``: "speed", "hold", "speed mode", "lane changes", "timed"."""
        timed = now_s < self.speed_until_s or now_s < self.lane_until_s
        parts = (
            ("speed", self.speed), ("hold", self.held), ("speed mode", not self.own_speed_mode),
            ("lane changes", not self.own_lane_changes), ("timed", timed),
        )  # fmt: skip
        return "+".join(name for name, on in parts if on)

    def free_at_s(self, now_s: float) -> float:
        """When the vehicle, free at ``now_s``, was last handed back: a give-back, or a timed end."""
        ends = [t for t in (self.free_since_s, self.speed_until_s, self.lane_until_s) if math.isfinite(t)]
        return max(t for t in ends if t <= now_s) if ends else self.last_s


class CommandLog:
    """The commands given to each vehicle, as far as they decide whether it is under control."""

    def __init__(self) -> None:
        self._vehicles: dict[str, Commanded] = {}

    def knows(self, veh: str) -> bool:
        """Whether ``veh`` was ever commanded."""
        rec = self._vehicles.get(veh)
        return rec is not None and rec.ever

    def note(
        self,
        veh: str,
        now_s: float,
        command: str,
        *,
        speed: bool | None = None,
        timed_speed_s: float | None = None,
        timed_lane_s: float | None = None,
        held: bool | None = None,
        own_speed_mode: bool | None = None,
        own_lane_changes: bool | None = None,
    ) -> None:
        """Record ``command`` given to ``veh`` at ``now_s``, with what it sets (None: unchanged).

        ``speed`` is a ``setSpeed`` (True a value, False -1) and ``timed_speed_s`` a ``slowDown`` or
        ``setAcceleration`` of that duration: each replaces the vehicle's speed timeline.
        ``timed_lane_s`` is a ``changeLane`` request's duration.
        """
        rec = self._vehicles.get(veh)
        if rec is None:
            rec = self._vehicles[veh] = Commanded()
        was = rec.in_force(now_s)
        if speed is not None:
            rec.speed, rec.speed_until_s = speed, -math.inf
        if timed_speed_s is not None:
            rec.speed, rec.speed_until_s = False, now_s + timed_speed_s
        if timed_lane_s is not None:
            rec.lane_until_s = now_s + timed_lane_s
        if held is not None:
            rec.held = held
        if own_speed_mode is not None:
            rec.own_speed_mode = own_speed_mode
        if own_lane_changes is not None:
            rec.own_lane_changes = own_lane_changes
        rec.last, rec.last_s = command, now_s
        now = rec.in_force(now_s)
        rec.ever = rec.ever or now
        if was and not now:
            rec.free_since_s = now_s

    def state(self, veh: str, now_s: float) -> tuple[str, str, float]:
        """(state, last command, seconds since handed back; NaN unless handed back) at ``now_s``.

        Under control, the state names what holds the vehicle (``under control: speed+hold``).
        """
        rec = self._vehicles.get(veh)
        if rec is None or not rec.ever:
            return NEVER, "" if rec is None else rec.last, math.nan
        if rec.in_force(now_s):
            return f"{UNDER_CONTROL}: {rec.holds(now_s)}", rec.last, math.nan
        return HANDED_BACK, rec.last, now_s - rec.free_at_s(now_s)


def near_control(state: str, since_s: float) -> bool:
    """Whether a vehicle in ``state`` counts as the controller's in a collision."""
    return state.startswith(UNDER_CONTROL) or (state == HANDED_BACK and since_s <= HANDED_BACK_WINDOW_S)


@dataclass
class CollisionControl:
    """Both vehicles' states at the first step of each colliding pair's contact."""

    rows: list[dict[str, object]] = field(default_factory=list)
    _pairs: set[tuple[str, str]] = field(default_factory=set)

    def add(self, log: CommandLog, now_s: float, collider: str, victim: str, kind: str) -> None:
        """Keep a new pair's states (a pair in contact over several steps is kept once)."""
        if (collider, victim) in self._pairs:
            return
        self._pairs.add((collider, victim))
        row: dict[str, object] = {"time_s": now_s, "collider": collider, "victim": victim, "type": kind}
        near = False
        for role, veh in (("collider", collider), ("victim", victim)):
            state, last, since_s = log.state(veh, now_s)
            row |= {f"{role}_state": state, f"{role}_last_command": last, f"{role}_handed_back_s": since_s}
            near = near or near_control(state, since_s)
        self.rows.append(row | {"near_control": near})

    def frame(self) -> pd.DataFrame:
        """One row per pair (``collision_control.csv``)."""
        import pandas as pd

        columns = ["time_s", "collider", "victim", "type"]
        for role in ("collider", "victim"):
            columns += [f"{role}_state", f"{role}_last_command", f"{role}_handed_back_s"]
        return pd.DataFrame(self.rows, columns=[*columns, "near_control"])
