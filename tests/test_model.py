"""The hand model: the real hand's kinematics, limits and the BioTac mounting."""

import mujoco
import numpy as np
import pytest

from handover_gym import hand
from handover_gym.world import PAD_NORMAL_E, PAD_POINT_E, World

DEG = np.pi / 180


def _range_deg(model, joint):
    return tuple(np.round(model.joint(joint).range / DEG, 3))


def test_joint_ranges_are_the_real_hands(cube_world):
    m = cube_world.model
    assert _range_deg(m, "FFJ3") == (-15.0, 90.0)
    assert _range_deg(m, "MFJ2") == (0.0, 90.0)
    assert _range_deg(m, "FFJ4") == (-20.0, 20.0)
    assert _range_deg(m, "THJ5") == (-60.0, 60.0)
    assert _range_deg(m, "THJ4") == (0.0, 70.0)
    assert _range_deg(m, "THJ2") == (-40.0, 40.0)
    assert _range_deg(m, "WRJ1") == (-40.0, 28.0)


def test_biotac_fingers_have_three_actuated_joints_after_the_palm_thumb_four(cube_world):
    m = cube_world.model
    names = {m.joint(i).name for i in range(m.njnt)}
    for finger in ("FF", "MF"):
        assert f"{finger}J1" not in names  # J1 is fixed under the BioTac
        assert len(hand.ACTUATED_JOINTS[finger.lower()]) == 3
    assert "THJ1" not in names
    assert len(hand.ACTUATED_JOINTS["th"]) == 4
    # ring and little finger keep coupled J1/J2, driven by one actuator on the tendon J1 + J2
    for finger in ("RF", "LF"):
        assert {f"{finger}J1", f"{finger}J2"} <= names
        act = m.actuator(f"hold_{finger}J0")
        assert act.trntype == mujoco.mjtTrn.mjTRN_TENDON


def test_effort_limits_are_the_urdf_limits(cube_world):
    limits = {cube_world.model.actuator(i).name: cube_world.model.actuator_forcerange[i, 1]
              for i in cube_world.finger_actuator_id}
    assert limits["finger_THJ5"] == 5.0
    assert limits["finger_THJ4"] == 3.0
    assert limits["finger_THJ2"] == 2.0
    assert limits["finger_FFJ3"] == 2.0
    assert limits["finger_MFJ2"] == 2.0


def test_biotac_frame_x_towards_tip_pad_towards_the_palm_side(cube_world):
    m, d = cube_world.model, cube_world.data
    mujoco.mj_resetData(m, d)
    mujoco.mj_forward(m, d)
    palm_rot = cube_world.palm_rot_W
    for f in cube_world.fingers:
        rot_E = d.site_xmat[f.biotac_site_id].reshape(3, 3)
        x_E, z_E = rot_E[:, 0], rot_E[:, 2]
        if f.name != "th":
            # straight finger: x_E runs up the finger (20 degrees of dummy J1 flexion)
            assert x_E @ palm_rot[:, 2] == pytest.approx(np.cos(20 * DEG), abs=1e-6)
        # the pad (-z_E) faces the palm's front (-y_B) at the zero pose, thumb included
        assert (-z_E) @ (-palm_rot[:, 1]) > 0.3
        skin = m.geom(f.skin_geom_id)
        assert skin.size[0] == hand.BIOTAC_SKIN_RADIUS_M


def test_fingertip_is_about_49_mm_beyond_j2(cube_world):
    m, d = cube_world.model, cube_world.data
    mujoco.mj_resetData(m, d)
    mujoco.mj_forward(m, d)
    j2_W = d.xanchor[m.joint("FFJ2").id]
    site = m.site("ff_biotac").id
    tip_E = np.array([hand.BIOTAC_SKIN_SEGMENT_X_M[1] + hand.BIOTAC_SKIN_RADIUS_M, 0, 0])
    tip_W = d.site_xpos[site] + d.site_xmat[site].reshape(3, 3) @ tip_E
    assert np.linalg.norm(tip_W - j2_W) == pytest.approx(0.049, abs=0.0015)


def test_electrodes_lie_inside_the_skin_and_pad_point_on_it():
    from handover_gym.biotac import ELECTRODE_POS_E

    radial = np.linalg.norm(ELECTRODE_POS_E[:, 1:], axis=1)
    assert (radial < hand.BIOTAC_SKIN_RADIUS_M).all()
    assert ELECTRODE_POS_E[:, 0].min() > hand.BIOTAC_SKIN_SEGMENT_X_M[0] - hand.BIOTAC_SKIN_RADIUS_M
    tip_centre = np.array([hand.BIOTAC_SKIN_SEGMENT_X_M[1], 0, 0])
    assert np.linalg.norm(PAD_POINT_E - tip_centre) == pytest.approx(hand.BIOTAC_SKIN_RADIUS_M)
    assert np.linalg.norm(PAD_NORMAL_E) == pytest.approx(1.0)


def test_physics_options_are_the_chosen_ones(cube_world):
    opt = cube_world.model.opt
    assert opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert opt.impratio == 10.0
    assert opt.timestep == 0.001
    assert cube_world.model.geom("object").priority == 1
    assert cube_world.model.geom("ff_skin").condim == 4


def test_world_builds_every_shape():
    from handover_gym.objects import SHAPES, ObjectSpec

    for shape in SHAPES:
        world = World(ObjectSpec(shape=shape))
        assert world.model.body("object").mass[0] == pytest.approx(0.08)
