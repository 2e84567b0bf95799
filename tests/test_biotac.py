"""Tests of the BioTac signal model and the paper's force estimator (Sec. II-B, Eq. 1-2)."""

import numpy as np
import pytest

from handover_gym import biotac
from handover_gym.biotac import (
    ELECTRODE_NORMAL_E,
    ELECTRODE_POS_E,
    ELECTRODE_RADIUS_M,
    BioTacArray,
    BioTacParams,
    contact_area_m2,
    contact_weights,
    estimate_force_E,
)

PAD_POINT_E = (-0.005, 0.0, -0.0075)  # centre of the fingerpad, on the skin capsule
NOISELESS = BioTacParams(noise_scale=0.0, drift_scale=0.0)


def electrode_index(number):
    """Row of the electrode numbered 1..19 in the data sheet."""
    return number - 1


def angle_deg(a, b):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    cosine = a @ b / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))


def single_contact(n_sensors, point_E, force_E, n_contacts=4):
    """Contact arrays with one valid contact per sensor (same point and force on every sensor)."""
    pos_E = np.zeros((n_sensors, n_contacts, 3))
    force = np.zeros((n_sensors, n_contacts, 3))
    valid = np.zeros((n_sensors, n_contacts), dtype=bool)
    pos_E[:, 0] = point_E
    force[:, 0] = force_E
    valid[:, 0] = True
    return pos_E, force, valid


def tared_array(params=BioTacParams(), seed=0, n_sensors=1):
    sensors = BioTacArray(n_sensors, params, np.random.default_rng(seed))
    sensors.tare()
    return sensors


def estimates_E(sensors, point_E, force_E, n_samples=20):
    """(n_samples, n, 3) estimated forces for a constant contact."""
    contact = single_contact(sensors.n_sensors, point_E, force_E)
    return np.array(
        [estimate_force_E(*sensors.tared(sensors.sample(*contact)), sensors.params) for _ in range(n_samples)]
    )


# --- electrode geometry -------------------------------------------------------------------------


def test_electrode_tables_have_19_unit_normals():
    assert ELECTRODE_POS_E.shape == (19, 3)
    assert ELECTRODE_NORMAL_E.shape == (19, 3)
    np.testing.assert_allclose(np.linalg.norm(ELECTRODE_NORMAL_E, axis=1), 1.0, atol=1e-12)
    # electrode 17 is on the pad centre line and faces -z (data sheet row)
    np.testing.assert_allclose(ELECTRODE_POS_E[electrode_index(17)], [-0.0028, 0.0, -0.007])
    np.testing.assert_allclose(ELECTRODE_NORMAL_E[electrode_index(17)], [0.0, 0.0, -1.0])


def test_radius_is_half_nearest_neighbour_distance():
    assert ELECTRODE_RADIUS_M.shape == (19,)
    assert np.all(ELECTRODE_RADIUS_M > 0)
    for i in range(19):
        others = [np.linalg.norm(ELECTRODE_POS_E[i] - ELECTRODE_POS_E[j]) for j in range(19) if j != i]
        assert ELECTRODE_RADIUS_M[i] == pytest.approx(0.5 * min(others), rel=1e-12)
    # by hand: electrode 17's nearest neighbour is electrode 10, electrode 18's is electrode 19
    assert ELECTRODE_RADIUS_M[electrode_index(17)] == pytest.approx(0.5 * np.hypot(0.004811, 0.000295))
    assert ELECTRODE_RADIUS_M[electrode_index(18)] == pytest.approx(0.5 * 0.0038)


# --- Eq. 1: lambda and contact area ----------------------------------------------------------------


def test_contact_weights_three_pieces():
    lam = contact_weights(np.array([50.0, 0.0, -100.0, -200.0, -400.0, -1000.0]), e_m=-400.0)
    np.testing.assert_allclose(lam, [0.0, 0.0, 0.25, 0.5, 1.0, 1.0])


def test_contact_weights_follow_e_m():
    assert contact_weights(np.array([-100.0]), e_m=-200.0)[0] == pytest.approx(0.5)


