"""The controllers: Γ = Jᵀ F̄ + K Jᵀ(F̄ − F) + K_q(q̄ − q), and the position comparator."""

import numpy as np
import pytest

from handover_gym.control import ContactEstimate, EffortController, OracleForceSource, PositionController
from handover_gym.grasp import close_grasp
from handover_gym.session import GraspSession


def test_effort_law_matches_the_formula(cube_world, rng):
    close_grasp(cube_world, rng)
    source = OracleForceSource()
    estimate = source.measure(cube_world)
    controller = EffortController(gain=0.3, posture_stiffness=0.6)
    controller.attach(cube_world)
    controller.capture_reference(cube_world, estimate)
    perturbed = ContactEstimate(estimate.forces_B + np.array([[0.2, -0.1, 0.05], [0, 0, 0], [0, 0.1, 0]]),
                                estimate.points_W)
    controller.update(cube_world, perturbed)
    expected = cube_world.joint_torques_for_forces(
        controller.f_ref_B + 0.3 * (controller.f_ref_B - perturbed.forces_B), estimate.points_W)
    ctrl = cube_world.data.ctrl[cube_world.finger_actuator_id]
    np.testing.assert_allclose(ctrl, expected, atol=1e-12)  # q = q̄ here: no posture term


def test_feedforward_holds_the_reference_where_the_literal_law_lets_it_sag(cube_session):
    results = {}
    for feedforward in (True, False):
        cube_session.effort.feedforward = feedforward
        cube_session.reset(np.random.default_rng(0), [])
        f_ref = np.linalg.norm(cube_session.effort.f_ref_B, axis=1)
        cube_session.run(1.0)
        results[feedforward] = np.linalg.norm(cube_session.world.contact_forces_B(), axis=1) / f_ref
    cube_session.effort.feedforward = True
    assert np.all(np.abs(results[True] - 1.0) < 0.1)
    assert np.all(results[False] < 0.6)


def test_jacobian_transpose_gives_the_settled_grasp_torques(cube_world, rng):
    result = close_grasp(cube_world, rng)
    estimate = OracleForceSource().measure(cube_world)
    torques = cube_world.joint_torques_for_forces(estimate.forces_B, estimate.points_W)
    # the servo holds the grasp statically: its torques are Jᵀ F at the contact points
    np.testing.assert_allclose(torques, result.holding_torque_nm, atol=0.02)


def test_position_controller_holds_set_points_in_the_physics(cube_world, rng):
    close_grasp(cube_world, rng)
    servo = PositionController()
    servo.attach(cube_world)
    q0 = cube_world.finger_qpos().copy()
    servo.capture_reference(cube_world, np.zeros_like(q0))
    np.testing.assert_allclose(cube_world.data.ctrl[cube_world.finger_actuator_id], q0)
    gains = cube_world.model.actuator_gainprm[cube_world.finger_actuator_id, 0]
    assert (gains == servo.kp).all()


def test_bad_controller_choice_is_rejected():
    with pytest.raises(ValueError, match="controller must be one of"):
        GraspSession(controller="torque")
    with pytest.raises(ValueError, match="gain"):
        EffortController(gain=-1.0)
