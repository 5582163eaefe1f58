"""Changing a running CoMC controller's plan between cycles, and handing its ramp queue back.

Used by the adaptive controller (:mod:`comc_sim.controllers.adaptive`): a plan is swapped only when
no cycle is open (:attr:`CoMCController.idle`), so every cycle runs under one plan from appointment to
hand-back; the ramp queue keeps its vehicles and stops (they move up to the new WP, or count as
waiting from where they stand; a WP further upstream waits for the queue to empty), as long as its
head stands where the new plan's leader can still reach v_C at MP within a_max; else the queue is
handed back first.
"""

from __future__ import annotations

from comc_sim.controllers.base import Facade, LaneChanges, Role
from comc_sim.controllers.comc.controller import CoMCController
from comc_sim.controllers.comc.facilitator import Facilitation
from comc_sim.controllers.comc.merge import Merging
from comc_sim.controllers.comc.platoon import PlatoonDriver
from comc_sim.controllers.comc.queue import place_spacing_m
from comc_sim.controllers.comc.release import reach_m
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.model import Plan

LAUNCH_TOLERANCE_M = 0.5
"""A head standing this much closer to MP than the new plan's shortest launch distance still fits (m)."""


def launch_distance_m(plan: Plan, params: PlannerParams) -> float:
    """Shortest distance before MP from which a standing leader reaches v_C at MP within a_max (m)."""
    return plan.v_c_mps**2 / (2 * params.a_max)


def fits_corridor(plan: Plan, geo: CorridorGeometry, settings_decel_mps2: float) -> str:
    """Why ``plan`` cannot run on the corridor ("" when it can): WP on the ramp, F's braking upstream."""
    if plan.wait_position_m > geo.ramp_m - plan.braking_distance_m:
        return f"waiting position S = {plan.wait_position_m:.0f} m does not fit on the ramp"
    v_o = geo.main_speed_mps
    braking_m = (v_o**2 - plan.v_c_mps**2) / (2 * settings_decel_mps2)
    if plan.d_m + braking_m > geo.upstream_m:
        return f"d = {plan.d_m:.0f} m plus F's braking does not fit upstream"
    return ""


def queue_fits(ctrl: CoMCController, sim: Facade, plan: Plan) -> bool:
    """Whether the queue's head (if any) stands far enough from MP for ``plan``'s launch."""
    if not ctrl.queue.vehicles:
        return True
    head_x = sim.x_m(ctrl.queue.vehicles[0])
    return -head_x >= launch_distance_m(plan, ctrl.params) - LAUNCH_TOLERANCE_M


def hand_back_queue(ctrl: CoMCController, sim: Facade) -> int:
    """Release every queued ramp vehicle to SUMO's own driving; return how many.

    Only between cycles (nobody is planned): each stop is dropped (a standing vehicle resumes), the
    lane-change model takes over, so the queue discharges as an uncontrolled one does and nobody is
    left standing at a stop.
    """
    vehicles = ctrl.queue.pop_front(len(ctrl.queue.vehicles))
    for veh in vehicles:
        sim.release(veh)
        sim.set_lane_changes(veh, LaneChanges.DEFAULT)
        sim.mark(veh, Role.NONE)
    return len(vehicles)


def settle_wait_position(ctrl: CoMCController) -> None:
    """Put WP at the plan's S once the queue is empty.

    A swap with a queue standing may have left it closer to MP (:func:`swap_plan`).
    """
    if not ctrl.queue.vehicles and ctrl.queue.place_x_m(0) != -ctrl.plan.wait_position_m:
        ctrl.queue._wait_x_m = -ctrl.plan.wait_position_m


def swap_plan(ctrl: CoMCController, sim: Facade, plan: Plan, swaps: int, courtesy_vph: float = 0.0) -> None:
    """Run ``ctrl`` on ``plan`` from now on (only while idle); ``swaps`` numbers the change (F's draws).

    On more than one lane the courtesy changes go on at ``courtesy_vph``, in the zone of the new
    plan's braking point.
    """
    if not ctrl.idle:
        raise RuntimeError("a plan is swapped only between cycles")
    params, settings = ctrl.params, ctrl.settings
    ctrl.plan = plan
    ctrl.facilitation = Facilitation(plan, params, settings, ctrl.seed + 1000 * swaps)
    geo = sim.geometry()
    ctrl.facilitation.fit(geo.upstream_m, geo.main_speed_mps)
    spacing_m = place_spacing_m(params.length, params.cc0)
    ctrl.merging = Merging(plan, params, spacing_m, ctrl.merging.dt_s, ctrl.counters)
    ctrl.platoons = PlatoonDriver(plan, params, ctrl.merging, ctrl.counters)
    # a queue standing keeps its places: WP moves up to the new S at once, back only once it is empty
    # (moved back, the standing vehicles would be sent upstream, the last ones off the ramp)
    wait_m = plan.wait_position_m
    if ctrl.queue.vehicles:
        wait_m = min(wait_m, -ctrl.queue.place_x_m(0))
    ctrl.queue._wait_x_m = -wait_m
    ctrl.queue.reach_x_m = -reach_m(plan, params) if settings.hold_formed_queue else -plan.wait_position_m
    if ctrl.lanes is not None:
        ctrl.lanes.replan(ctrl.courtesy_zone(geo), courtesy_vph)