def test_contact_area_hand_computation():
    lam = np.zeros(19)
    lam[electrode_index(17)] = 1.0
    lam[electrode_index(18)] = 0.5
    r17 = 0.5 * np.hypot(0.004811, 0.000295)
    r18 = 0.5 * 0.0038
    assert contact_area_m2(lam) == pytest.approx(np.pi * (r17**2 + 0.5 * r18**2), rel=1e-9)
    assert contact_area_m2(np.zeros(19)) == 0.0
    assert contact_area_m2(np.ones((2, 19))) == pytest.approx([np.sum(np.pi * ELECTRODE_RADIUS_M**2)] * 2)


# --- Eq. 2: direction and magnitude from synthetic patterns -------------------------------------


def pattern(numbers, delta_counts=-500.0):
    electrode_delta_counts = np.zeros((1, 19))
    electrode_delta_counts[0, [electrode_index(k) for k in numbers]] = delta_counts
    return electrode_delta_counts


def test_pad_pattern_points_into_the_sensor_along_plus_z():
    # electrodes 17-19 face -z; 2 and 12 are a symmetric pair whose y parts cancel
    force_E = estimate_force_E(np.array([100.0]), pattern([17, 18, 19, 2, 12]), BioTacParams())[0]
    assert angle_deg(force_E, [0.0, 0.0, 1.0]) < 1.0


def test_side_patterns_point_across_the_finger():
    negative_y_side = estimate_force_E(np.array([100.0]), pattern([1, 2, 3, 4, 5, 6]), BioTacParams())[0]
    positive_y_side = estimate_force_E(np.array([100.0]), pattern([11, 12, 13, 14, 15, 16]), BioTacParams())[0]
    assert negative_y_side[1] > 0.5 * np.linalg.norm(negative_y_side)  # pushed from the y<0 side towards +y
    assert positive_y_side[1] < -0.5 * np.linalg.norm(positive_y_side)
    assert negative_y_side[2] > 0 and positive_y_side[2] > 0


def test_tip_pattern_points_back_along_minus_x():
    force_E = estimate_force_E(np.array([100.0]), pattern([7, 8, 9, 10]), BioTacParams())[0]
    assert force_E[0] < 0
    assert angle_deg(force_E, -ELECTRODE_NORMAL_E[electrode_index(7)]) < 1.0


def test_magnitude_is_pressure_times_area():
    params = BioTacParams(pdc_pa_per_count=500.0)
    electrode_delta_counts = pattern([17, 18], delta_counts=-200.0)  # lambda = 0.5 on both
    expected_area_m2 = 0.5 * np.pi * (ELECTRODE_RADIUS_M[16] ** 2 + ELECTRODE_RADIUS_M[17] ** 2)
    force_E = estimate_force_E(np.array([80.0]), electrode_delta_counts, params)[0]
    assert np.linalg.norm(force_E) == pytest.approx(80.0 * 500.0 * expected_area_m2, rel=1e-12)


def test_no_contact_or_no_pressure_gives_zero_not_nan():
    params = BioTacParams()
    no_lambda = estimate_force_E(np.array([100.0]), np.zeros((1, 19)), params)
    no_pressure = estimate_force_E(np.array([0.0]), pattern([17]), params)
    negative_pressure = estimate_force_E(np.array([-30.0]), pattern([17]), params)
    electrodes_above_rest = estimate_force_E(np.array([100.0]), np.full((1, 19), 50.0), params)
    for force_E in (no_lambda, no_pressure, negative_pressure, electrodes_above_rest):
        assert force_E.shape == (1, 3)
        assert np.all(force_E == 0.0)


def test_estimate_broadcasts_over_leading_axes():
    electrode_delta_counts = np.repeat(pattern([17, 18])[None], 5, axis=0).repeat(3, axis=1)  # (5, 3, 19)
    force_E = estimate_force_E(np.full((5, 3), 60.0), electrode_delta_counts, BioTacParams())
    assert force_E.shape == (5, 3, 3)
    np.testing.assert_allclose(force_E, np.broadcast_to(force_E[0, 0], force_E.shape))
    assert force_E[0, 0, 2] > 0


# --- parameters ------------------------------------------------------------------------------------


