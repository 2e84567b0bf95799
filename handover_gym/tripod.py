"""The tripod grasp's geometry: where the object is held and the fingers' pre-grasp posture.

The tripod (thumb against first and middle finger, fingers on
the ``+z`` face of the object frame, thumb on the ``-z`` face) was found once by a least-squares
search over the ten actuated joints, the object centre and the grasp axis, for a 5 cm cube: pads on
the two faces, the skin normal 30 degrees from the pad towards the tip (electrodes 7-10) along the
grasp axis, so that the BioTac meets the face tip-first rather than lying flat on it, first and middle finger 11 mm either side of the
centre, the object clear of the palm and the joints at least 10 degrees inside their ranges where
possible.  The contact posture it gives is below (rounded to 0.1 degree); the pre-grasp posture is
the same search with the pads 12 mm outside the faces, the opening the closing phase travels.
"""

from __future__ import annotations

import mujoco
import numpy as np

DEG = np.pi / 180.0

# Object centre in the palm frame B (m) and grasp axis (unit, B; from thumb towards the fingers).
NOMINAL_OBJECT_POS_B = np.array([0.0311, -0.0817, 0.1178])
GRASP_AXIS_B = np.array([-0.5974, 0.4236, 0.6809])
# Direction from the middle to the first finger's contact (B): the object frame's x axis.
FINGER_LINE_B = np.array([0.7839, 0.4875, 0.3844])
PREGRASP_POSTURE_RAD = {
    name: value * DEG
    for name, value in {
        "THJ5": 48.1, "THJ4": 44.5, "THJ3": -2.3, "THJ2": -30.6,
        "FFJ4": 9.3, "FFJ3": 26.2, "FFJ2": 31.9,
        "MFJ4": 9.1, "MFJ3": 41.5, "MFJ2": 22.0,
    }.items()
}


def nominal_object_pose_B() -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and orientation (quaternion) of the object frame O in B: z_O along the grasp
    axis, x_O along the finger line (made orthogonal to z_O)."""
    z = GRASP_AXIS_B / np.linalg.norm(GRASP_AXIS_B)
    x = FINGER_LINE_B - (FINGER_LINE_B @ z) * z
    x /= np.linalg.norm(x)
    rot = np.stack([x, np.cross(z, x), z], axis=1)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    return NOMINAL_OBJECT_POS_B.copy(), quat
