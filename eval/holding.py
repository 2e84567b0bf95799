"""The holding experiment (paper Sec. III-A): the effort controller keeps each object grasped
while the person perturbs it, with no release policy.

One episode per (object, event type): a fresh grasp, one event from 0.5 s to 1.5 s at a
paper-like magnitude, 4 s in all.  "Held" means the object did not fall: every BioTac still
touches it at the end and it is within ``HELD_RADIUS_M`` of where the grasp settled.

Magnitudes.  The paper does not state its perturbation forces; a person nudging an 80 g object in
someone's fingertips pushes with 1-3 N and twists with a few hundredths of a N·m.  2 N is 2.5 times
the object's weight, and 0.05 N·m is what 2 N at a 2.5 cm lever gives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handover_gym.objects import PAPER_SHAPES, ObjectSpec
from handover_gym.scenarios import NON_PULL_EVENTS, TORQUE_EVENTS, PerturbationEvent
from handover_gym.session import GraspSession

HOLDING_FORCE_N = 2.0
HOLDING_TORQUE_NM = 0.05
EVENT_START_S, EVENT_DURATION_S, EPISODE_S = 0.5, 1.0, 4.0
HELD_RADIUS_M = 0.05  # beyond 5 cm from its settled place the object is out of the fingers


@dataclass
class HoldingResult:
    max_displacement_m: float
    peak_force_N: float
    held: bool

    def to_dict(self) -> dict:
        return {"max_displacement_m": self.max_displacement_m, "peak_force_N": self.peak_force_N, "held": self.held}


def holding_event(event_type: str) -> PerturbationEvent:
    magnitude = HOLDING_TORQUE_NM if event_type in TORQUE_EVENTS else HOLDING_FORCE_N
    return PerturbationEvent(event_type, EVENT_START_S, EVENT_DURATION_S, magnitude)


def run_holding_episode(session: GraspSession, event_type: str, seed: int) -> HoldingResult:
    session.reset(np.random.default_rng(seed), [holding_event(event_type)])
    stats = session.run(EPISODE_S)
    offset = session.world.object_pos_B() - session.settled_object_pos_B
    held = bool(session.world.touching().all() and np.linalg.norm(offset) < HELD_RADIUS_M)
    return HoldingResult(stats.max_displacement_m, stats.peak_force_N, held)


def run_holding_matrix(seed: int = 0, shapes=PAPER_SHAPES) -> dict[str, dict[str, dict]]:
    """{shape: {event type: result dict}} for every paper object and every non-pull event."""
    results = {}
    for shape in shapes:
        session = GraspSession(ObjectSpec(shape=shape))
        results[shape] = {e: run_holding_episode(session, e, seed).to_dict() for e in NON_PULL_EVENTS}
    return results