def test_calibrated_reference_press_is_estimated_exactly():
    params = NOISELESS
    sensors = tared_array(params)
    force_E = estimates_E(sensors, params.calibration_point_E, (0.0, 0.0, params.calibration_force_N), 1)[0, 0]
    # exact up to the 1-count quantisation of PDC (~80 counts) and electrodes
    assert np.linalg.norm(force_E) == pytest.approx(params.calibration_force_N, rel=0.03)


def test_pa_per_count_follows_the_pdc_sensitivity():
    default = BioTacParams()
    assert 0 < default.pdc_pa_per_count
    assert BioTacParams(pdc_counts_per_N=80.0).pdc_pa_per_count == pytest.approx(0.5 * default.pdc_pa_per_count)
    assert BioTacParams(pdc_pa_per_count=123.0).pdc_pa_per_count == 123.0


def test_firm_press_drops_an_electrode_past_e_m():
    params = BioTacParams()
    assert params.electrode_drop_max_counts > -params.e_m_counts
    sensors = tared_array(NOISELESS)
    _, electrode_delta_counts = sensors.tared(sensors.sample(*single_contact(1, PAD_POINT_E, (0.0, 0.0, 2.0))))
    assert electrode_delta_counts.min() < params.e_m_counts


@pytest.mark.parametrize(
    "bad", [dict(noise_scale=-1.0), dict(drift_scale=-0.1), dict(e_m_counts=400.0), dict(sample_rate_hz=0.0)]
)
def test_invalid_params_are_rejected(bad):
    with pytest.raises(ValueError):
        BioTacParams(**bad)


# --- end to end: sample -> tare -> estimate --------------------------------------------------------


def test_normal_press_end_to_end():
    true_force_E = np.array([0.0, 0.0, 2.0])
    for force_E in estimates_E(tared_array(seed=3), PAD_POINT_E, true_force_E)[:, 0]:
        assert angle_deg(force_E, true_force_E) < 15.0
        assert 2.0 / 1.5 < np.linalg.norm(force_E) < 2.0 * 1.5


@pytest.mark.parametrize("shear_direction_E", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0)])
def test_direction_error_grows_with_tangential_share(shear_direction_E):
    mean_errors_deg = []
    for tangential_share in (0.0, 0.3, 0.6, 0.9):
        true_force_E = 2.0 * np.array([0.0, 0.0, 1.0]) + 2.0 * tangential_share * np.array(shear_direction_E)
        forces_E = estimates_E(tared_array(seed=4), PAD_POINT_E, true_force_E)[:, 0]
        mean_errors_deg.append(np.mean([angle_deg(f, true_force_E) for f in forces_E]))
    assert np.all(np.diff(mean_errors_deg) > 0), mean_errors_deg
    assert mean_errors_deg[0] < 5.0
    # the estimator assumes a normal force: most of the 42 deg tangential tilt is missed
    assert mean_errors_deg[-1] > 30.0


def test_shear_drags_the_deformation_patch_towards_the_tip():
    sensors = tared_array(NOISELESS)
    tip_electrodes = [electrode_index(k) for k in (7, 8, 9, 10)]
    _, pressed = sensors.tared(sensors.sample(*single_contact(1, PAD_POINT_E, (0.0, 0.0, 2.0))))
    _, sheared = sensors.tared(sensors.sample(*single_contact(1, PAD_POINT_E, (1.0, 0.0, 2.0))))
    assert np.all(sheared[0, tip_electrodes] < pressed[0, tip_electrodes])


def test_pressing_raises_pdc_and_lowers_electrodes_after_tare():
    sensors = tared_array(seed=7)
    pdc_delta_counts, electrode_delta_counts = sensors.tared(
        sensors.sample(*single_contact(1, PAD_POINT_E, (0.0, 0.0, 1.0)))
    )
    assert pdc_delta_counts[0] == pytest.approx(BioTacParams().pdc_counts_per_N * 1.0, abs=10.0)
    assert electrode_delta_counts[0, electrode_index(17)] < -200.0


def test_only_the_pressed_sensor_responds():
    sensors = tared_array(NOISELESS, n_sensors=3)
    pos_E, force_E, valid = single_contact(3, PAD_POINT_E, (0.0, 0.0, 2.0))
    valid[1:] = False
    estimated_E = estimate_force_E(*sensors.tared(sensors.sample(pos_E, force_E, valid)), NOISELESS)
    assert np.linalg.norm(estimated_E[0]) > 1.0
    assert np.all(estimated_E[1:] == 0.0)


