"""``handover_gym/ShadowHandover-v3`` (and ``-v2``, ``-v1``): when should the robot hand let go?"""

from __future__ import annotations

import os
import dataclasses
import sys
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from handover_gym.biotac import BioTacParams
from handover_gym.cache import OBJECTS_KEPT, LruCache
from handover_gym.grasp import GraspBank
from handover_gym.objects import ObjectSpec
from handover_gym.observations import DEFAULT_WINDOW, RAW_MODES, ObservationBuilder, observation_shape
from handover_gym.outcome import FORCE_LIMIT_N, OutcomeTracker
from handover_gym.scenarios import NOISE_SCALE_RANGE, PATIENCE_S, SamplerRanges, Scenario, check_number, sample
from handover_gym.sensing import FORCE_SOURCES, BioTacForceSource, make_force_source
from handover_gym.session import CONTROLLERS, GraspSession
# the version table lives in ``versions`` (below the session, which takes its defaults from it);
# ``env.VERSIONS`` stays importable from here
from handover_gym.versions import LATEST_VERSION, VERSIONS, world_version  # noqa: F401
from handover_gym.shipped_grasps import sampler_objects, shipped
from handover_gym.world import PhysicsInstability

if TYPE_CHECKING:
    from handover_gym.replay.snapshot import Snapshot

_PLAIN_ACTION_TYPES = (int, np.int64, np.int32)
RESET_OPTION_KEYS = ("scenario",)
MAX_RENDER_PIXELS = 4096  # a 4K frame (renders with EGL); a typo such as 48000 fails here, not deep in GL
DEFAULT_CAMERA = {"distance": 0.42, "azimuth": 145.0, "elevation": -20.0, "lookat": np.array([0.03, -0.08, 0.43])}

REWARD_RANGE = (-100.0, 100.0)  # any sensible scale; finite, so that returns stay numbers
PATIENCE_RANGE_S = (0.1, 10.0)
FORCE_LIMIT_RANGE_N = (0.1, 100.0)


@dataclass(frozen=True)
class RewardSpec:
    """Terminal rewards, one per outcome status, and the cost of a slow handover (per second)."""

    handover: float = 1.0
    latency_cost_per_s: float = 0.5
    held: float = 1.0
    false_release: float = -1.0
    drop: float = -1.0
    missed_handover: float = -1.0
    over_force: float = -1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            check_number(f"reward.{f.name}", getattr(self, f.name), *REWARD_RANGE)

    def of(self, status: str, latency_s: float | None) -> float:
        """The reward of an episode ending with ``status`` (and, for a handover, ``latency_s``):
        the status's reward, less ``latency_cost_per_s`` per second of a handover's latency."""
        if status == "handover":
            return self.handover - self.latency_cost_per_s * latency_s
        return float(getattr(self, status))


def _spec_from(kind, value, name: str, default=None):
    """A dataclass spec from an instance, a dict of its fields (unknown keys rejected; the others
    from ``default``, ``kind()`` unless given) or None (``default``)."""
    default = kind() if default is None else default
    if value is None:
        return default
    if isinstance(value, kind):
        return value
    if isinstance(value, dict):
        allowed = [f.name for f in fields(kind)]
        unknown = sorted(set(value) - set(allowed))
        if unknown:
            raise ValueError(f"{name}: unknown key(s) {unknown}; allowed keys are {allowed}")
        try:
            return dataclasses.replace(default, **value)
        except ValueError as err:
            raise ValueError(f"{name}: {err}") from None
    raise ValueError(f"{name} must be a {kind.__name__}, a dict of its fields or None, got {type(value).__name__}")


