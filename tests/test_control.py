"""The controllers: Γ = Jᵀ F̄ + K Jᵀ(F̄ − F) + K_q(q̄ − q), and the position comparator."""

import numpy as np
import pytest

from handover_gym.control import EffortController, PositionController
from handover_gym.sensing import ContactEstimate, OracleForceSource
from handover_gym.grasp import close_grasp
from handover_gym.session import GraspSession


def test_effort_law_matches_the_formula(cube_world, rng):
    result = close_grasp(cube_world, rng)
    estimate = OracleForceSource().measure(cube_world)
    controller = EffortController(gain=0.3, posture_stiffness=0.6)
    controller.attach(cube_world)
    controller.capture_reference(cube_world, estimate, result.holding_torque_nm)
    # F̄ = J^†ᵀ Γ̄ (paper Sec. II-A) reproduces the settled grasp's torques through Jᵀ
    np.testing.assert_allclose(cube_world.joint_torques_for_forces(controller.f_hold_B, estimate.points_W)[4:],
                               result.holding_torque_nm[4:], atol=1e-9)  # first and middle finger: J square
    perturbed = ContactEstimate(estimate.forces_B + np.array([[0.2, -0.1, 0.05], [0, 0, 0], [0, 0.1, 0]]),
                                estimate.points_W)
    controller.update(cube_world, perturbed)
    expected = cube_world.joint_torques_for_forces(
        controller.f_hold_B + 0.3 * (estimate.forces_B - perturbed.forces_B), estimate.points_W)
    ctrl = cube_world.data.ctrl[cube_world.finger_actuator_id]
    np.testing.assert_allclose(ctrl, expected, atol=1e-12)  # q = q̄ here: no posture term


@pytest.mark.parametrize("force_source", ["biotac", "oracle"])
def test_feedforward_holds_the_grasp_where_the_literal_law_lets_it_sag(force_source):
    session = GraspSession(force_source=force_source)
    results = {}
    for feedforward in (True, False):
        session.effort.feedforward = feedforward
        session.reset(np.random.default_rng(0), [])
        settled = np.linalg.norm(session.world.contact_forces_B(), axis=1)
        session.run(1.0)
        results[feedforward] = np.linalg.norm(session.world.contact_forces_B(), axis=1) / settled
    assert np.all(np.abs(results[True] - 1.0) < 0.15)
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