def test_force_pulling_away_from_the_skin_does_not_press():
    sensors = tared_array(NOISELESS)
    pdc_delta_counts, electrode_delta_counts = sensors.tared(
        sensors.sample(*single_contact(1, PAD_POINT_E, (0.0, 0.0, -2.0)))
    )
    assert pdc_delta_counts[0] == 0.0
    assert np.all(electrode_delta_counts == 0.0)


def test_skin_surface_of_the_capsule():
    sensors = BioTacArray(1, NOISELESS, np.random.default_rng(0))
    points_E = np.array([PAD_POINT_E, (-0.006, 0.009, 0.0), (0.007, 0.0, 0.0), (-0.021, 0.0, -0.0075)])
    expected_normal_E = np.array([(0, 0, -1), (0, 1, 0), (1, 0, 0), (-1, 0, -1) / np.sqrt(2)])
    expected_point_E = np.array(
        [
            PAD_POINT_E,
            (-0.006, 0.0075, 0.0),
            (0.008, 0.0, 0.0),
            (-0.0135 - 0.0075 / np.sqrt(2), 0.0, -0.0075 / np.sqrt(2)),
        ]
    )
    surface_point_E, normal_E = sensors.skin_surface_E(points_E)
    np.testing.assert_allclose(normal_E, expected_normal_E, atol=1e-12)
    np.testing.assert_allclose(surface_point_E, expected_point_E, atol=1e-12)


def test_contacts_are_projected_onto_the_skin():
    sensors = tared_array(NOISELESS)
    on_skin = sensors.tared(sensors.sample(*single_contact(1, PAD_POINT_E, (0.0, 0.0, 2.0))))
    penetrating = sensors.tared(sensors.sample(*single_contact(1, (-0.005, 0.0, -0.0068), (0.0, 0.0, 2.0))))
    np.testing.assert_array_equal(on_skin[1], penetrating[1])


# --- randomness, drift, tare -----------------------------------------------------------------------


def readings_over(sensors, n_samples, contact):
    return [sensors.sample(*contact) for _ in range(n_samples)]


def test_same_seed_gives_identical_readings_and_other_seed_differs():
    contact = single_contact(3, PAD_POINT_E, (0.3, 0.0, 1.5))
    first, second, other = (BioTacArray(3) for _ in range(3))
    first.reset(np.random.Generator(np.random.PCG64(5)))
    second.reset(np.random.Generator(np.random.PCG64(5)))
    other.reset(np.random.Generator(np.random.PCG64(6)))
    a, b, c = (readings_over(s, 50, contact) for s in (first, second, other))
    for reading_a, reading_b in zip(a, b):
        assert np.array_equal(reading_a.pdc_counts, reading_b.pdc_counts)
        assert np.array_equal(reading_a.electrode_counts, reading_b.electrode_counts)
    assert any(not np.array_equal(ra.electrode_counts, rc.electrode_counts) for ra, rc in zip(a, c))


def test_reset_redraws_rest_levels_within_published_ranges():
    params = BioTacParams(noise_scale=0.0, drift_scale=0.0)
    sensors = BioTacArray(3, params, np.random.default_rng(1))
    no_contact = single_contact(3, PAD_POINT_E, (0.0, 0.0, 0.0))
    first = sensors.sample(*no_contact)
    sensors.reset(np.random.default_rng(2))
    second = sensors.sample(*no_contact)
    assert not np.array_equal(first.electrode_counts, second.electrode_counts)
    for reading in (first, second):
        assert np.all((reading.pdc_counts >= 2530) & (reading.pdc_counts <= 2540))
        assert np.all((reading.electrode_counts >= 2270) & (reading.electrode_counts <= 3280))


def test_tare_is_required_and_cleared_by_reset():
    sensors = BioTacArray(1, BioTacParams(), np.random.default_rng(0))
    reading = sensors.sample(*single_contact(1, PAD_POINT_E, (0.0, 0.0, 0.0)))
    with pytest.raises(RuntimeError):
        sensors.tared(reading)
    sensors.tare()
    sensors.tared(reading)
    sensors.reset(np.random.default_rng(1))
    with pytest.raises(RuntimeError):
        sensors.tared(reading)


