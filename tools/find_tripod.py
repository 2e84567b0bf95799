"""Search the tripod grasp of ``handover_gym.tripod``: run once, paste the printed constants there.

A least-squares search over the ten actuated joints of thumb, first and middle finger, the object
centre c and the grasp axis g (thumb towards the fingers), for a cube of ``--half-width``:

- the first and middle finger's contact points on the +g face, 11 mm either side of the centre
  along the face, their midpoint over the centre; the thumb's on the -g face, under the centre
  (a balanced tripod: the thumb's push passes between the two fingers');
- each contact's skin normal along the grasp axis, the contact point being the skin point whose
  normal is ``--contact-angle-deg`` from the pad (-z_E) towards the tip;
- the object clear of the palm; the joints inside their ranges by a margin where possible.

The pre-grasp posture is the same search with the faces ``--opening`` further out and c, g fixed.
Needs scipy (a development tool, not a dependency of the package):

    pip install scipy && python tools/find_tripod.py
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np
from scipy.optimize import least_squares

from handover_gym import hand

JOINTS = ["FFJ4", "FFJ3", "FFJ2", "MFJ4", "MFJ3", "MFJ2", "THJ5", "THJ4", "THJ3", "THJ2"]
FINGER_HALF_SPACING_M = 0.011  # half the knuckle spacing (22 mm) [D]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--half-width", type=float, default=0.025)
    parser.add_argument("--opening", type=float, default=0.012)
    parser.add_argument("--contact-angle-deg", type=float, default=30.0)
    parser.add_argument("--starts", type=int, default=80)
    parser.add_argument("--normal-weight", type=float, default=0.03, help="m per unit normal misalignment")
    args = parser.parse_args()

    spec = mujoco.MjSpec()
    hand.add_shadow_hand(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    qadr = [model.joint(j).qposadr[0] for j in JOINTS]
    lo = np.array([model.joint(j).range[0] for j in JOINTS])
    hi = np.array([model.joint(j).range[1] for j in JOINTS])
    margin = np.where(np.isin(JOINTS, ["FFJ4", "MFJ4"]), 0.2, 0.17)  # rad; J4 has only +-20 degrees
    angle = np.radians(args.contact_angle_deg)
    normal_E = np.array([np.sin(angle), 0.0, -np.cos(angle)])
    centre_E = np.array([hand.BIOTAC_SKIN_SEGMENT_X_M[1] if angle > 0 else -0.005, 0.0, 0.0])
    point_E = centre_E + hand.BIOTAC_SKIN_RADIUS_M * normal_E
    mujoco.mj_kinematics(model, data)
    palm_W = data.body("palm").xpos.copy()
    sites = [model.site(f"{f}_biotac").id for f in ("th", "ff", "mf")]

    def contacts(q):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        out = []
        for s in sites:
            rot = data.site_xmat[s].reshape(3, 3)
            out.append((data.site_xpos[s] + rot @ point_E - palm_W, rot @ normal_E))
        return out

    def axis(a, b):
        return np.array([np.sin(b), np.cos(b) * np.sin(a), np.cos(b) * np.cos(a)])

    def residuals(q, c, g, half):
        (pt, nt), (pf, nf), (pm, nm) = contacts(q)
        in_plane = np.eye(3) - np.outer(g, g)
        r = [(pf - c) @ g - half, (pm - c) @ g - half, (pt - c) @ g + half]
        r += list(5 * in_plane @ (pt - c)) + list(5 * in_plane @ ((pf + pm) / 2 - c))
        r += [np.linalg.norm(in_plane @ (pf - pm)) - 2 * FINGER_HALF_SPACING_M]
        w = args.normal_weight
        r += list(w * (nf + g)) + list(w * (nm + g)) + list(w * (nt - g))
        r += [10 * max(0.0, c[1] + 0.011 + half + 0.01)]  # palm front at y = -11 mm, 1 cm clearance
        r += list(0.3 * np.maximum(0, lo + margin - q)) + list(0.3 * np.maximum(0, q - hi + margin))
        return np.array(r)

    def full(x):
        return residuals(x[:10], x[10:13], axis(x[13], x[14]), args.half_width)

    best = None
    lower = np.r_[lo, [-0.1, -0.2, -0.05], -3, -1.2]
    upper = np.r_[hi, [0.15, 0.0, 0.3], 3, 1.2]
    for seed in range(args.starts):
        rng = np.random.default_rng(seed)
        x0 = np.r_[rng.uniform(lo, hi), [0.03, -0.07, 0.12], rng.uniform(-1.5, 1.5), rng.uniform(-0.8, 0.8)]
        sol = least_squares(full, x0, bounds=(lower, upper))
        if best is None or sol.cost < best.cost:
            best = sol
    x = best.x
    q, c, g = x[:10], x[10:13], axis(x[13], x[14])
    pre = least_squares(lambda qq: residuals(qq, c, g, args.half_width + args.opening), q, bounds=(lo, hi)).x
    (pt, nt), (pf, nf), (pm, nm) = contacts(q)
    line = (pf - pm) - ((pf - pm) @ g) * g
    line /= np.linalg.norm(line)
    print(f"cost {best.cost:.2e}; contact posture (deg):", {j: float(v) for j, v in zip(JOINTS, np.degrees(q).round(1))})
    print("normal misalignment (deg) th/ff/mf:",
          np.degrees(np.arccos(np.clip([nt @ g, -nf @ g, -nm @ g], -1, 1))).round(1))
    print(f"NOMINAL_OBJECT_POS_B = np.array({c.round(4).tolist()})")
    print(f"GRASP_AXIS_B = np.array({g.round(4).tolist()})")
    print(f"FINGER_LINE_B = np.array({line.round(4).tolist()})")
    print("PREGRASP_POSTURE_DEG =", {j: float(v) for j, v in zip(JOINTS, np.degrees(pre).round(1))})


if __name__ == "__main__":
    main()
