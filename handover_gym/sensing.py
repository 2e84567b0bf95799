"""Force sources: what the effort controller (and, later, the policy) perceives of the contacts.

A force source turns the world into a ``ContactEstimate``: for each BioTac finger, the force it
exerts on the object (palm frame B, N) and the point of its skin where that force acts (world).

- ``BioTacForceSource`` (the default, ``biotac``): MuJoCo's contacts on each skin go through the
  BioTac model (PDC and 19 electrodes with noise, drift and 12-bit quantisation, ``biotac``), and
  the paper's estimator (Eq. 1-2) turns the tared readings back into a force in the fingertip frame
  E, which the finger's current pose converts to B (Algorithm 1, line 2).  The contact point is the
  λ-weighted centre of the electrodes, projected onto the skin.
- ``OracleForceSource`` (``oracle``): the true net contact force on each skin, the ablation.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numba
import numpy as np

from handover_gym import hand
from handover_gym.biotac import (
    N_ELECTRODES,
    SKIN_AXIS_X_M,
    SKIN_RADIUS_M,
    BioTacArray,
    BioTacParams,
    BioTacReading,
    project_onto_skin,
    sample_estimate_kernel,
)
from handover_gym.world import CONTACTS_PER_SKIN, PAD_POINT_E, World

FORCE_SOURCES = ("biotac", "oracle")
_CONTACT_ROW = 7  # per-contact sensor values: found, force (3: normal, tangential, contact frame), pos (3)


@numba.njit(cache=True)
def _sensor_frames_kernel(sensordata, contacts_adr, netforce_force_idx, site_xmat, site_xpos, site_ids,
                          points_E, forces_E, valid):
    """Each skin's contacts in its own BioTac frame (in place into the last three arguments).

    Read straight from ``MjData``: skin ``j``'s per-contact sensor values start at
    ``sensordata[contacts_adr[j]]``, ``_CONTACT_ROW`` per contact (found, force in the contact
    frame, point in world); its net force on the object (world) is at ``netforce_force_idx[j]``;
    its BioTac frame E is site ``site_ids[j]`` (rotation in ``site_xmat``, origin in ``site_xpos``).
    The net force is shared among a skin's contacts in proportion to their normal forces (exact for
    the single contact a capsule pad makes on a face); it is turned into the object's force on the skin.
    """
    n, n_contacts = valid.shape
    for j in range(n):
        row0 = contacts_adr[j]
        rot_E, origin_W = site_xmat[site_ids[j]].reshape(3, 3), site_xpos[site_ids[j]]
        total = 0.0
        for c in range(n_contacts):
            row = row0 + c * _CONTACT_ROW
            valid[j, c] = sensordata[row] > 0
            if valid[j, c]:
                total += sensordata[row + 1]
        for c in range(n_contacts):
            row = row0 + c * _CONTACT_ROW
            share = sensordata[row + 1] / max(total, 1e-12) if valid[j, c] else 0.0
            for k in range(3):
                p = 0.0
                f = 0.0
                for i in range(3):
                    p += (sensordata[row + 4 + i] - origin_W[i]) * rot_E[i, k]
                    f += sensordata[netforce_force_idx[j, i]] * rot_E[i, k]
                points_E[j, c, k] = p
                forces_E[j, c, k] = -share * f


@numba.njit(cache=True)
def _estimate_to_palm_kernel(object_on_tip_E, centre_E, weight_sum, site_xmat, site_xpos, site_ids, palm_rot_W,
                             pad_point_E, forces_B, points_W):
    """The finger's force on the object in the palm frame (Algorithm 1, line 2: E -> world -> B) and
    the contact point in world: the λ-weighted electrode centre projected onto the skin, or the pad
    point where nothing presses (in place into the last two arguments).  Finger ``j``'s frame E is
    site ``site_ids[j]`` of ``MjData`` (see ``_sensor_frames_kernel``)."""
    for j in range(object_on_tip_E.shape[0]):
        rot_E, origin_W = site_xmat[site_ids[j]].reshape(3, 3), site_xpos[site_ids[j]]
        if weight_sum[j] > 0:
            sx, sy, sz, _, _, _ = project_onto_skin(centre_E[j, 0], centre_E[j, 1], centre_E[j, 2],
                                                    SKIN_RADIUS_M, SKIN_AXIS_X_M[0], SKIN_AXIS_X_M[1])
        else:
            sx, sy, sz = pad_point_E[0], pad_point_E[1], pad_point_E[2]
        for i in range(3):
            points_W[j, i] = origin_W[i] + rot_E[i, 0] * sx + rot_E[i, 1] * sy + rot_E[i, 2] * sz
        ox, oy, oz = object_on_tip_E[j, 0], object_on_tip_E[j, 1], object_on_tip_E[j, 2]
        # the finger's force on the object, world frame (the object's on the tip, turned and negated)
        fx = -(rot_E[0, 0] * ox + rot_E[0, 1] * oy + rot_E[0, 2] * oz)
        fy = -(rot_E[1, 0] * ox + rot_E[1, 1] * oy + rot_E[1, 2] * oz)
        fz = -(rot_E[2, 0] * ox + rot_E[2, 1] * oy + rot_E[2, 2] * oz)
        for k in range(3):
            forces_B[j, k] = fx * palm_rot_W[0, k] + fy * palm_rot_W[1, k] + fz * palm_rot_W[2, k]


@numba.njit(cache=True)
def _measure_kernel(sensordata, site_xmat, site_xpos, palm_rot_W, layout, constants, state, standard_normal,
                    warmup_fraction, counts, object_on_tip_E, forces_B, points_W):
    """One BioTac sample of the three fingers in one compiled call (in place into the last four
    arguments): the contacts from ``MjData`` into the sensor frames (``_sensor_frames_kernel``),
    the BioTac model and the paper's estimate in E (``biotac.sample_estimate_kernel``, with
    ``BioTacArray.sample_inputs()``), then the estimate into the palm frame
    (``_estimate_to_palm_kernel``).  ``layout`` (3, 5) holds per finger its per-contact sensor's
    address, its ``netforce`` force indices (3) and its BioTac site.

    numba's cache keys this function on this file only: after editing a kernel of ``biotac``
    that it calls, delete ``handover_gym/__pycache__/sensing.*.nb*`` (or touch this file)."""
    n_contacts = CONTACTS_PER_SKIN
    points_E, forces_E = np.empty((3, n_contacts, 3)), np.empty((3, n_contacts, 3))
    valid = np.empty((3, n_contacts), dtype=np.bool_)
    contacts_adr, netforce_force_idx, site_ids = layout[:, 0], layout[:, 1:4], layout[:, 4]
    _sensor_frames_kernel(sensordata, contacts_adr, netforce_force_idx, site_xmat, site_xpos, site_ids, points_E,
                          forces_E, valid)
    centre_E, weight_sum = np.empty((3, 3)), np.empty(3)
    sample_estimate_kernel(points_E, forces_E, valid, constants, state, standard_normal, warmup_fraction, counts,
                           object_on_tip_E, centre_E, weight_sum)
    _estimate_to_palm_kernel(object_on_tip_E, centre_E, weight_sum, site_xmat, site_xpos, site_ids, palm_rot_W,
                             PAD_POINT_E, forces_B, points_W)


class ContactEstimate(NamedTuple):
    forces_B: np.ndarray  # (3, 3): force each BioTac finger exerts on the object, palm frame B, N
    points_W: np.ndarray  # (3, 3): where on each skin it acts, world frame, m


class ForceSource(Protocol):
    name: str

    def reset(self, world: World, rng: np.random.Generator) -> None:
        """Start an episode (before the grasp closes: the fingers touch nothing)."""

    def measure(self, world: World) -> ContactEstimate:
        """The three fingers' contact forces and points as this source perceives them."""


