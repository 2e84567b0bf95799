"""SynTouch BioTac model: simulated PDC and electrode readings, and the paper's force estimator.

Frame E is the BioTac frame: x along the finger axis towards the tip, the fingerpad faces -z
(the frame of ``data/biotac_electrodes.csv``). Lengths are in metres, forces in newtons,
sensor values in raw 12-bit ADC counts.

Two halves:

* ``BioTacArray`` turns contacts (points and forces in each sensor's E frame) into raw
  readings: PDC (fluid pressure) and 19 electrode impedances, with noise, thermal drift,
  random-walk drift and 12-bit quantisation.
* ``contact_weights``, ``contact_area_m2`` and ``estimate_force_E`` are the analytic estimator
  of the paper (reliable object handover, Sec. II-B, Eq. 1-2), applied to tared readings.

Force convention everywhere: the force exerted BY THE OBJECT ON THE SKIN, so a pressing
contact points into the sensor (against the outward skin normal).
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

N_ELECTRODES = 19
ADC_MAX_COUNTS = 4095.0  # 12-bit ADC: counts 0..4095


def _load_electrode_table() -> np.ndarray:
    """Rows of (electrode, x, y, z, nx, ny, nz) from the package's electrode CSV."""
    csv_text = (importlib.resources.files("handover_gym") / "data" / "biotac_electrodes.csv").read_text()
    table_lines = [line for line in csv_text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    header, data_lines = table_lines[0], table_lines[1:]
    if [name.strip() for name in header.split(",")] != ["electrode", "x", "y", "z", "nx", "ny", "nz"]:
        raise ValueError(f"unexpected biotac_electrodes.csv header: {header!r}")
    table = np.loadtxt(data_lines, delimiter=",", ndmin=2)
    if table.shape != (N_ELECTRODES, 7):
        raise ValueError(f"biotac_electrodes.csv must hold {N_ELECTRODES} rows of 7 columns, got {table.shape}")
    return table


def _half_nearest_neighbour_distance_m(points_m: np.ndarray) -> np.ndarray:
    """r_i = half the distance from point i to its nearest other point (paper Eq. 1)."""
    distances_m = np.linalg.norm(points_m[:, None, :] - points_m[None, :, :], axis=-1)
    np.fill_diagonal(distances_m, np.inf)
    return 0.5 * distances_m.min(axis=1)


_ELECTRODE_TABLE = _load_electrode_table()
ELECTRODE_POS_E = _ELECTRODE_TABLE[:, 1:4].copy()  # (19, 3) m, on the core surface
ELECTRODE_NORMAL_E = _ELECTRODE_TABLE[:, 4:7] / np.linalg.norm(_ELECTRODE_TABLE[:, 4:7], axis=1, keepdims=True)
ELECTRODE_RADIUS_M = _half_nearest_neighbour_distance_m(ELECTRODE_POS_E)  # (19,) m
ELECTRODE_DISC_AREA_M2 = np.pi * ELECTRODE_RADIUS_M**2  # (19,) m^2, pi r_i^2 of Eq. 1
_ELECTRODE_SQUARED_NORM_M2 = (ELECTRODE_POS_E**2).sum(axis=1)  # (19,) m^2
_MINUS_TWICE_ELECTRODE_POS_T_E = np.ascontiguousarray(-2.0 * ELECTRODE_POS_E.T)  # (3, 19) m
for _array in (
    ELECTRODE_POS_E,
    ELECTRODE_NORMAL_E,
    ELECTRODE_RADIUS_M,
    ELECTRODE_DISC_AREA_M2,
    _ELECTRODE_SQUARED_NORM_M2,
    _MINUS_TWICE_ELECTRODE_POS_T_E,
):
    _array.flags.writeable = False


def contact_weights(electrode_delta_counts: np.ndarray, e_m: float = -400.0) -> np.ndarray:
    """Scale factors lambda_i (..., 19) of paper Eq. 1 from electrode changes ē_i relative to rest.

    Piecewise linear: lambda = 0 for ē >= 0 (no contact), ē / e_m in between, 1 for ē <= e_m (e_m < 0).
    """
    return np.minimum(np.maximum(np.asarray(electrode_delta_counts, dtype=float) / e_m, 0.0), 1.0)


def contact_area_m2(lam: np.ndarray) -> np.ndarray:
    """Contact area a = sum_i lambda_i pi r_i^2 (paper Eq. 1), m^2; lam (..., 19) -> (...)."""
    return np.asarray(lam, dtype=float) @ ELECTRODE_DISC_AREA_M2


def estimate_force_E(
    pdc_delta_counts: np.ndarray, electrode_delta_counts: np.ndarray, params: BioTacParams
) -> np.ndarray:
    """Contact force (..., 3) in N, E frame, by paper Eq. 1-2, from tared readings.

    |f| = P a with P = pdc_delta * params.pdc_pa_per_count (Pa) and a from Eq. 1; the direction is the
    lambda-weighted mean electrode normal of Eq. 2. Returned is the force exerted BY THE OBJECT ON THE
    FINGERTIP, the convention of ``BioTacArray.sample``: it points into the sensor, i.e. along
    -sum_i lambda_i n_i / |sum_i lambda_i n_i| (n_i outward). Zero where sum lambda = 0 or P <= 0.

    Like the paper's, the estimate assumes a purely normal force, and its norm is exact only near the
    calibration press: P grows linearly with force while a grows too, so with the default parameters a
    noiseless pad-centre press of 1 N reads ~0.67 N, 2 N reads 2 N and 4 N reads ~5.8 N.
    """
    lam = contact_weights(electrode_delta_counts, params.e_m_counts)
    return estimate_force_from_weights_E(pdc_delta_counts, lam, params)


def estimate_force_from_weights_E(pdc_delta_counts: np.ndarray, lam: np.ndarray, params: BioTacParams) -> np.ndarray:
    """Eq. 1-2 from the tared PDC and the weights λ of ``contact_weights`` (for callers that need
    λ again, e.g. for the contact location): see ``estimate_force_E``."""
    force_norm_N = np.maximum(np.asarray(pdc_delta_counts, dtype=float), 0.0) * (
        params.pdc_pa_per_count * contact_area_m2(lam)
    )
    weighted_normal_E = lam @ ELECTRODE_NORMAL_E
    weighted_normal_length = np.sqrt((weighted_normal_E * weighted_normal_E).sum(axis=-1))
    # Every electrode normal has n_z <= -0.22, so the weighted normal vanishes only with all lambda = 0,
    # where the force norm is 0 too: the floor only avoids 0 / 0.
    scale = force_norm_N / np.maximum(weighted_normal_length, 1e-12)
    return -scale[..., None] * weighted_normal_E


@dataclass(frozen=True)
class BioTacParams:
    """Parameters of the BioTac signal model and of the paper's estimator.

    Sources: [ST] SynTouch "BioTac Sensor Details"; [S] readings published for the BioTac SP on the
    Shadow hand; [R] Ruppel et al. 2018 (learned electrode simulation); [P] the handover paper,
    Sec. II-B. Values marked "chosen" are not published; the reason is given beside them.
    """

    # --- timing ---
    sample_rate_hz: float = 100.0  # [ST] electrodes and PDC are sampled at 100 Hz

    # --- PDC (static fluid pressure) ---
    pdc_rest_min_counts: float = 2530.0  # [S] PDC rest readings seen: 2530-2540 counts
    pdc_rest_max_counts: float = 2540.0  # [S]; each reset draws a sensor's rest level uniformly in this range
    # chosen: 40 counts/N. 100 kPa full scale on 12 bits is 24.4 Pa/count, so 40 counts/N is ~1 kPa of
    # fluid pressure per newton (an effective hydraulic area ~10 cm^2, the order of the wetted skin
    # area); it puts the practical contact threshold (tared PDC > 10 counts [S]) at 0.25 N and ADC
    # saturation (4095 - 2535 counts of headroom) at ~39 N, above the sensor's working range.
    pdc_counts_per_N: float = 40.0
    # chosen: 2 counts. Not published; the practical 10-count contact threshold [S] sits ~5 sigma above it.
    pdc_noise_std_counts: float = 2.0

    # --- electrodes (impedance) ---
    electrode_rest_min_counts: float = 2270.0  # [S] electrode rest readings mostly 2270-3280 counts; each
    electrode_rest_max_counts: float = 3280.0  # reset draws every electrode's rest uniformly in this range
    # chosen: 3 counts. Real noise is "a few counts" (3.2 mV resolution [ST] is ~1 count); the 11-19 count
    # figure [R] is a learned simulator's error against real data, not sensor noise.
    electrode_noise_std_counts: float = 3.0
    # chosen: 700 counts. Saturating drop of an electrode under firm skin contact: must pass the paper's
    # e_m = -400 [P] so lambda reaches 1 (a 2 N press drops the nearest electrode by ~545 counts), and keeps
    # every electrode above 0 counts (lowest rest 2270) so electrodes saturate in the skin, not the ADC.
    electrode_drop_max_counts: float = 700.0
    # chosen: 1.0 N. Force scale of the saturation drop = drop_max * (1 - exp(-load / f0)): ~370 counts at
    # 1 N, ~545 at 2 N, ~670 at 4 N on the electrode under the contact.
    electrode_drop_force_scale_N: float = 1.0
    # chosen: 3 mm. Gaussian decay length of the drop with distance from the (shifted) contact point; the
    # ~2 mm skin + fluid layer spreads a point load over a few mm, about one electrode spacing (3.5-5.7 mm).
    electrode_drop_decay_length_m: float = 0.003
    # chosen: 2 mm. Shear drags the skin and fluid, moving the deformation patch along the tangential force
    # by up to about the skin + fluid thickness (~2 mm).
    shear_shift_max_m: float = 0.002
    # chosen: 0.5 N. Tangential force at which the patch shift is half of shear_shift_max_m
    # (shift = max * |f_t| / (|f_t| + this)); well within friction-limited shear at grasp forces of 1-3 N.
    shear_shift_half_force_N: float = 0.5

    # --- drift ---
    # [S] the sensor self-heats from about 26 to 35 C after power-up; each reset draws the starting
    # temperature uniformly in this range (the sensor may have been on for a while) and it then relaxes
    # towards the steady temperature with a first-order lag.
    ambient_temp_C: float = 26.0
    steady_temp_C: float = 35.0
    warmup_time_constant_s: float = 600.0  # chosen: ~10 min warm-up, a typical self-heating lag
    # chosen: electrode thermal coefficients drawn per electrode at reset, N(0, 4) counts/C: the full
    # 9 C warm-up moves an electrode by ~36 counts (1 sigma), visible against noise, small against e_m;
    # from a cold start that is at most ~0.06 counts/s (4 counts/C * 9 C / 600 s).
    electrode_thermal_coeff_std_counts_per_C: float = 4.0
    # chosen: +2 counts/C. The fluid expands when warmed, so the PDC rises: ~18 counts over the warm-up.
    pdc_thermal_coeff_counts_per_C: float = 2.0
    # chosen: 0.3 counts/sqrt(s) on every channel: ~2.3 counts after a minute, below the noise but it
    # makes an old tare slowly go stale as on the real sensor.
    drift_random_walk_std_counts_per_sqrt_s: float = 0.3

    # --- multipliers ---
    noise_scale: float = 1.0  # multiplies both noise standard deviations (0 = noiseless)
    drift_scale: float = 1.0  # multiplies thermal coefficients and the random walk (0 = no drift)

    # --- estimator (paper Sec. II-B) ---
    e_m_counts: float = -400.0  # [P] electrode change at which lambda_i reaches 1
    # Calibration of the paper's |f| = P a. P a is not a physical force: the fluid pressure is not the
    # contact pressure and the electrode discs are not the contact patch, so the Pa-per-count factor is
    # a lab constant, not the ADC scale (24.4 Pa/count). As a lab would, it is chosen so that a reference
    # normal press (force below, at the point below, through the noiseless model) is estimated exactly.
    # None = calibrate from the other parameters in __post_init__; a number overrides it (e.g. to model
    # a miscalibrated sensor).
    pdc_pa_per_count: float | None = None
    calibration_force_N: float = 2.0  # chosen: a typical fingertip grasp force
    calibration_point_E: tuple[float, float, float] = (-0.005, 0.0, -0.0075)  # chosen: centre of the fingerpad

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, float) and not np.isfinite(value):
                raise ValueError(f"BioTacParams.{field.name} must be finite, got {value}")
        if self.noise_scale < 0 or self.drift_scale < 0:
            raise ValueError("noise_scale and drift_scale must be >= 0")
        if self.sample_rate_hz <= 0 or self.warmup_time_constant_s <= 0:
            raise ValueError("sample_rate_hz and warmup_time_constant_s must be > 0")
        if self.e_m_counts >= 0:
            raise ValueError("e_m_counts must be negative (pressing lowers the electrode counts)")
        if self.pdc_pa_per_count is None:
            object.__setattr__(self, "pdc_pa_per_count", _calibrated_pdc_pa_per_count(self))