def test_tared_rest_is_near_zero():
    sensors = tared_array(seed=11, n_sensors=3)
    no_contact = single_contact(3, PAD_POINT_E, (0.0, 0.0, 0.0))
    deltas = [sensors.tared(reading) for reading in readings_over(sensors, 100, no_contact)]
    pdc_delta_counts = np.array([d[0] for d in deltas])
    electrode_delta_counts = np.array([d[1] for d in deltas])
    assert np.abs(pdc_delta_counts.mean()) < 2.0
    assert np.abs(electrode_delta_counts.mean(axis=0)).max() < 3.0
    assert np.abs(pdc_delta_counts).max() < 10.0  # the practical contact threshold holds at rest
    assert 1.0 < electrode_delta_counts.std() < 6.0  # noise of a few counts


def test_drift_moves_the_rest_levels_only_with_drift_enabled():
    no_contact = single_contact(3, PAD_POINT_E, (0.0, 0.0, 0.0))
    changes = {}
    for drift_scale in (0.0, 1.0):
        sensors = BioTacArray(3, BioTacParams(noise_scale=0.0, drift_scale=drift_scale), np.random.default_rng(8))
        readings = readings_over(sensors, 6000, no_contact)  # one minute at 100 Hz
        changes[drift_scale] = np.abs(readings[-1].electrode_counts - readings[0].electrode_counts)
        assert sensors.time_s == pytest.approx(60.0)
    assert changes[0.0].max() == 0.0
    assert 0.0 < changes[1.0].max() < 50.0  # slow: a few counts per minute, not hundreds


def test_random_walk_drift_has_its_documented_size():
    params = BioTacParams(
        noise_scale=0.0, electrode_thermal_coeff_std_counts_per_C=0.0, pdc_thermal_coeff_counts_per_C=0.0
    )
    sensors = BioTacArray(20, params, np.random.default_rng(12))
    no_contact = single_contact(20, PAD_POINT_E, (0.0, 0.0, 0.0))
    readings = readings_over(sensors, 6000, no_contact)
    change_counts = readings[-1].electrode_counts - readings[0].electrode_counts
    expected_std_counts = params.drift_random_walk_std_counts_per_sqrt_s * np.sqrt(60.0)  # ~2.3 counts
    assert change_counts.std() == pytest.approx(expected_std_counts, rel=0.3)


def test_noise_scale_scales_the_noise():
    stds = []
    for noise_scale in (1.0, 3.0):
        sensors = BioTacArray(1, BioTacParams(noise_scale=noise_scale, drift_scale=0.0), np.random.default_rng(9))
        readings = readings_over(sensors, 300, single_contact(1, PAD_POINT_E, (0.0, 0.0, 0.0)))
        stds.append(np.std([r.electrode_counts for r in readings], axis=0).mean())
    assert stds[1] == pytest.approx(3.0 * stds[0], rel=0.15)


# --- quantisation, saturation and invalid contacts -------------------------------------------------


def test_readings_are_12_bit_integers():
    sensors = BioTacArray(3, BioTacParams(), np.random.default_rng(0))
    for reading in readings_over(sensors, 20, single_contact(3, PAD_POINT_E, (0.5, -0.2, 3.0))):
        for counts in (reading.pdc_counts, reading.electrode_counts):
            assert counts.dtype == np.float64
            assert np.array_equal(counts, np.round(counts))
            assert np.all((counts >= 0) & (counts <= 4095))
        assert reading.pdc_counts.shape == (3,) and reading.electrode_counts.shape == (3, 19)


def test_heavy_load_saturates_instead_of_overflowing():
    sensors = tared_array(seed=2)
    reading = sensors.sample(*single_contact(1, PAD_POINT_E, (0.0, 0.0, 500.0)))
    assert reading.pdc_counts[0] == 4095.0
    _, electrode_delta_counts = sensors.tared(reading)
    # the skin saturates: no electrode drops further than drop_max (plus noise)
    assert electrode_delta_counts.min() > -BioTacParams().electrode_drop_max_counts - 20.0
    assert np.all(np.isfinite(estimate_force_E(*sensors.tared(reading), sensors.params)))


