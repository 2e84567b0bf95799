"""The paper's inner loop for one episode, without Gymnasium: grasp, then hold under a controller
while the person acts.

One ``step()`` is one sensor sample (``control_period_s``, 10 ms = the BioTac's 100 Hz): the
person's forces are set, the force source is read, the controller's efforts are computed, and the
physics runs ``nstep`` substeps in C with those efforts held.  The gymnasium environment wraps this
loop and adds observations, the release action and the outcome.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from handover_gym.control import EffortController, PositionController
from handover_gym.sensing import ForceSource, make_force_source
from handover_gym.grasp import GraspParams, GraspResult, close_grasp
from handover_gym.objects import ObjectSpec
from handover_gym.person import Person
from handover_gym.scenarios import PerturbationEvent
from handover_gym.world import TIMESTEP_S, World

CONTROL_PERIOD_S = 0.01  # one BioTac sample (about 100 Hz on the real sensor)


@dataclass
class HoldStats:
    """Figures of the hold so far (palm frame, SI units)."""

    peak_force_N: float = 0.0  # largest fingertip force norm (true contact force)
    max_displacement_m: float = 0.0  # largest distance of the object from its settled position
    lost_contact_samples: int = 0  # samples with fewer than two skins touching the object
    forces_B: list[np.ndarray] = field(default_factory=list)  # per sample, when recording


class GraspSession:
    """World + controller + force source + person: the inner loop of one episode."""

    def __init__(self, obj: ObjectSpec = ObjectSpec(), controller: str = "effort",
                 force_source: str | ForceSource = "biotac", effort_gain: float = 0.3,
                 posture_stiffness: float = 0.6,
                 grasp_params: GraspParams = GraspParams(), world: World | None = None):
        if controller not in ("effort", "position"):
            raise ValueError(f"controller must be one of ('effort', 'position'), got {controller!r}")
        self.world = world if world is not None else World(obj)
        self.controller_name = controller
        self.force_source = make_force_source(force_source) if isinstance(force_source, str) else force_source
        self.effort = EffortController(gain=effort_gain, posture_stiffness=posture_stiffness)
        self.servo = PositionController()
        self.grasp_params = grasp_params
        self.nstep = round(CONTROL_PERIOD_S / TIMESTEP_S)
        self.person = Person(self.world, ())
        self.grasp: GraspResult | None = None
        self.t0 = 0.0
        self.settled_object_pos_B = np.zeros(3)
        self.stats = HoldStats()
        self.record = False

    @property
    def controller(self) -> EffortController | PositionController:
        return self.effort if self.controller_name == "effort" else self.servo

    @property
    def time_s(self) -> float:
        """Time since the hold began (the scenario clock)."""
        return self.world.data.time - self.t0

    def reset(self, rng: np.random.Generator, events: Sequence[PerturbationEvent] = (),
              record: bool = False) -> None:
        """Tare the sensors, close a new grasp, capture its reference forces F̄, arm the person."""
        self.force_source.reset(self.world, rng)
        self.grasp = close_grasp(self.world, rng, self.grasp_params, self.servo)
        if self.controller_name == "effort":
            self.effort.attach(self.world)
            holding_torque = self.world.data.actuator_force[self.world.finger_actuator_id]
            self.effort.capture_reference(self.world, self.force_source.measure(self.world), holding_torque)
        self.person = Person(self.world, events)
        self.person.reset()
        self.t0 = self.world.data.time
        self.settled_object_pos_B = self.world.object_pos_B()
        self.stats = HoldStats()
        self.record = record

    def step(self) -> None:
        """One sensor sample: person, force source, controller, then the physics substeps."""
        world = self.world
        self.person.apply(self.time_s)
        self.controller.update(world, self.force_source.measure(world))
        world.step(self.nstep)
        self._bookkeep()

    def _bookkeep(self) -> None:
        world, stats = self.world, self.stats
        true_W = world.contact_forces_W()
        peak = math.sqrt(float((true_W * true_W).sum(axis=1).max()))
        if peak > stats.peak_force_N:
            stats.peak_force_N = peak
        offset = world.object_pos_B() - self.settled_object_pos_B
        displacement = math.sqrt(float(offset @ offset))
        if displacement > stats.max_displacement_m:
            stats.max_displacement_m = displacement
        if np.count_nonzero(world.touching()) < 2:
            stats.lost_contact_samples += 1
        if self.record:
            stats.forces_B.append(true_W @ world.palm_rot_W)

    def run(self, duration_s: float) -> HoldStats:
        for _ in range(round(duration_s / CONTROL_PERIOD_S)):
            self.step()
        return self.stats