def _electrode_drop_counts(params: BioTacParams, press_point_E: np.ndarray, normal_force_N: np.ndarray) -> np.ndarray:
    """Noiseless electrode drop (counts, >= 0) from pressing contacts.

    press_point_E (..., C, 3) deformation centres, normal_force_N (..., C) >= 0 -> (..., 19).
    Each electrode sees a local load, the sum over contacts of the normal force times a Gaussian of
    its distance to the deformation centre; the drop saturates in that load.
    """
    squared_distance_m2 = (  # (..., C, 19): |q|^2 - 2 q.e + |e|^2
        (press_point_E * press_point_E).sum(axis=-1)[..., None]
        + press_point_E @ _MINUS_TWICE_ELECTRODE_POS_T_E
        + _ELECTRODE_SQUARED_NORM_M2
    )
    spread = np.exp(squared_distance_m2 * (-0.5 / params.electrode_drop_decay_length_m**2))
    local_load_N = (normal_force_N[..., None, :] @ spread)[..., 0, :]  # (..., 19)
    return -params.electrode_drop_max_counts * np.expm1(local_load_N * (-1.0 / params.electrode_drop_force_scale_N))


def _calibrated_pdc_pa_per_count(params: BioTacParams) -> float:
    """Pa per PDC count such that the reference press is estimated with the right magnitude.

    For the noiseless reference press, P a = |f_ref| with P = pdc_delta * pa_per_count, so
    pa_per_count = |f_ref| / (pdc_delta * a_ref).
    """
    press_point_E = np.asarray(params.calibration_point_E, dtype=float).reshape(1, 3)
    force_N = np.array([params.calibration_force_N])
    electrode_delta_counts = -_electrode_drop_counts(params, press_point_E, force_N)
    reference_area_m2 = contact_area_m2(contact_weights(electrode_delta_counts, params.e_m_counts))
    reference_pdc_delta_counts = params.pdc_counts_per_N * params.calibration_force_N
    if reference_area_m2 <= 0 or reference_pdc_delta_counts <= 0:
        raise ValueError("the calibration press produces no contact area or no PDC change")
    return float(params.calibration_force_N / (reference_pdc_delta_counts * reference_area_m2))