def test_adc_clips_at_zero():
    sensors = BioTacArray(1, BioTacParams(electrode_drop_max_counts=6000.0), np.random.default_rng(0))
    reading = sensors.sample(*single_contact(1, PAD_POINT_E, (0.0, 0.0, 50.0)))
    assert reading.electrode_counts.min() == 0.0


def test_no_contacts_give_finite_readings_and_no_force():
    pos_E = np.full((3, 4, 3), np.nan)  # invalid slots may hold anything
    force_E = np.full((3, 4, 3), np.inf)
    valid = np.zeros((3, 4), dtype=bool)
    noiseless = tared_array(NOISELESS, n_sensors=3)
    noiseless_reading = noiseless.sample(pos_E, force_E, valid)
    np.testing.assert_array_equal(estimate_force_E(*noiseless.tared(noiseless_reading), NOISELESS), 0.0)
    noisy = tared_array(seed=1, n_sensors=3)
    for reading in readings_over(noisy, 50, (pos_E, force_E, valid)):
        assert np.all(np.isfinite(reading.electrode_counts)) and np.all(np.isfinite(reading.pdc_counts))
        estimated_E = estimate_force_E(*noisy.tared(reading), noisy.params)
        assert np.all(np.isfinite(estimated_E))
        assert np.linalg.norm(estimated_E, axis=1).max() < 0.05


def test_invalid_contact_slots_are_ignored():
    pos_E, force_E, valid = single_contact(1, PAD_POINT_E, (0.0, 0.0, 2.0))
    reference = BioTacArray(1, BioTacParams(), np.random.default_rng(4)).sample(pos_E, force_E, valid)
    pos_E[:, 1:] = (0.0, 0.0, -0.0075)  # would press the pad if it were valid
    force_E[:, 1:] = (0.0, 0.0, 5.0)
    with_garbage = BioTacArray(1, BioTacParams(), np.random.default_rng(4)).sample(pos_E, force_E, valid)
    assert np.array_equal(reference.electrode_counts, with_garbage.electrode_counts)
    assert np.array_equal(reference.pdc_counts, with_garbage.pdc_counts)


def test_two_contacts_add_their_loads():
    sensors = tared_array(NOISELESS)
    pos_E, force_E, valid = single_contact(1, PAD_POINT_E, (0.0, 0.0, 1.0))
    pdc_one, _ = sensors.tared(sensors.sample(pos_E, force_E, valid))
    pos_E[0, 1] = (-0.010, 0.0, -0.0075)
    force_E[0, 1] = (0.0, 0.0, 1.0)
    valid[0, 1] = True
    pdc_two, _ = sensors.tared(sensors.sample(pos_E, force_E, valid))
    assert pdc_two[0] == pytest.approx(2.0 * pdc_one[0], abs=1.0)


