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

from handover_gym.control import EffortController, PositionController, set_torque_mode
from handover_gym.sensing import ForceSource, make_force_source
from handover_gym.grasp import GraspBank, GraspParams, close_grasp
from handover_gym.objects import ObjectSpec
from handover_gym.person import Person
from handover_gym.scenarios import PerturbationEvent
from handover_gym.versions import LATEST_VERSION, world_version
from handover_gym.world import TIMESTEP_S, World

CONTROLLERS = ("effort", "position")
CONTROL_PERIOD_S = 0.01  # one BioTac sample (about 100 Hz on the real sensor)
# Opening after a release: each fingertip pulled back along its holding force with 1 N, about the
# grasp's own force, so the fingers clear the object within a few tens of milliseconds.
OPEN_FORCE_N = 1.0


@dataclass
class SampleTruth:
    """Ground truth of the latest sample (for outcomes and analysis; never an observation)."""

    peak_force_N: float = 0.0  # largest fingertip force norm now
    offset_B: np.ndarray = field(default_factory=lambda: np.zeros(3))  # object from its settled place
    displacement_m: float = 0.0
    touching: int = 3  # fingertips touching the object
    person_holding: bool = False  # the person's grip is closed on the object


@dataclass
class HoldStats:
    """Figures of the hold so far (palm frame, SI units)."""

    peak_force_N: float = 0.0  # largest fingertip force norm (true contact force)
    max_displacement_m: float = 0.0  # largest distance of the object from its settled position
    lost_contact_samples: int = 0  # samples with fewer than two skins touching the object


class GraspSession:
    """World + controller + force source + person: the inner loop of one episode.

    ``version`` (``versions.VERSIONS``, default the latest) gives the defaults: the receiver
    (``person_model=None``) and the BioTac's settings of ``force_source="biotac"`` are that
    version's, as in ``ShadowHandoverEnv(version=...)``."""

    def __init__(self, obj: ObjectSpec = ObjectSpec(), controller: str = "effort",
                 force_source: str | ForceSource = "biotac", effort_gain: float = 0.3,
                 posture_stiffness: float = 0.6,
                 grasp_params: GraspParams = GraspParams(), world: World | None = None,
                 person_model: type[Person] | None = None, version: int = LATEST_VERSION):
        world_settings = world_version(version)
        if controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
        self.world = world if world is not None else World(obj)
        self.controller_name = controller
        self.version = version
        self.force_source = (make_force_source(force_source, world_settings.biotac_params())
                             if isinstance(force_source, str) else force_source)
        self.effort = EffortController(gain=effort_gain, posture_stiffness=posture_stiffness)
        self.servo = PositionController()
        self.grasp_params = grasp_params
        self.nstep = round(CONTROL_PERIOD_S / TIMESTEP_S)
        self.person_model = world_settings.person_model if person_model is None else person_model
        self.person_model.configure_world(self.world)
        self.person = self.person_model(self.world, ())
        self.t0 = 0.0
        self.released_at_s: float | None = None
        self.settled_object_pos_B = np.zeros(3)
        self.stats = HoldStats()
        self.sample = SampleTruth()
        self.last_estimate = None  # the force source's reading of the latest sample

    @property
    def controller(self) -> EffortController | PositionController:
        return self.effort if self.controller_name == "effort" else self.servo

    @property
    def time_s(self) -> float:
        """Time since the hold began (the scenario clock, s; rounded to the nanosecond so that the
        sum of 1 ms steps reads as the sample times it stands for)."""
        return round(self.world.data.time - self.t0, 9)

    def reset(self, rng: np.random.Generator, events: Sequence[PerturbationEvent] = (),
              bank: GraspBank | None = None) -> None:
        """Tare the sensors, close a new grasp (or draw a settled one from ``bank``), capture its
        reference forces F̄, arm the person."""
        self.force_source.reset(self.world, rng)
        if bank is None:
            holding_torque = close_grasp(self.world, rng, self.grasp_params, self.servo).holding_torque_nm
        else:
            grasp = bank.draw(self.world, self.servo, rng)
            self.servo.attach(self.world)
            self.world.set_state(grasp.state)
            holding_torque = grasp.holding_torque_nm
        if self.controller_name == "effort":
            self.effort.attach(self.world)
            self.effort.capture_reference(self.world, self.force_source.measure(self.world), holding_torque)
        self.released_at_s = None
        self.last_estimate = None
        self.person = self.person_model(self.world, events)
        self.person.reset()
        self.t0 = self.world.data.time
        self.settled_object_pos_B = self.world.object_pos_B()
        self.stats = HoldStats()
        self.sample = SampleTruth()

    def release(self) -> None:
        """Let go: the fingers open with a fixed command, the torque that would pull each fingertip
        ``OPEN_FORCE_N`` back along its holding force, held until the episode ends."""
        world = self.world
        estimate = self.force_source.measure(world) if self.last_estimate is None else self.last_estimate
        hold = self.effort.f_hold_B if self.controller_name == "effort" else estimate.forces_B
        norms = np.linalg.norm(hold, axis=1, keepdims=True)
        away_B = -OPEN_FORCE_N * hold / np.maximum(norms, 1e-9)
        torque = world.joint_torques_for_forces(away_B, estimate.points_W)
        set_torque_mode(world)
        limit = world.finger_effort_limit_nm
        world.data.ctrl[world.finger_actuator_id] = np.clip(torque, -limit, limit)
        self.released_at_s = self.time_s

    def step(self) -> None:
        """One sensor sample: person, force source, controller, then the physics substeps."""
        world = self.world
        self.person.apply(self.time_s)
        self.last_estimate = self.force_source.measure(world)
        if self.released_at_s is None:
            self.controller.update(world, self.last_estimate)
        world.step(self.nstep)
        self._bookkeep()

    def _bookkeep(self) -> None:
        world, stats, sample = self.world, self.stats, self.sample
        peak, touching = world.peak_force_and_touching()
        sample.peak_force_N = peak
        if peak > stats.peak_force_N:
            stats.peak_force_N = peak
        sample.offset_B = offset = world.object_pos_B() - self.settled_object_pos_B
        sample.displacement_m = displacement = math.sqrt(float(offset @ offset))
        if displacement > stats.max_displacement_m:
            stats.max_displacement_m = displacement
        sample.touching = touching
        sample.person_holding = self.person.holding
        if touching < 2:
            stats.lost_contact_samples += 1

    def person_load_share(self) -> float:
        """The share of the object's weight the person carries now, in [0, 1]: the upward force of
        their grip over the weight (the load force of Mason & MacKenzie 2005: the giver's and the
        receiver's vertical support add up to the weight when the object is still), bounded by
        what a share is: a grip pushing down carries none of it (0), a grip lifting more than the
        weight, the fingers holding the object down against it, carries all of it (1)."""
        support = float(self.world.grip_force_W()[2]) / self.person.weight_N
        return min(max(support, 0.0), 1.0)

    def run(self, duration_s: float) -> HoldStats:
        for _ in range(round(duration_s / CONTROL_PERIOD_S)):
            self.step()
        return self.stats