class BioTacReading(NamedTuple):
    """Raw readings of n sensors: float arrays of integer ADC counts in [0, 4095]."""

    pdc_counts: np.ndarray  # (n,)
    electrode_counts: np.ndarray  # (n, 19)


class BioTacArray:
    """n simulated BioTacs (default 3: thumb, first finger, middle finger).

    Call ``reset(rng)`` to start an episode (it draws rest levels, starting temperature and thermal
    coefficients), ``tare()`` to record rest levels with no contact, then ``sample(...)`` once per sensor
    period and ``tared(reading)`` to get the changes the estimator needs. All randomness comes from the
    Generator given to ``reset`` (or to the constructor): the same seed gives bit-identical readings.

    The skin is modelled as a capsule around the E-frame x axis (radius ``skin_radius_m``, axis segment
    from ``skin_axis_x_min_m`` to ``skin_axis_x_max_m``); its outward normal at a contact splits the
    contact force into the normal load (which presses the skin) and the shear (which drags the patch).
    """

    def __init__(
        self,
        n_sensors: int = 3,
        params: BioTacParams = BioTacParams(),
        rng: np.random.Generator | None = None,
        skin_radius_m: float = 0.0075,
        skin_axis_x_min_m: float = -0.0135,
        skin_axis_x_max_m: float = 0.0005,
    ) -> None:
        if n_sensors < 1:
            raise ValueError("n_sensors must be >= 1")
        if skin_radius_m <= 0:
            raise ValueError("skin_radius_m must be > 0")
        if not skin_axis_x_min_m <= skin_axis_x_max_m:
            raise ValueError("skin_axis_x_min_m must not exceed skin_axis_x_max_m")
        self.n_sensors = int(n_sensors)
        self.params = params
        self.skin_radius_m = float(skin_radius_m)
        self.skin_axis_x_min_m = float(skin_axis_x_min_m)
        self.skin_axis_x_max_m = float(skin_axis_x_max_m)
        self._skin_axis_start_E = np.array([self.skin_axis_x_min_m, 0.0, 0.0])
        self._skin_axis_end_E = np.array([self.skin_axis_x_max_m, 0.0, 0.0])
        self._dt_s = 1.0 / params.sample_rate_hz
        # Channel 0 is the PDC, channels 1..19 the electrodes; (n, 20) arrays hold all of them.
        # _step_std_counts[0] scales the measurement noise, [1] the random-walk step, of every channel.
        self._step_std_counts = np.empty((2, 1, 1 + N_ELECTRODES))
        self._step_std_counts[0, 0, 0] = params.noise_scale * params.pdc_noise_std_counts
        self._step_std_counts[0, 0, 1:] = params.noise_scale * params.electrode_noise_std_counts
        self._step_std_counts[1] = (
            params.drift_scale * params.drift_random_walk_std_counts_per_sqrt_s * np.sqrt(self._dt_s)
        )
        self.reset(np.random.default_rng() if rng is None else rng)

    @property
    def time_s(self) -> float:
        """Sensor time since the last reset (s)."""
        return self._n_samples_since_reset * self._dt_s

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: draw every per-episode state from ``rng`` (kept for later noise) and clear the tare."""
        p = self.params
        n = self.n_sensors
        self._rng = rng
        self._n_samples_since_reset = 0
        base_counts = np.empty((n, 1 + N_ELECTRODES))
        base_counts[:, 0] = rng.uniform(p.pdc_rest_min_counts, p.pdc_rest_max_counts, size=n)
        base_counts[:, 1:] = rng.uniform(
            p.electrode_rest_min_counts, p.electrode_rest_max_counts, size=(n, N_ELECTRODES)
        )
        self._base_counts = base_counts
        thermal_coeff_counts_per_C = np.empty((n, 1 + N_ELECTRODES))
        thermal_coeff_counts_per_C[:, 0] = p.pdc_thermal_coeff_counts_per_C
        thermal_coeff_counts_per_C[:, 1:] = rng.normal(
            0.0, p.electrode_thermal_coeff_std_counts_per_C, size=(n, N_ELECTRODES)
        )
        start_temp_C = rng.uniform(p.ambient_temp_C, p.steady_temp_C, size=n)
        # First-order warm-up: T(t) - T(0) = (T_steady - T(0)) (1 - exp(-t / tau)), so the thermal drift
        # of every channel is its full remaining swing times one scalar of t.
        self._thermal_swing_counts = (
            p.drift_scale * thermal_coeff_counts_per_C * (p.steady_temp_C - start_temp_C)[:, None]
        )
        self._random_walk_counts = np.zeros((n, 1 + N_ELECTRODES))
        self.rest_pdc_counts: np.ndarray | None = None  # (n,) set by tare()
        self.rest_electrode_counts: np.ndarray | None = None  # (n, 19) set by tare()

    def skin_surface_E(self, contact_pos_E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(surface point, outward unit normal), both (..., 3), of the capsule skin nearest to the points (..., 3).

        Contacts reported slightly inside or outside the skin (penetration, another collision mesh) are
        projected radially onto the capsule. On the capsule axis the normal is zero (no pressing direction).
        """
        nearest_axis_point_E = np.minimum(np.maximum(contact_pos_E, self._skin_axis_start_E), self._skin_axis_end_E)
        outward_normal_E = contact_pos_E - nearest_axis_point_E
        outward_normal_E *= (1.0 / np.maximum(np.sqrt((outward_normal_E * outward_normal_E).sum(axis=-1)), 1e-12))[
            ..., None
        ]
        return nearest_axis_point_E + self.skin_radius_m * outward_normal_E, outward_normal_E

    def sample(
        self, contact_pos_E: np.ndarray, contact_force_E: np.ndarray, contact_valid: np.ndarray
    ) -> BioTacReading:
        """One 100 Hz frame of all sensors; advances the sensor clock by 1 / sample_rate_hz.

        contact_pos_E (n, C, 3) m, contact_force_E (n, C, 3) N (force of the object on the skin, in each
        sensor's E frame), contact_valid (n, C) bool; invalid entries may hold anything (even NaN).
        """
        p = self.params
        valid = np.asarray(contact_valid, dtype=bool)
        if (np.shape(contact_pos_E) != np.shape(contact_force_E) or np.ndim(contact_pos_E) != 3
                or np.shape(contact_pos_E)[0] != self.n_sensors or np.shape(contact_pos_E)[2] != 3
                or valid.shape != np.shape(contact_pos_E)[:2]):
            raise ValueError(
                f"contact_pos_E, contact_force_E must be ({self.n_sensors}, C, 3) and contact_valid"
                f" ({self.n_sensors}, C); got {np.shape(contact_pos_E)}, {np.shape(contact_force_E)},"
                f" {np.shape(contact_valid)}"
            )
        if valid.any():
            normal_force_N, electrode_drop_counts = self._contact_response(contact_pos_E, contact_force_E, valid)
        else:  # nothing touches any skin: no deformation to compute
            normal_force_N, electrode_drop_counts = None, None

        self._n_samples_since_reset += 1
        warmup_fraction = -math.expm1(-self.time_s / p.warmup_time_constant_s)
        noise_and_walk_counts = self._step_std_counts * self._rng.standard_normal((2, self.n_sensors, 1 + N_ELECTRODES))
        self._random_walk_counts += noise_and_walk_counts[1]

        counts = self._base_counts + warmup_fraction * self._thermal_swing_counts
        counts += self._random_walk_counts
        counts += noise_and_walk_counts[0]
        if normal_force_N is not None:
            counts[:, 0] += p.pdc_counts_per_N * normal_force_N.sum(axis=1)
            counts[:, 1:] -= electrode_drop_counts
        np.rint(counts, out=counts)
        np.minimum(np.maximum(counts, 0.0, out=counts), ADC_MAX_COUNTS, out=counts)
        return BioTacReading(pdc_counts=counts[:, 0], electrode_counts=counts[:, 1:])

    def _contact_response(
        self, contact_pos_E: np.ndarray, contact_force_E: np.ndarray, valid: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(normal load per contact (n, C) N, electrode drop (n, 19) counts) of the valid contacts."""
        p = self.params
        valid_3 = valid[..., None]
        pos_E = np.where(valid_3, contact_pos_E, 0.0)
        force_E = np.where(valid_3, contact_force_E, 0.0)
        skin_point_E, outward_normal_E = self.skin_surface_E(pos_E)
        force_along_normal_N = (force_E * outward_normal_E).sum(axis=-1)  # (n, C)
        normal_force_N = np.maximum(-force_along_normal_N, 0.0)  # pressing = against the outward normal
        shear_E = force_E - force_along_normal_N[..., None] * outward_normal_E
        shear_N = np.sqrt((shear_E * shear_E).sum(axis=-1))
        patch_shift_m_per_N = p.shear_shift_max_m / (shear_N + p.shear_shift_half_force_N)
        press_point_E = skin_point_E + patch_shift_m_per_N[..., None] * shear_E
        return normal_force_N, _electrode_drop_counts(p, press_point_E, normal_force_N)

    def tare(self, n_samples: int = 50) -> None:
        """Record rest levels as the mean of ``n_samples`` contact-free samples (advances the clock).

        The paper calibrates the rest levels before its experiments; call this after ``reset``.
        """
        if n_samples < 1:
            raise ValueError("n_samples must be >= 1")
        no_pos_E = np.zeros((self.n_sensors, 1, 3))
        no_valid = np.zeros((self.n_sensors, 1), dtype=bool)
        readings = [self.sample(no_pos_E, no_pos_E, no_valid) for _ in range(n_samples)]
        self.rest_pdc_counts = np.mean([r.pdc_counts for r in readings], axis=0)
        self.rest_electrode_counts = np.mean([r.electrode_counts for r in readings], axis=0)

    def tared(self, reading: BioTacReading) -> tuple[np.ndarray, np.ndarray]:
        """(pdc_delta_counts (n,), electrode_delta_counts (n, 19)) relative to the tare.

        PDC deltas are positive and electrode deltas negative when the skin is pressed.
        """
        if self.rest_pdc_counts is None or self.rest_electrode_counts is None:
            raise RuntimeError("call tare() after reset() before tared()")
        return reading.pdc_counts - self.rest_pdc_counts, reading.electrode_counts - self.rest_electrode_counts