def test_sample_rejects_wrong_shapes():
    sensors = BioTacArray(3, BioTacParams(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="C, 3"):
        sensors.sample(*single_contact(2, PAD_POINT_E, (0.0, 0.0, 1.0)))


def test_electrode_tables_are_read_only():
    with pytest.raises(ValueError):
        biotac.ELECTRODE_POS_E[0, 0] = 1.0


# --- shear: the "skin_stretch" model (ShadowHandover-v2) against v1's "patch_shift" ----------------

SKIN_STRETCH = BioTacParams(noise_scale=0.0, drift_scale=0.0, shear_model="skin_stretch")
# where the pads touch the object in the sim's grasps (finger tip-side pad; thumb side), and the pad centre
SHEAR_POINTS_E = (PAD_POINT_E, (0.0025, 0.004, -0.006), (-0.008, -0.0069, -0.003))


def v1_frames():
    """40 frames (40, 3, 20) of three sensors under random contacts (some off the skin, some pulling
    away, some invalid), from fixed seeds, as integer counts."""
    sensors = BioTacArray(3, BioTacParams(), np.random.default_rng(2026))
    sensors.tare()
    rng = np.random.default_rng(7)
    frames = []
    for _ in range(40):
        pos_E = rng.uniform(-0.012, 0.006, size=(3, 4, 3))
        pos_E[..., 1:] *= 0.8
        force_E = rng.normal(0.0, 1.5, size=(3, 4, 3))
        valid = rng.random((3, 4)) < 0.7
        reading = sensors.sample(pos_E, force_E, valid)
        frames.append(np.column_stack([reading.pdc_counts, reading.electrode_counts]))
    return np.array(frames).astype(np.int16)


def test_v1_readings_are_unchanged_bit_for_bit():
    # digest of v1_frames() computed with the model as it was before the "skin_stretch" shear model
    # (commit f2c8bfc): the default ("patch_shift", ShadowHandover-v1) must keep reading exactly that
    import hashlib

    frames = v1_frames()
    assert int(frames.sum()) == 6537314
    assert hashlib.sha256(frames.tobytes()).hexdigest() == (
        "f15b8a6618cdb26cc41b12b2a04cae1967a7ce137d838004b92b8d8983b404ef")
    assert BioTacParams().pdc_pa_per_count == 467.5006739363599


def test_unknown_shear_model_is_rejected_naming_the_choices():
    with pytest.raises(ValueError, match=r"shear_model must be one of \('patch_shift', 'skin_stretch'\)"):
        BioTacParams(shear_model="stretch")
    with pytest.raises(ValueError, match="skin_stretch_length_m"):
        BioTacParams(shear_model="skin_stretch", skin_stretch_length_m=0.0)


def sheared_electrodes(params, point_E, shear_E, normal_N=2.0):
    """Tared electrode changes (19,) of a noiseless press of ``normal_N`` into the skin at ``point_E``
    plus ``shear_E`` (N, tangential), and of the press alone; the skin point and its inward normal."""
    sensors = tared_array(params)
    surface_E, outward_E = sensors.skin_surface_E(np.asarray(point_E, dtype=float))
    press_E = -normal_N * outward_E
    _, pressed = sensors.tared(sensors.sample(*single_contact(1, surface_E, press_E)))
    _, sheared = sensors.tared(sensors.sample(*single_contact(1, surface_E, press_E + np.asarray(shear_E))))
    return sheared[0], pressed[0], surface_E, -outward_E


def tangent_directions(inward_E):
    """Four unit tangents at a skin point: along the finger (+-) and around it (+-)."""
    around = np.cross(inward_E, (1.0, 0.0, 0.0))
    around /= np.linalg.norm(around)
    along = np.cross(around, inward_E)
    return along, -along, around, -around


def signed_shear_ratio(params, point_E, shear_dir_E, shear_N=0.5, normal_N=2.0):
    """Lin et al. 2013's signed sum s = sum_i de_i n_i of the electrode changes: its change along the
    shear per N of shear, over its change along the inward normal per N of extra normal load."""
    sheared, pressed, _, inward_E = sheared_electrodes(params, point_E, shear_N * np.asarray(shear_dir_E), normal_N)
    harder, _, _, _ = sheared_electrodes(params, point_E, np.zeros(3), normal_N + shear_N)
    tangential_per_N = (sheared - pressed) @ ELECTRODE_NORMAL_E @ shear_dir_E / shear_N
    normal_per_N = (harder - pressed) @ ELECTRODE_NORMAL_E @ inward_E / shear_N
    return tangential_per_N / normal_per_N


def test_skin_stretch_drops_trailing_and_raises_leading_side_electrodes():
    # a sideways (+y) shear on the pad: the skin is pulled tight over the -y side and slack on the +y side
    sheared, pressed, _, _ = sheared_electrodes(SKIN_STRETCH, PAD_POINT_E, (0.0, 1.0, 0.0))
    change = sheared - pressed
    trailing = [electrode_index(k) for k in (2, 3, 4, 5)]
    leading = [electrode_index(k) for k in (12, 13, 14, 15)]
    assert np.all(change[trailing] < -20.0), change[trailing]
    assert np.all(change[leading] > 5.0) and change[leading].sum() > 100.0, change[leading]
    # the v1 model has no such pattern: its patch shift lowers the leading side
    v1_sheared, v1_pressed, _, _ = sheared_electrodes(NOISELESS, PAD_POINT_E, (0.0, 1.0, 0.0))
    assert np.all((v1_sheared - v1_pressed)[leading] < 0.0)


@pytest.mark.parametrize("point_E", SHEAR_POINTS_E)
def test_electrodes_sense_shear_with_its_sign_and_less_than_normal_load(point_E):
    _, _, _, inward_E = sheared_electrodes(SKIN_STRETCH, point_E, np.zeros(3))
    ratios = [signed_shear_ratio(SKIN_STRETCH, point_E, d) for d in tangent_directions(inward_E)]
    # right sign in every direction [L13] (measured 0.09-0.83), never more than to normal load
    assert all(0.05 < r < 1.0 for r in ratios), ratios
    v1_ratios = [signed_shear_ratio(NOISELESS, point_E, d) for d in tangent_directions(inward_E)]
    assert all(r < 0.0 for r in v1_ratios), v1_ratios  # v1: against the shear (measured -0.01 to -1.12)


def eq12_tangential_gain(params, point_E, shear_dir_E, shear_N=0.5, normal_N=2.0):
    """The Eq. 1-2 estimate's change along the shear per N of shear (noiseless, on a press)."""
    sheared, pressed, _, _ = sheared_electrodes(params, point_E, shear_N * np.asarray(shear_dir_E), normal_N)
    sensors = tared_array(params)
    surface_E, outward_E = sensors.skin_surface_E(np.asarray(point_E, dtype=float))
    estimates = []
    for shear in (np.zeros(3), shear_N * np.asarray(shear_dir_E)):
        pdc, electrodes = sensors.tared(sensors.sample(*single_contact(1, surface_E, -normal_N * outward_E + shear)))
        estimates.append(estimate_force_E(pdc, electrodes, params)[0])
    return (estimates[1] - estimates[0]) @ shear_dir_E / shear_N


def test_eq12_estimate_sees_part_of_a_shear_in_its_direction():
    gains = [eq12_tangential_gain(SKIN_STRETCH, PAD_POINT_E, d) for d in tangent_directions(np.array([0, 0, 1.0]))]
    along_plus, along_minus, around_plus, around_minus = gains
    # measured: 0.07 / 0.23 along the finger, 0.38 across it. The estimate assumes a normal force
    # (paper Sec. II-B): it must see the shear's direction, but only part of it.
    assert all(0.03 < g < 0.6 for g in gains), gains
    assert around_plus == pytest.approx(around_minus, abs=0.02)  # the pad is symmetric across the finger
    assert around_plus > max(along_plus, along_minus)  # the side electrodes carry most of it
    v1_gains = [eq12_tangential_gain(NOISELESS, PAD_POINT_E, d) for d in tangent_directions(np.array([0, 0, 1.0]))]
    assert all(g < 0.0 for g in v1_gains), v1_gains  # measured -0.08 to -0.79


def test_skin_stretch_direction_error_is_still_an_analytic_estimators():
    # 1 N of shear on a 2 N press (a 27 deg tilt): the estimate tilts towards it but misses most
    # of it: worse than the learned state of the art, 3.5 deg median [S19]
    true_force_E = np.array([0.0, 1.0, 2.0])
    errors_deg = [angle_deg(f, true_force_E) for f in estimates_E(tared_array(SKIN_STRETCH), PAD_POINT_E,
                                                                  true_force_E, 1)[:, 0]]
    v1_errors_deg = [angle_deg(f, true_force_E) for f in estimates_E(tared_array(NOISELESS), PAD_POINT_E,
                                                                     true_force_E, 1)[:, 0]]
    assert 5.0 < errors_deg[0] < 20.0 < 26.0 < v1_errors_deg[0], (errors_deg, v1_errors_deg)


def test_slack_skin_raises_electrodes_by_at_most_the_saturation():
    # a hard shear on a light press: the leading electrodes rise, saturating like a press
    params = BioTacParams(noise_scale=0.0, drift_scale=0.0, shear_model="skin_stretch")
    sheared, _, _, _ = sheared_electrodes(params, PAD_POINT_E, (0.0, 20.0, 0.0), normal_N=0.5)
    rise = sheared.max()  # above the rest level
    assert 0.9 * params.electrode_drop_max_counts < rise <= params.electrode_drop_max_counts + 1.0