def _has_display() -> bool:
    """Whether GLFW can open a window: always on Windows and macOS, with an X or Wayland display on Linux."""
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class ShadowHandoverEnv(gym.Env):
    """A Shadow hand holds an object in a tripod grasp of three BioTac fingertips while a person
    perturbs it; the policy decides at every BioTac sample whether to let go.

    Under the policy runs the inner loop of Gómez Eguíluz et al. (IROS 2017): the BioTac contact
    force estimate (Eq. 1-2) fed back into the effort controller that keeps the grasp (Sec. II-A).
    A person pushes, lifts, presses or twists the object (not holding it) or grasps it and pulls it
    out of the palm; or grips it without meaning to take it (an unintended grasp).  The person's
    grip builds over the receiver's grip time (``person``): releasing during a pull hands the object
    over only once the person can carry it, else it falls; releasing at any other time lets it fall.

    ## Action Space

    ``Discrete(2)``: 0 keep holding, 1 release.  After a release the fingers open with a fixed
    command, the episode runs on until its outcome is decided, and further actions are ignored.

    ## Observation Space

    ``Box(-inf, inf, float32)``, from the force source only (the ground truth is in ``info``):

    | ``observation`` | shape | content |
    | --- | --- | --- |
    | ``features`` (default) | (31,) | ᴱf, ᴮf per finger, load force ᴮf_L, Δᴮf_L, Δᴱf (``observations``) |
    | ``forces`` | (window, 18) | ᴮf and ᴱf of the last ``window`` samples |
    | ``raw`` | (window, 3, 20) | tared PDC and 19 electrodes per finger (``biotac`` only) |

    Forces are divided by 5 N, raw counts by 1000.

    ## Rewards

    Zero at every step but the last, whose reward is the outcome's (``RewardSpec``): ``handover``
    +1 minus 0.5 per second of latency (release time − pull onset), ``held`` +1, and −1 for
    ``false_release``, ``drop``, ``missed_handover`` and ``over_force``.  The reward thus ranks
    policies as the benchmark's metrics do.

    ## Starting State

    A settled tripod grasp of the scenario's object (drawn from a bank of grasps, each with
    randomised placement, posture and closing forces: shipped with the package for every object the
    default samplers and the suites draw, ``shipped_grasps``, else closed once per process at the
    object's first reset, about 250 ms), the BioTacs tared, the
    effort controller's references captured.  Without ``options["scenario"]`` the scenario is
    drawn from ``scenarios.sample`` with the env's generator.

    ## Info

    Every step's ``info`` holds ground truth a policy must not read (the harness never gives it to
    one): ``time_s``, ``active_events`` (the event types in progress), ``pull_in_progress``,
    ``receiver_can_carry`` (a pull's grip already holds the object's weight: a release now hands
    over; the supervised reference's label) and ``released``; the last step adds ``outcome``.

    ## Episode End

    ``terminated`` when the outcome is decided: ``info["outcome"]`` holds its status and its figures
    (release time, pull onset, latency, peak fingertip force, whether the object fell, the drop's
    cause, the person's load share at the release).  The statuses (``outcome`` holds the rule):

    | status | when |
    | --- | --- |
    | ``handover`` | released during a pull, and the person carries the object alone |
    | ``held`` | no pull, never released, the object still in the grasp at the end |
    | ``false_release`` | released while no pull was in progress (an unintended grasp is not a pull) |
    | ``drop`` | the object fell with nobody holding it: the grasp failed, or released before the receiver could hold it |
    | ``missed_handover`` | a pull not answered within the patience (or pulled out of closed fingers) |
    | ``over_force`` | a fingertip's true contact force beyond ``force_limit_N`` |
    ``truncated`` only when the physics became unstable, with ``info["truncation_reason"]``.

    ## Arguments

    | kwarg | default | meaning |
    | --- | --- | --- |
    | ``version`` | 2 | the world's version (``VERSIONS``; the registered ``-v1`` passes 1) |
    | ``object`` | None | an ``ObjectSpec`` (or dict) used by every sampled scenario |
    | ``observation`` | "features" | ``features``, ``forces`` or ``raw`` |
    | ``window`` | 5 | samples in the observation window (0.05 s, the paper's Δt) |
    | ``controller`` | "effort" | ``effort`` (the paper's) or ``position`` (its comparator) |
    | ``force_source`` | "biotac" | ``biotac`` or ``oracle`` (true contact forces) |
    | ``noise_scale`` | 1.0 | multiplies each scenario's sensor noise and drift |
    | ``sampler`` | None | ``SamplerRanges`` (or dict of the fields that differ from the version's, ``SAMPLER_V2`` in v2) |
    | ``reward`` | None | ``RewardSpec`` (or dict) |
    | ``patience_s`` | 2.0 | how long a pull waits for the release before it is missed |
    | ``force_limit_N`` | 10.0 | fingertip force beyond which the episode ends as ``over_force`` |
    | ``grasp_bank_size`` | 4 | settled grasps kept per object (the shipped ones first, ``shipped_grasps``) |
    | ``render_mode`` | None | ``rgb_array``, ``depth_array`` or ``human`` (Gymnasium's MuJoCo renderer) |
    | ``width``, ``height`` | 480 | rendered image size in pixels, 1 to ``MAX_RENDER_PIXELS`` |

    The env keeps the sessions (compiled world, controller) and banked grasps of the
    ``cache.OBJECTS_KEPT`` (64) objects it used last, so memory stays bounded whatever objects
    the scenarios name; an object dropped and used again gives the same episodes.

    ``gym.make`` does not wrap this env in Gymnasium's passive env checker (the registration sets
    ``disable_env_checker``): the checker keeps a half-done state after a first ``reset`` that
    raises, so one bad scenario would break every later ``step``.  The tests run Gymnasium's full
    ``check_env`` instead, render checks included, on a machine without a display (where an env's
    ``metadata["render_modes"]`` leaves ``human`` out).  A ``reset`` that raises (a bad scenario or
    option) leaves the env as it was.

    ## Version History

    * v3: v2's world, with gentle pulls in the default sampler (``scenarios.SAMPLER_V3``): three
      pulls in ten are drawn 1-3 N over 1-3 s, a careful person taking the object slowly (the
      sampler's ``gentle_pull_probability``, ``gentle_pull_N``, ``gentle_pull_duration_s``).  The
      person, the BioTac, the observation, action, rewards and outcome rules are v2's: a scenario
      plays the same under v2 and v3.
    * v2: the receiver pulls as people pull (``person.PersonV2``): the arm regulates the
      pull's force, so a pull's ``magnitude`` is the force it applies against a firm hold, and
      retracts at a hand's speed once the object comes free; the grip tracks the load it carries
      with the receiver's margin over slip (the event's new ``grip_margin``), never below the grip
      built over ``grip_time`` for the object's weight, up to the person's maximum
      (``grip_capacity``, now N); ``receiver_can_carry`` when the grip's vertical axis holds the
      weight.  The default sampler is ``scenarios.SAMPLER_V2`` (grip 12-20 N, margin 10-40 %, pulls
      1.5-6 N over 0.2-1.0 s) and the paper's protocol pulls as a decided person does (3-6 N over
      0.1-0.2 s, ``scenarios.PAPER_RECEIVER``).  The BioTac model responds to shear as the real
      sensor does (``BioTacParams(shear_model="skin_stretch")``, ``biotac``).  The observation's
      layout, the action, rewards and outcome rules are v1's.
    * v1: the receiver's grip builds over a grip time up to a capacity, and beyond it the object
      slips (frictional pad, ``person``); a release before the person can carry the object drops
      it (``drop_cause`` ``released_early``; ``grasp_failed`` without a release); the unintended
      grasp event; the person's load share at the release in the outcome; a drop is a fall with
      nobody holding the object; the episode extends so that a pull runs its patience; scenario
      timing drawn so that no clock or event count tells a pull (``scenarios.SamplerRanges``);
      ``info["receiver_can_carry"]``; the passive env checker off in the registration.
    * v0: first release.
    """

    # Every mode the class can render; an instance declares ``human`` only where a display exists
    # (``__init__``), since Gymnasium's ``check_env`` builds the env in each declared mode.
    metadata = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 25}

    def __init__(self, object=None, version: int = LATEST_VERSION, observation: str = "features", window: int = DEFAULT_WINDOW,
                 controller: str = "effort", force_source: str = "biotac", noise_scale: float = 1.0,
                 sampler=None, reward=None, patience_s: float = PATIENCE_S, force_limit_N: float = FORCE_LIMIT_N,
                 grasp_bank_size: int = 4, render_mode: str | None = None, width: int = 480, height: int = 480):
        world = world_version(version)  # checked first
        if controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
        if force_source not in FORCE_SOURCES:
            raise ValueError(f"force_source must be one of {FORCE_SOURCES}, got {force_source!r}")
        if observation in RAW_MODES and force_source != "biotac":
            raise ValueError(f"observation {observation!r} needs force_source 'biotac' (the oracle has no electrodes)")
        modes = type(self).metadata["render_modes"]
        if render_mode is not None and render_mode not in modes:
            raise ValueError(f"render_mode must be one of {modes} or None, got {render_mode!r}")
        self.metadata = {**type(self).metadata, "render_modes": [m for m in modes if m != "human" or _has_display()]}
        for key, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_RENDER_PIXELS:
                raise ValueError(f"{key} must be an integer in [1, {MAX_RENDER_PIXELS}] pixels, got {value!r}")
        if isinstance(grasp_bank_size, bool) or not isinstance(grasp_bank_size, int) or grasp_bank_size < 1:
            raise ValueError(f"grasp_bank_size must be an integer >= 1, got {grasp_bank_size!r}")
        if render_mode == "human" and not _has_display():  # GLFW would abort the process
            raise RuntimeError("render_mode 'human' needs a display (DISPLAY or WAYLAND_DISPLAY is not set); "
                               "use render_mode='rgb_array' on a machine without one")
        for key, value, (lo, hi) in (("noise_scale", noise_scale, NOISE_SCALE_RANGE),
                                     ("patience_s", patience_s, PATIENCE_RANGE_S),
                                     ("force_limit_N", force_limit_N, FORCE_LIMIT_RANGE_N)):
            check_number(key, value, lo, hi)
        self.object_spec = None if object is None else _spec_from(ObjectSpec, object, "object")
        self.observation_mode, self.window = observation, window
        self.controller_name, self.force_source_name = controller, force_source
        self.noise_scale, self.patience_s, self.force_limit_N = float(noise_scale), float(patience_s), float(force_limit_N)
        self.version, self._world_version = version, world
        self.grasp_bank_size = grasp_bank_size
        self.sampler = _spec_from(SamplerRanges, sampler, "sampler", self._world_version.sampler)
        self.reward_spec = _spec_from(RewardSpec, reward, "reward")
        self.observations = ObservationBuilder(observation, window)
        self.observation_space = spaces.Box(-np.inf, np.inf, observation_shape(observation, window), np.float32)
        self.action_space = spaces.Discrete(2)
        self.render_mode, self.width, self.height = render_mode, width, height
        self._bank = GraspBank(grasp_bank_size, objects_kept=OBJECTS_KEPT, shipped=shipped())
        self._sessions: LruCache = LruCache(OBJECTS_KEPT)  # ObjectSpec -> GraspSession
        self._session: GraspSession | None = None
        self._tracker: OutcomeTracker | None = None
        self._scenario: Scenario | None = None
        self._renderer = None
        self._renderer_model = None
        self._finished = False

    # -- episode ------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        given = self._scenario_from(options)  # checked first: a bad option changes nothing
        super().reset(seed=seed)
        self._scenario = self._sampled_scenario() if given is None else given
        session = self._session_for(self._scenario.object)
        session.force_source = self._force_source_for(self._scenario)
        session.reset(self.np_random, self._scenario.events, bank=self._bank)
        self._session = session
        self._tracker = OutcomeTracker(self._scenario.pull, self._scenario.duration, self.patience_s,
                                       self.force_limit_N)
        self._finished = False
        estimate = session.force_source.measure(session.world)
        self.observations.reset(*self._sample(estimate))
        info = self._info()
        info["scenario"] = self._scenario.to_dict()
        return self.observations.observation(), info

    def step(self, action):
        if self._session is None:
            raise ResetNeeded("call reset() before step()")
        if self._finished:
            raise ResetNeeded("the episode has ended (terminated or truncated): call reset() before step()")
        release = self.is_release(action)
        session, tracker = self._session, self._tracker
        if release and session.released_at_s is None:
            session.release()
            tracker.on_release(session.time_s, session.person_load_share())
        try:
            session.step()
        except PhysicsInstability as err:
            self._finished = True
            info = self._info()
            info["truncation_reason"] = err.reason
            return self.observations.observation(), 0.0, False, True, info
        truth, t = session.sample, session.time_s
        tracker.update(t, truth.peak_force_N, -float(truth.offset_B[2]), truth.displacement_m,
                       truth.touching, truth.person_holding)
        self.observations.push(*self._sample(session.last_estimate))
        info = self._info(t)
        terminated = tracker.status is not None
        reward = 0.0
        if terminated:
            self._finished = True
            outcome = tracker.outcome()
            info["outcome"] = outcome.to_dict()
            reward = self._reward(outcome.status, outcome.latency_s)
        if self.render_mode == "human":
            self.render()
        return self.observations.observation(), reward, terminated, False, info

    # -- snapshots (``snapshot``: record once, replay every release) ------------------------------
    def start_recording(self, on: bool = True) -> None:
        """After ``reset``: keep at every step what ``snapshot`` needs (the physics runs the same
        substeps, split in two calls); ``on=False`` stops."""
        if self._session is None:
            raise ResetNeeded("call reset() before start_recording()")
        self._session.world.keep_last_substep_state = on

    def snapshot(self, step: int) -> Snapshot:
        """The whole state of the running episode after ``step`` steps (``handover_gym.replay.snapshot``)."""
        # imported here: the replay package is built on this env (its package imports this module)
        from handover_gym.replay import snapshot as episode_snapshot

        if self._session is None or self._finished:
            raise ValueError("snapshot: needs a running episode (reset, not ended)")
        return episode_snapshot.take(self._session, self.observations, self._tracker, self.np_random, step)

    def restore_snapshot(self, saved: Snapshot) -> None:
        """Continue the episode from ``saved``; call after a reset with its seed and scenario."""
        from handover_gym.replay import snapshot as episode_snapshot

        if self._session is None:
            raise ResetNeeded("call reset() with the episode's seed and scenario before restore_snapshot()")
        episode_snapshot.restore(self._session, self.observations, self._tracker, self.np_random, saved)
        self._finished = False

    def reward_of(self, status: str, latency_s: float | None) -> float:
        """The reward an episode ending with ``status`` (and, for a handover, ``latency_s``) earns."""
        return self._reward(status, latency_s)

    @staticmethod
    def is_release(action) -> bool:
        """Whether ``action`` releases: 0 holds, 1 releases (a Python or numpy integer, or a bool);
        anything else raises ValueError, as ``step`` does (the rule needs no env:
        ``ShadowHandoverEnv.is_release(action)``)."""
        if type(action) in _PLAIN_ACTION_TYPES and (action == 0 or action == 1):  # the common case, quickly
            return bool(action)
        value = np.asarray(action)
        if value.shape != () or not (np.issubdtype(value.dtype, np.integer) or value.dtype == np.bool_):
            raise ValueError(f"action must be an integer scalar in {{0, 1}} (0 hold, 1 release), got {action!r}")
        if int(value) not in (0, 1):
            raise ValueError(f"action must be 0 (hold) or 1 (release), got {int(value)}")
        return bool(value)

    def prefill_grasp_bank(self) -> int:
        """Fill the bank with the grasps of every object the sampler can draw (or of ``object``),
        so that no later reset pays for them: the shipped ones (``shipped_grasps``) are read, the
        others closed (measured: docs/performance.md, "Warm from the first reset").  Returns the
        number of objects."""
        objects = [self.object_spec] if self.object_spec is not None else sampler_objects(self.sampler)
        for obj in objects:
            session = self._session_for(obj)
            self._bank.draw(session.world, session.servo, np.random.default_rng(0))
        return len(objects)

    @property
    def physics_time_s(self) -> float:
        """Wall time (s) spent inside MuJoCo's ``mj_step`` by the worlds this env keeps (one per
        object, the ``OBJECTS_KEPT`` used last; a dropped world's time goes with it): the
        benchmark's physics clock."""
        return sum((session.world.physics_time_s for session in self._sessions.values()), 0.0)

    # -- rendering ----------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: pass render_mode='rgb_array' to gym.make")
            return None
        if self._session is None:
            raise ResetNeeded("call reset() before render()")
        world = self._session.world
        if self._renderer is None or self._renderer_model is not world.model:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            if self._renderer is not None:
                self._renderer.close()
            self._renderer = MujocoRenderer(world.model, world.data, default_cam_config=DEFAULT_CAMERA,
                                            width=self.width, height=self.height)
            self._renderer_model = world.model
        try:
            return self._renderer.render(self.render_mode)
        except Exception as err:  # no GL context: say which backends to try
            raise RuntimeError(
                f"rendering failed ({err}); on a machine without a display set MUJOCO_GL=egl, or "
                "MUJOCO_GL=osmesa where EGL is missing (apt-get install libosmesa6), before importing mujoco"
            ) from err

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- helpers ------------------------------------------------------------------------------
    def _scenario_from(self, options: dict | None) -> Scenario | None:
        """The scenario of ``reset``'s options, checked; None when it is to be sampled."""
        options = {} if options is None else options
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict or None, got {type(options).__name__}")
        unknown = sorted(set(options) - set(RESET_OPTION_KEYS))
        if unknown:
            raise ValueError(f"options: unknown key(s) {unknown}; allowed keys are {list(RESET_OPTION_KEYS)}")
        scenario = options.get("scenario")
        if isinstance(scenario, Scenario):
            return scenario
        if isinstance(scenario, dict):
            return Scenario.from_dict(scenario)
        if scenario is not None:
            raise ValueError(f"options['scenario'] must be a Scenario or a dict, got {type(scenario).__name__}")
        return None

    def _sampled_scenario(self) -> Scenario:
        drawn = sample(self.np_random, self.sampler)
        if self.object_spec is not None:
            drawn = Scenario(self.object_spec, drawn.events, drawn.sensor, drawn.duration)
        return drawn

    def _session_for(self, obj: ObjectSpec) -> GraspSession:
        return self._sessions.get_or_build(
            obj, lambda: GraspSession(obj, controller=self.controller_name, force_source="oracle", version=self.version))

    def _force_source_for(self, scenario: Scenario):
        """The env's force source with the scenario's sensor noise and drift (times ``noise_scale``).

        Built anew at every reset and handed to the session: the noise and drift are the
        scenario's (they vary per scenario), and a BioTac array's parameters are fixed when it is
        made.  The session is built with the oracle only because it needs some source before its
        first reset; no episode ever runs on it."""
        params = BioTacParams(noise_scale=scenario.sensor.noise_scale * self.noise_scale,
                              drift_scale=scenario.sensor.drift_scale * self.noise_scale,
                              **self._world_version.biotac)
        return make_force_source(self.force_source_name, params)

    def _sample(self, estimate) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(ᴮf (3, 3), ᴱf (3, 3), raw (3, 20) or None) of a force-source estimate: the finger's
        force on the object in the palm and in each fingertip frame.  The BioTac source keeps its
        ᴱf (the object's force on the tip, in the sensor frames it measured in): its negative is
        used as it is; the oracle keeps only ᴮf, turned into each fingertip frame here."""
        source = self._session.force_source
        raw = None
        if isinstance(source, BioTacForceSource):
            forces_E = -source.last_force_E
            if self.observation_mode in RAW_MODES:
                pdc_delta, electrode_delta = source.sensors.tared(source.last_reading)
                raw = np.concatenate([pdc_delta[:, None], electrode_delta], axis=1)
        else:
            world = self._session.world
            rot_E = world.data.site_xmat[world.biotac_site_ids].reshape(3, 3, 3)
            forces_W = estimate.forces_B @ world.palm_rot_W.T
            forces_E = (forces_W[:, None, :] @ rot_E)[:, 0, :]
        return estimate.forces_B, forces_E, raw

    def _info(self, t: float | None = None) -> dict:
        """The step's ground truth (see Info above) at ``t``, the session's time unless given."""
        session = self._session
        t = session.time_s if t is None else t
        return {
            "time_s": t,
            "active_events": [e.type for e in session.person.active_events(t)],
            "pull_in_progress": self._tracker.pull_in_progress(t),
            "receiver_can_carry": session.person.can_carry,
            "released": session.released_at_s is not None,
        }

    def _reward(self, status: str, latency_s: float | None) -> float:
        return self.reward_spec.of(status, latency_s)