class OracleForceSource:
    """Ground truth from MuJoCo's ``netforce`` contact sensors on the skins."""

    name = "oracle"

    def reset(self, world: World, rng: np.random.Generator) -> None:
        """Nothing to reset: the truth has no state."""

    def measure(self, world: World) -> ContactEstimate:
        return ContactEstimate(world.contact_forces_B(), world.contact_points_W())


class BioTacForceSource:
    """The paper's sensing pipeline: contacts → BioTac readings → Eq. 1-2 estimate → base frame.

    One ``measure`` call is one BioTac sample (the sensor clock advances by 1 / sample rate); the
    controller calls it once per control period, which is the sensor period.  ``last_reading``,
    ``last_force_E`` and ``last_estimate`` keep the raw sample, the fingertip-frame estimate and the
    returned estimate for observations and reports.
    """

    name = "biotac"

    def __init__(self, params: BioTacParams = BioTacParams()):
        self.params = params
        self.sensors = BioTacArray(n_sensors=len(hand.BIOTAC_FINGERS), params=params, rng=np.random.default_rng(0))
        self._last_counts: np.ndarray | None = None  # the latest raw frame (3, 20)
        self.last_force_E = np.zeros((3, 3))  # force of the object on each fingertip, frame E (sensor's sign)
        self.last_estimate: ContactEstimate | None = None
        self._contacts_adr: np.ndarray | None = None

    @property
    def last_reading(self) -> BioTacReading | None:
        """The latest sample's raw readings (None before the first)."""
        return None if self._last_counts is None else BioTacReading.of_frame(self._last_counts)

    def reset(self, world: World, rng: np.random.Generator) -> None:
        """New per-episode sensor state from ``rng``, then the tare at rest (paper Sec. III)."""
        self._contacts_adr = np.array([f.contacts_adr for f in world.fingers])
        self._net_idx = world.netforce_force_idx
        self._site_ids = np.array([f.biotac_site_id for f in world.fingers])
        self._layout = np.column_stack([self._contacts_adr, self._net_idx, self._site_ids]).astype(np.int64)
        self.sensors.reset(rng)
        self.sensors.tare()

    def contacts_E(self, world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each skin's contacts in its own BioTac frame: points (3, C, 3) m, forces of the object on
        the skin (3, C, 3) N, validity (3, C) (see ``_sensor_frames_kernel``; ``measure`` computes
        them inside its own kernel)."""
        d = world.data
        points_E, forces_E = np.empty((3, CONTACTS_PER_SKIN, 3)), np.empty((3, CONTACTS_PER_SKIN, 3))
        valid = np.empty((3, CONTACTS_PER_SKIN), dtype=np.bool_)
        _sensor_frames_kernel(d.sensordata, self._contacts_adr, self._net_idx, d.site_xmat, d.site_xpos,
                              self._site_ids, points_E, forces_E, valid)
        return points_E, forces_E, valid

    def measure(self, world: World) -> ContactEstimate:
        d = world.data
        counts, object_on_tip_E = np.empty((3, 1 + N_ELECTRODES)), np.empty((3, 3))
        forces_B, points_W = np.empty((3, 3)), np.empty((3, 3))
        _measure_kernel(d.sensordata, d.site_xmat, d.site_xpos, world.palm_rot_W, self._layout,
                        *self.sensors.sample_inputs(), counts, object_on_tip_E, forces_B, points_W)
        self._last_counts, self.last_force_E = counts, object_on_tip_E
        self.last_estimate = ContactEstimate(forces_B, points_W)
        return self.last_estimate


def make_force_source(name: str, params: BioTacParams = BioTacParams()) -> ForceSource:
    """``biotac`` (with ``params``) or ``oracle`` (which has no parameters)."""
    if name == "biotac":
        return BioTacForceSource(params)
    if name == "oracle":
        return OracleForceSource()
    raise ValueError(f"force_source must be one of {FORCE_SOURCES}, got {name!r}")
