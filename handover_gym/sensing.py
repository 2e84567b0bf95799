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

import numpy as np

from handover_gym import hand
from handover_gym.biotac import (
    ELECTRODE_POS_E,
    BioTacArray,
    BioTacParams,
    BioTacReading,
    contact_weights,
    estimate_force_from_weights_E,
)
from handover_gym.world import CONTACTS_PER_SKIN, PAD_POINT_E, World

FORCE_SOURCES = ("biotac", "oracle")
_CONTACT_ROW = 7  # per-contact sensor values: found, force (3: normal, tangential, contact frame), pos (3)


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
        self.sensors = BioTacArray(
            n_sensors=len(hand.BIOTAC_FINGERS), params=params, rng=np.random.default_rng(0),
            skin_radius_m=hand.BIOTAC_SKIN_RADIUS_M, skin_axis_x_min_m=hand.BIOTAC_SKIN_SEGMENT_X_M[0],
            skin_axis_x_max_m=hand.BIOTAC_SKIN_SEGMENT_X_M[1],
        )
        self.last_reading: BioTacReading | None = None
        self.last_force_E = np.zeros((3, 3))  # force of the object on each fingertip, frame E (sensor's sign)
        self.last_estimate: ContactEstimate | None = None
        self._rows_idx: np.ndarray | None = None

    def reset(self, world: World, rng: np.random.Generator) -> None:
        """New per-episode sensor state from ``rng``, then the tare at rest (paper Sec. III)."""
        adr = np.array([f.contacts_adr for f in world.fingers])
        self._rows_idx = adr[:, None] + np.arange(CONTACTS_PER_SKIN * _CONTACT_ROW)
        self._net_idx = world._netforce_force_idx
        self._site_ids = np.array([f.biotac_site_id for f in world.fingers])
        self.sensors.reset(rng)
        self.sensors.tare()

    def contacts_E(self, world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each skin's contacts in its own BioTac frame: points (3, C, 3) m, forces of the object on
        the skin (3, C, 3) N, validity (3, C).

        The skin's net contact force (MuJoCo's ``netforce`` sensor, world frame) is shared among
        its contacts in proportion to their normal forces: exact for the single contact a capsule
        pad makes on a face, and it spares reconstructing each contact's frame in Python.
        """
        sd = world.data.sensordata
        rows = sd[self._rows_idx].reshape(3, CONTACTS_PER_SKIN, _CONTACT_ROW)
        valid = rows[..., 0] > 0
        normal_force = np.where(valid, rows[..., 1], 0.0)
        share = normal_force / np.maximum(normal_force.sum(axis=1, keepdims=True), 1e-12)  # (3, C)
        rot_E = world.data.site_xmat[self._site_ids].reshape(3, 3, 3)  # columns: E axes in world
        origin_W = world.data.site_xpos[self._site_ids]
        points_E = (rows[..., 4:7] - origin_W[:, None, :]) @ rot_E
        object_on_skin_E = -(sd[self._net_idx][:, None, :] @ rot_E)  # (3, 1, 3): minus skin-on-object
        return points_E, share[..., None] * object_on_skin_E, valid

    def measure(self, world: World) -> ContactEstimate:
        points_E, forces_E, valid = self.contacts_E(world)
        reading = self.sensors.sample(points_E, forces_E, valid)
        pdc_delta, electrode_delta = self.sensors.tared(reading)
        lam = contact_weights(electrode_delta, self.params.e_m_counts)
        object_on_tip_E = estimate_force_from_weights_E(pdc_delta, lam, self.params)
        self.last_reading, self.last_force_E = reading, object_on_tip_E
        rot_E = world.data.site_xmat[self._site_ids].reshape(3, 3, 3)
        # finger on object = -(object on fingertip); E -> world -> B (Algorithm 1, line 2)
        finger_on_object_W = -(rot_E @ object_on_tip_E[:, :, None])[:, :, 0]
        forces_B = finger_on_object_W @ world.palm_rot_W
        self.last_estimate = ContactEstimate(forces_B, self._contact_points_W(world, lam, rot_E))
        return self.last_estimate

    def _contact_points_W(self, world: World, lam: np.ndarray, rot_E: np.ndarray) -> np.ndarray:
        """λ-weighted electrode centre projected onto the skin; the pad point where nothing presses."""
        weight = lam.sum(axis=1, keepdims=True)  # (3, 1)
        centre_E = (lam @ ELECTRODE_POS_E) / np.maximum(weight, 1e-12)
        surface_E, _ = self.sensors.skin_surface_E(centre_E)
        surface_E = np.where(weight > 0, surface_E, PAD_POINT_E)
        return world.data.site_xpos[self._site_ids] + (rot_E @ surface_E[:, :, None])[:, :, 0]


def make_force_source(name: str, params: BioTacParams = BioTacParams()) -> ForceSource:
    if name == "biotac":
        return BioTacForceSource(params)
    if name == "oracle":
        return OracleForceSource()
    raise ValueError(f"force_source must be one of {FORCE_SOURCES}, got {name!r}")
