"""The Shadow Dexterous Hand with BioTac fingertips, built with ``mujoco.MjSpec``.

Kinematics (link lengths, joint origins, axes and ranges) are the real hand's, from Shadow's
kinematics drawing and ``sr_common`` description, cross-checked against MuJoCo Menagerie's
``shadow_hand`` model (numbers read, nothing copied).  Sources are tagged as in the project's
reference notes: [D] Shadow documentation / drawing Doc-Kin-C6, [SR] ``sr_common`` xacro,
[M] Menagerie, [NV] Narang et al. 2021 (BioTac FEM), [G] gymnasium-robotics hand model.

Frames.  The palm frame ``B`` (the paper's base frame) has its origin on the WRJ1 axis, ``z``
along the fingers and ``-y`` out of the palm (the palm faces ``-y``) [M][D].  Every BioTac carries a
site whose frame is the BioTac frame ``E`` of the electrode table: ``x`` along the finger axis
towards the tip, the fingerpad facing ``-z``.

BioTac mounting, as Shadow mounts it [SR biotac xacro]: on the first and middle finger the BioTac
replaces the middle and distal phalanges.  J2 drives an adapter, the BioTac is fixed 8 mm further
and J1 is a dummy held at 20 degrees, so each of these fingers has three actuated joints after the
palm (J4, J3, J2), the paper's "only three joints after the palm".  On the thumb the BioTac
replaces the distal phalanx (THJ1 a dummy at 20 degrees); THJ5..THJ2 are actuated.  Ring and little
finger keep the plain hand's coupled distal joints (one actuator on the tendon J1 + J2) and are
curled out of the way by position servos.

Joints of the three BioTac fingers carry torque actuators (``motor``) limited to the URDF effort
limits; the paper's effort controller writes those torques.  Wrist, ring and little finger are
held by position servos: the paper keeps them still and they are not part of its controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from handover_gym.biotac import SKIN_AXIS_X_M, SKIN_RADIUS_M

DEG = np.pi / 180.0

# ---- BioTac geometry (frame E) -------------------------------------------------------------
# The skin capsule is the sensor model's (``biotac``: radius 7.5 mm around x in [-13.5, 0.5] mm).
BIOTAC_SKIN_RADIUS_M = SKIN_RADIUS_M
BIOTAC_SKIN_SEGMENT_X_M = SKIN_AXIS_X_M
# Rigid core/back of the sensor between the mount and the skin (hard plastic, does not deform).
BIOTAC_CORE_RADIUS_M = 0.0065
# Mount-to-E-origin distance.  The fingertip is about 49 mm beyond J2 and the BioTac sits 8 mm past
# J2 [SR]: tip at 8 mm + 33 mm + 8 mm (skin tip at x_E = +8 mm) = 49 mm.
BIOTAC_MOUNT_TO_E_ORIGIN_M = 0.033
BIOTAC_FINGER_MASS_KG = 0.012  # [SR], marked approximate there
BIOTAC_THUMB_MASS_KG = 0.008  # [SR]
BIOTAC_ADAPTER_MASS_KG = 0.017  # finger adapter between J2 and the BioTac [SR]
BIOTAC_DUMMY_J1_RAD = 20.0 * DEG  # J1 / THJ1 held at about 20 degrees under a BioTac [SR]
BIOTAC_ADAPTER_LENGTH_M = 0.008  # BioTac fixed 8 mm past J2 [SR]
THUMB_BIOTAC_OFFSET_M = 0.010  # thumb BioTac fixed 10 mm out from the thumb middle link [SR]

# Rotation from a finger link frame (z along the link, pad towards -y) to the BioTac frame E
# (x along the finger, pad towards -z): x_E = z_link, y_E = x_link, z_E = y_link.
_LINK_TO_E = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # columns x_E, y_E, z_E

# ---- Kinematics [M][D] -----------------------------------------------------------------------
FOREARM_TO_WRIST_M = (0.0, -0.010, 0.213)  # [M]
WRIST_TO_PALM_M = (0.0, 0.0, 0.034)  # palm origin 34 mm above WRJ2 [M][D]
KNUCKLE_POS_M = {  # J4 = J3 origin in the palm frame
    "ff": (0.033, 0.0, 0.095),
    "mf": (0.011, 0.0, 0.099),
    "rf": (-0.011, 0.0, 0.095),
}
LF_J5_POS_M = (-0.033, 0.0, 0.02071)
LF_J5_AXIS = (0.5736, 0.0, 0.8192)
LF_METACARPAL_M = 0.06579
PROXIMAL_M, MIDDLE_M, DISTAL_M = 0.045, 0.025, 0.026  # finger phalanges [D][SR]
THUMB_BASE_POS_M = (0.034, -0.00858, 0.029)  # [M][D]
THUMB_BASE_QUAT = (np.cos(np.pi / 8), 0.0, np.sin(np.pi / 8), 0.0)  # 45 deg about y [M][D]
THUMB_PROXIMAL_M, THUMB_MIDDLE_M = 0.038, 0.032  # THJ4->THJ3, THJ2->THJ1 [M][SR][D]

JOINT_RANGE_DEG = {  # [M][D]
    "J4": (-20.0, 20.0),
    "J3": (-15.0, 90.0),
    "J2": (0.0, 90.0),
    "J1": (0.0, 90.0),
    "LFJ5": (0.0, 45.0),
    "THJ5": (-60.0, 60.0),
    "THJ4": (0.0, 70.0),
    "THJ3": (-12.0, 12.0),
    "THJ2": (-40.0, 40.0),
    "WRJ2": (-30.0, 10.0),
    "WRJ1": (-40.0, 28.0),
}

# ---- Actuation [D][SR][M] --------------------------------------------------------------------
EFFORT_LIMIT_NM = {  # URDF effort limits [SR]
    "J4": 2.0, "J3": 2.0, "J2": 2.0, "J1": 2.0,
    "THJ5": 5.0, "THJ4": 3.0, "THJ3": 2.0, "THJ2": 2.0,
    "WRJ2": 10.0, "WRJ1": 30.0,
}
FINGER_DAMPING_NMS = 0.1  # URDF damping, fingers [SR]
THUMB_DAMPING_NMS = 0.2  # URDF damping, thumb [SR]
WRIST_DAMPING_NMS = 0.5  # Menagerie wrist damping [M]
JOINT_ARMATURE_KGM2 = 0.0002  # reflected motor inertia, Menagerie's value [M]
JOINT_FRICTIONLOSS_NM = 0.01  # tendon/joint dry friction, Menagerie's value [M]
# Position servos of the joints that the paper's controller does not drive (wrist, ring, little).
# Stiffness of the order of a real hand's position loop: 2 N·m/rad moves a finger joint about
# 1 degree under 0.035 N·m, enough to hold a curled finger or the unloaded wrist still.
HOLD_SERVO_KP_NM_PER_RAD = {"wrist": 20.0, "finger": 2.0}

# Link masses (kg).  Shadow publishes only totals (hand about 4.3 kg with forearm); these are the
# masses of the model's links of the sizes above, of the order of [M]'s and [G]'s inertials.
PALM_MASS_KG = 0.3
KNUCKLE_MASS_KG = 0.008
PROXIMAL_MASS_KG = 0.03
MIDDLE_MASS_KG = 0.017
DISTAL_MASS_KG = 0.012
THUMB_BASE_MASS_KG = 0.010
THUMB_PROXIMAL_MASS_KG = 0.016
THUMB_MIDDLE_MASS_KG = 0.016

PALM_HALF_SIZE_M = (0.042, 0.011, 0.045)  # 84 mm wide, 22 mm thick [D], 90 mm from wrist to knuckles
LINK_RADIUS_M = 0.009  # phalanx capsules, about 18 mm thick fingers [D]

# Names of the three BioTac fingers in the paper's order j = 1, 2, 3 (thumb, first, middle).
BIOTAC_FINGERS = ("th", "ff", "mf")
ACTUATED_JOINTS = {
    "th": ("THJ5", "THJ4", "THJ3", "THJ2"),
    "ff": ("FFJ4", "FFJ3", "FFJ2"),
    "mf": ("MFJ4", "MFJ3", "MFJ2"),
}

# Collision bits.  Only the hand's outer surfaces and the object meet: no self-collision inside the
# hand (its own joint limits keep links apart), so the solver sees only grasp contacts.
HAND_CONTYPE, OBJECT_CONTYPE = 1, 2

# Curled pose of ring and little finger, out of the object's way (J3, J2+J1 tendon, J4, J5).
CURLED_POSE_RAD = {"J3": 80.0 * DEG, "J1J2": 160.0 * DEG, "J4": 0.0, "LFJ5": 0.0}


@dataclass(frozen=True)
class HandNames:
    """Names of the elements other modules look up in the compiled model."""

    hold_setpoint_rad: dict[str, float]  # position-servo actuator name -> its setpoint
    palm_body: str = "palm"
    biotac_site: tuple[str, ...] = tuple(f"{f}_biotac" for f in BIOTAC_FINGERS)
    biotac_skin_geom: tuple[str, ...] = tuple(f"{f}_skin" for f in BIOTAC_FINGERS)
    biotac_body: tuple[str, ...] = tuple(f"{f}_biotac" for f in BIOTAC_FINGERS)


def palm_pos_at_zero_pose_m(forearm_pos_m) -> np.ndarray:
    """Palm-frame origin in the world when the wrist is at zero (the palm is then world-aligned)."""
    return np.asarray(forearm_pos_m, float) + np.asarray(FOREARM_TO_WRIST_M) + np.asarray(WRIST_TO_PALM_M)


def _quat_from_matrix(rot: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).ravel())
    return quat


def _rot_x(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _range_rad(key: str) -> list[float]:
    lo, hi = JOINT_RANGE_DEG[key]
    return [lo * DEG, hi * DEG]


def _add_hinge(body, name: str, axis, range_key: str, damping: float):
    return body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=list(axis),
        range=_range_rad(range_key),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        damping=damping,
        armature=JOINT_ARMATURE_KGM2,
        frictionloss=JOINT_FRICTIONLOSS_NM,
    )


def _add_link_geom(body, length_m: float, mass_kg: float, rgba) -> None:
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, 0, 0, length_m],
        size=[LINK_RADIUS_M, 0, 0],
        mass=mass_kg,
        contype=HAND_CONTYPE,
        conaffinity=OBJECT_CONTYPE,
        rgba=rgba,
    )


def _add_biotac(parent_body, finger: str, pivot_pos_m, pivot_to_mount_m: float, mass_kg: float) -> None:
    """A BioTac on ``parent_body``, bent by the dummy J1 (20 degrees) at ``pivot_pos_m`` and fixed
    ``pivot_to_mount_m`` further along the bent axis.

    The rigid back (mount to skin) is visual only: it sits behind the skin and narrower than it, so
    in the tripod an object meets it only at a face's edge, where the real sensor's back would
    slide off; as a collider it produced such edge contacts in the thumb's closing, which no
    BioTac reading would show.  The compliant skin is a separate capsule whose contact softness
    comes from the object's contact parameters (foam + silicone in series, see ``objects``).
    """
    rot_link = _rot_x(BIOTAC_DUMMY_J1_RAD)  # flexion about the link x axis: tip towards -y
    rot_e = rot_link @ _LINK_TO_E
    e_origin = np.asarray(pivot_pos_m) + rot_link @ np.array([0.0, 0.0, pivot_to_mount_m + BIOTAC_MOUNT_TO_E_ORIGIN_M])
    body = parent_body.add_body(name=f"{finger}_biotac", pos=list(e_origin), quat=list(_quat_from_matrix(rot_e)))
    x0, x1 = BIOTAC_SKIN_SEGMENT_X_M
    body.add_geom(
        name=f"{finger}_core",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[-BIOTAC_MOUNT_TO_E_ORIGIN_M + BIOTAC_CORE_RADIUS_M, 0, 0, x0, 0, 0],
        size=[BIOTAC_CORE_RADIUS_M, 0, 0],
        mass=0.3 * mass_kg,
        contype=0,
        conaffinity=0,
        rgba=[0.15, 0.15, 0.15, 1],
    )
    body.add_geom(
        name=f"{finger}_skin",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[x0, 0, 0, x1, 0, 0],
        size=[BIOTAC_SKIN_RADIUS_M, 0, 0],
        mass=0.7 * mass_kg,
        contype=HAND_CONTYPE,
        conaffinity=OBJECT_CONTYPE,
        friction=[0.78, 0.005, 0.0001],  # skin friction 0.78 [NV]; torsional: ~5 mm contact patch
        condim=4,  # soft pad resists spin about the normal (torsional friction)
        rgba=[0.95, 0.8, 0.2, 1],
    )
    body.add_site(name=f"{finger}_biotac", size=[0.002, 0, 0], rgba=[1, 0, 0, 1])


def _add_knuckle_and_proximal(parent, finger: str, pos, j4_axis):
    """Knuckle (J4, abduction) and proximal phalanx (J3) of a finger; returns the proximal body."""
    up = finger.upper()
    knuckle = parent.add_body(name=f"{finger}_knuckle", pos=list(pos))
    _add_hinge(knuckle, f"{up}J4", j4_axis, "J4", FINGER_DAMPING_NMS)
    knuckle.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.004, 0, 0], mass=KNUCKLE_MASS_KG,
                     contype=0, conaffinity=0)
    proximal = knuckle.add_body(name=f"{finger}_proximal")
    _add_hinge(proximal, f"{up}J3", (1, 0, 0), "J3", FINGER_DAMPING_NMS)
    _add_link_geom(proximal, PROXIMAL_M, PROXIMAL_MASS_KG, [0.6, 0.6, 0.65, 1])
    return proximal


def _add_biotac_finger(palm, finger: str) -> None:
    """First or middle finger: knuckle (J4), proximal (J3), BioTac adapter (J2); J1 fixed."""
    up = finger.upper()
    proximal = _add_knuckle_and_proximal(palm, finger, KNUCKLE_POS_M[finger], (0, -1, 0))
    adapter = proximal.add_body(name=f"{finger}_adapter", pos=[0, 0, PROXIMAL_M])
    _add_hinge(adapter, f"{up}J2", (1, 0, 0), "J2", FINGER_DAMPING_NMS)
    adapter.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, fromto=[0, 0, 0, 0, 0, BIOTAC_ADAPTER_LENGTH_M],
                     size=[0.007, 0, 0], mass=BIOTAC_ADAPTER_MASS_KG, contype=0, conaffinity=0,
                     rgba=[0.3, 0.3, 0.3, 1])
    _add_biotac(adapter, finger, (0.0, 0.0, BIOTAC_ADAPTER_LENGTH_M), 0.0, BIOTAC_FINGER_MASS_KG)


def _add_plain_finger(spec, parent, finger: str, pos, j4_axis, setpoints: dict) -> None:
    """Ring or little finger of the plain hand: J4, J3, and J2/J1 coupled by one tendon motor."""
    up = finger.upper()
    proximal = _add_knuckle_and_proximal(parent, finger, pos, j4_axis)
    middle = proximal.add_body(name=f"{finger}_middle", pos=[0, 0, PROXIMAL_M])
    _add_hinge(middle, f"{up}J2", (1, 0, 0), "J2", FINGER_DAMPING_NMS)
    _add_link_geom(middle, MIDDLE_M, MIDDLE_MASS_KG, [0.6, 0.6, 0.65, 1])
    distal = middle.add_body(name=f"{finger}_distal", pos=[0, 0, MIDDLE_M])
    _add_hinge(distal, f"{up}J1", (1, 0, 0), "J1", FINGER_DAMPING_NMS)
    _add_link_geom(distal, DISTAL_M, DISTAL_MASS_KG, [0.6, 0.6, 0.65, 1])
    tendon = spec.add_tendon(name=f"{up}J0")  # J1 + J2 share one motor on the real hand [D][M]
    tendon.wrap_joint(f"{up}J1", 1.0)
    tendon.wrap_joint(f"{up}J2", 1.0)
    _add_hold_servo(spec, setpoints, f"{up}J3", CURLED_POSE_RAD["J3"], "finger", EFFORT_LIMIT_NM["J3"])
    _add_hold_servo(spec, setpoints, f"{up}J0", CURLED_POSE_RAD["J1J2"], "finger", EFFORT_LIMIT_NM["J2"],
                    on_tendon=True)
    _add_hold_servo(spec, setpoints, f"{up}J4", CURLED_POSE_RAD["J4"], "finger", EFFORT_LIMIT_NM["J4"])


def _add_thumb(palm) -> None:
    """Thumb: base (THJ5), proximal (THJ4), hub (THJ3), middle (THJ2), BioTac (THJ1 fixed)."""
    base = palm.add_body(name="th_base", pos=list(THUMB_BASE_POS_M), quat=list(THUMB_BASE_QUAT))
    _add_hinge(base, "THJ5", (0, 0, -1), "THJ5", THUMB_DAMPING_NMS)
    base.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.006, 0, 0], mass=THUMB_BASE_MASS_KG,
                  contype=0, conaffinity=0)
    proximal = base.add_body(name="th_proximal")
    _add_hinge(proximal, "THJ4", (1, 0, 0), "THJ4", THUMB_DAMPING_NMS)
    _add_link_geom(proximal, THUMB_PROXIMAL_M, THUMB_PROXIMAL_MASS_KG, [0.6, 0.6, 0.65, 1])
    hub = proximal.add_body(name="th_hub", pos=[0, 0, THUMB_PROXIMAL_M])
    _add_hinge(hub, "THJ3", (1, 0, 0), "THJ3", THUMB_DAMPING_NMS)
    hub.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.004, 0, 0], mass=0.002, contype=0, conaffinity=0)
    middle = hub.add_body(name="th_middle")
    _add_hinge(middle, "THJ2", (0, -1, 0), "THJ2", THUMB_DAMPING_NMS)
    _add_link_geom(middle, THUMB_MIDDLE_M, THUMB_MIDDLE_MASS_KG, [0.6, 0.6, 0.65, 1])
    # The thumb BioTac replaces the distal phalanx: THJ1 (end of the middle link) is a dummy at
    # 20 degrees and the sensor is fixed 10 mm out from it [SR].
    _add_biotac(middle, "th", (0.0, 0.0, THUMB_MIDDLE_M), THUMB_BIOTAC_OFFSET_M, BIOTAC_THUMB_MASS_KG)


def _add_hold_servo(spec, setpoints: dict, target: str, setpoint_rad: float, kind: str, limit_nm: float,
                    on_tendon: bool = False) -> None:
    act = spec.add_actuator(name=f"hold_{target}", target=target)
    act.trntype = mujoco.mjtTrn.mjTRN_TENDON if on_tendon else mujoco.mjtTrn.mjTRN_JOINT
    kp = HOLD_SERVO_KP_NM_PER_RAD[kind]
    act.set_to_position(kp=kp, kv=0.1 * kp)
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-limit_nm, limit_nm]
    setpoints[act.name] = setpoint_rad


def _add_finger_actuator(spec, joint: str, limit_nm: float) -> None:
    """Joint actuator of a BioTac finger: force = gain·ctrl + b1·q + b2·q̇, clipped to the effort limit.

    Created as a torque motor (gain 1, no bias: ``ctrl`` is the joint torque in N·m).  The position
    comparator of ``control`` turns it into a PD servo by setting gain kp and bias (-kp, -kv), so
    that servo runs in C at the physics rate like the real hand's 1 kHz position loop.
    """
    act = spec.add_actuator(name=f"finger_{joint}", target=joint)
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.set_to_motor()
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-limit_nm, limit_nm]


def _joint_limit_key(joint: str) -> str:
    return joint if joint.startswith("TH") or joint.startswith("WR") else joint[2:]


def add_shadow_hand(spec: mujoco.MjSpec, forearm_pos_m=(0.0, 0.0, 0.0), forearm_quat=(1.0, 0.0, 0.0, 0.0)) -> HandNames:
    """Add the hand to ``spec``: a fixed forearm, wrist (WRJ2, WRJ1), palm and five fingers.

    Returns the names of the elements the world and controllers look up.  Hand bodies carry
    ``gravcomp=1``: the paper's effort law (Sec. II-A) sets joint torques from contact forces only,
    and a real hand's link weights are carried by its tendon friction and low-level loops; without
    compensation the fingers' own weight (about 0.015 N·m per joint) would bias the grasp forces.
    """
    spec.compiler.degree = False  # every angle in this module is in radians
    forearm = spec.worldbody.add_body(name="forearm", pos=list(forearm_pos_m), quat=list(forearm_quat))
    forearm.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, fromto=[0, -0.01, 0.0, 0, -0.01, 0.19],
                     size=[0.04, 0, 0], contype=0, conaffinity=0, rgba=[0.2, 0.2, 0.25, 1])
    wrist = forearm.add_body(name="wrist", pos=list(FOREARM_TO_WRIST_M))
    _add_hinge(wrist, "WRJ2", (0, 1, 0), "WRJ2", WRIST_DAMPING_NMS)
    wrist.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[-0.015, 0, 0, 0.015, 0, 0], size=[0.012, 0, 0],
                   mass=0.1, contype=0, conaffinity=0, rgba=[0.4, 0.4, 0.45, 1])
    palm = wrist.add_body(name="palm", pos=list(WRIST_TO_PALM_M))
    _add_hinge(palm, "WRJ1", (1, 0, 0), "WRJ1", WRIST_DAMPING_NMS)
    palm.add_geom(name="palm", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0, 0, PALM_HALF_SIZE_M[2]],
                  size=list(PALM_HALF_SIZE_M), mass=PALM_MASS_KG, contype=HAND_CONTYPE,
                  conaffinity=OBJECT_CONTYPE, rgba=[0.45, 0.45, 0.5, 1])
    for finger in ("ff", "mf"):
        _add_biotac_finger(palm, finger)
    setpoints: dict[str, float] = {}
    _add_plain_finger(spec, palm, "rf", KNUCKLE_POS_M["rf"], (0, 1, 0), setpoints)
    lf_meta = palm.add_body(name="lf_metacarpal", pos=list(LF_J5_POS_M))
    _add_hinge(lf_meta, "LFJ5", LF_J5_AXIS, "LFJ5", FINGER_DAMPING_NMS)
    lf_meta.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.004, 0, 0], mass=0.01, contype=0, conaffinity=0)
    _add_plain_finger(spec, lf_meta, "lf", (0.0, 0.0, LF_METACARPAL_M), (0, 1, 0), setpoints)
    _add_hold_servo(spec, setpoints, "LFJ5", CURLED_POSE_RAD["LFJ5"], "finger", EFFORT_LIMIT_NM["J4"])
    _add_thumb(palm)

    for joint in ("WRJ2", "WRJ1"):
        _add_hold_servo(spec, setpoints, joint, 0.0, "wrist", EFFORT_LIMIT_NM[joint])
    for finger in BIOTAC_FINGERS:
        for joint in ACTUATED_JOINTS[finger]:
            _add_finger_actuator(spec, joint, EFFORT_LIMIT_NM[_joint_limit_key(joint)])

    for body in spec.bodies:
        if body.name and body.name != "forearm" and body.name != "world":
            body.gravcomp = 1.0
    return HandNames(hold_setpoint_rad=setpoints)
