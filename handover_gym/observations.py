"""What a release policy sees: the paper's signals, from the force source only (never the truth).

Three modes, all float32, forces scaled by ``FORCE_SCALE_N`` (so a grasp force of 1-3 N reads
0.2-0.6) and raw counts by ``COUNT_SCALE``:

- ``features`` (31,): per finger ᴱf (9: the finger's force on the object in its BioTac frame E),
  ᴮf (9: the same in the palm frame B), the load force ᴮf_L = Σ_j ᴮf_j (3), the paper's event
  statistic Δᴮf_L = |E[ᴮW²] − E[ᴮW¹]| over the window's newer and older halves (1; Algorithm 1,
  line 5) and the paper's pull features Δᴱf_j = ᴱf̄_j − E[ᴱW_j] (9: the settled grasp's reading
  minus the window mean; Algorithm 1, line 7).
- ``forces`` (window, 18): ᴮf and ᴱf of the last ``window`` samples, oldest first.
- ``raw`` (window, 3, 20): tared PDC and 19 electrode changes per finger (counts / 1000) of the last
  ``window`` samples; needs the ``biotac`` force source.
- ``raw_changes`` (6, 3, 20): the newest ``raw`` sample, then its change over the last 1/16, 1/8,
  1/4, 1/2 and the whole of the window (``change_lags``: 5, 10, 20, 40 and 80 samples, 50-800 ms,
  for a window of 81); the evidence of a pull that builds over longer than the paper's 50 ms
  without feeding the policy the window's every sample (docs/policies.md, "Changes over longer
  windows"); the window must hold at least 17 samples; needs the ``biotac`` force source.

The default window is 5 samples: the paper's Δt = 0.05 s (Sec. II-C-1) at the BioTac's 100 Hz.

**Two equal halves of an odd window.**  Algorithm 1 splits the window W into an older half W¹ and a
newer half W² and compares their means; for an odd window (the default 5) the halves are the
oldest and the newest ``window // 2`` samples and the middle sample belongs to neither (W¹ = the
samples 1-2, W² = the samples 4-5 of 5), so that both means are over the same number of samples and
a constant load gives Δᴮf_L = 0 whatever the window.

The ``features`` vector's fields are named by the slices below (every reader indexes through them).
"""

from __future__ import annotations

import numba
import numpy as np

OBSERVATION_MODES = ("features", "forces", "raw", "raw_changes")
RAW_MODES = ("raw", "raw_changes")  # the modes that read the electrodes (the biotac force source only)
FORCE_SCALE_N = 5.0
COUNT_SCALE = 1000.0
FEATURES_DIM = 31
DEFAULT_WINDOW = 5  # paper Sec. II-C-1: Δt = 0.05 s, at 100 Hz
DEFAULT_OBSERVATION = {"observation": "features", "window": DEFAULT_WINDOW}  # what a policy sees unless its file names more
# Our choice: 10 s at 100 Hz, the longest event a scenario may hold (scenarios.EVENT_DURATION_RANGE_S),
# so a window can see any event whole; a longer one adds only older history and costs time in every
# step (measured: docs/performance.md, "Costs quoted in the code, measured").
MAX_WINDOW = 1000

# the fields of the ``features`` vector (FEATURES_DIM = 31), each finger's 3 components in a row
F_E = slice(0, 9)  # ᴱf_j: latest force per finger, BioTac frame E
F_B = slice(9, 18)  # ᴮf_j: latest force per finger, palm frame B
LOAD = slice(18, 21)  # ᴮf_L = Σ_j ᴮf_j (latest sample)
LOAD_CHANGE = 21  # Δᴮf_L = |E[ᴮW²] − E[ᴮW¹]| (Algorithm 1, line 5); a scalar index
DEVIATION_E = slice(22, 31)  # Δᴱf_j = ᴱf̄_j − E[ᴱW_j] (Algorithm 1, line 7)
# the same as plain ints, which numba compiles as constants (it cannot read a global slice)
_F_E0, _F_B0, _LOAD0, _DEVIATION_E0 = F_E.start, F_B.start, LOAD.start, DEVIATION_E.start


def observation_shape(mode: str, window: int) -> tuple[int, ...]:
    if mode == "features":
        return (FEATURES_DIM,)
    if mode == "forces":
        return (window, 18)
    if mode == "raw":
        return (window, 3, 20)
    if mode == "raw_changes":
        return (1 + len(change_lags(window)), 3, 20)
    raise ValueError(f"observation must be one of {OBSERVATION_MODES}, got {mode!r}")


def check_observation_spec(seen) -> dict:
    """``seen`` as a policy's file names what it sees, checked: ``{"observation": one of
    OBSERVATION_MODES, "window": an integer}``, the window one the mode takes (``observation_shape``);
    anything else a ValueError saying what it must be."""
    if (not isinstance(seen, dict) or set(seen) != set(DEFAULT_OBSERVATION) or seen["observation"] not in OBSERVATION_MODES
            or isinstance(seen["window"], bool) or not isinstance(seen["window"], int)
            or not 2 <= seen["window"] <= MAX_WINDOW):
        raise ValueError(f"observation must be {{'observation': one of {OBSERVATION_MODES}, 'window': an integer in "
                         f"[2, {MAX_WINDOW}]}}, got {seen!r}")
    observation_shape(seen["observation"], seen["window"])  # a window the mode does not take (raw_changes: >= 17)
    return seen


CHANGE_FRACTIONS = (1 / 16, 1 / 8, 1 / 4, 1 / 2, 1)  # of the window's span, the ``raw_changes`` lags
MIN_CHANGES_WINDOW = 17  # the shortest window whose lags are distinct: 1, 2, 4, 8, 16 samples


def change_lags(window: int) -> tuple[int, ...]:
    """The lags (samples) of ``raw_changes``: ``CHANGE_FRACTIONS`` of the window's span (window - 1),
    rounded; a window shorter than ``MIN_CHANGES_WINDOW`` is a ValueError naming it."""
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or not MIN_CHANGES_WINDOW <= window <= MAX_WINDOW:
        raise ValueError(f"window must be an integer in [{MIN_CHANGES_WINDOW}, {MAX_WINDOW}] samples with observation "
                         f"'raw_changes' (its lags are 1/16 ... 1 of the window's span), got {window!r}")
    return tuple(int(round((int(window) - 1) * fraction)) for fraction in CHANGE_FRACTIONS)


def raw_changes(newest: np.ndarray, lagged: np.ndarray) -> np.ndarray:
    """The ``raw_changes`` observation (..., 1 + lags, 3, 20) of the newest scaled (float32) raw
    sample (..., 3, 20) and the samples each lag before it (..., lags, 3, 20): the newest, then the
    newest minus each lagged one (float32 arithmetic).  The env passes one step's rows, the replay
    every step's at once (any leading axes), so that both build it alike, bit for bit."""
    newest = newest[..., None, :, :]
    return np.concatenate([newest, newest - lagged], axis=-3)


@numba.njit(cache=True)
def _features_kernel(forces_window, reference_E, scale, out):
    """The ``features`` vector (see the module docstring) of a window (w, 18) into ``out`` (31,)."""
    w = forces_window.shape[0]
    half = w // 2  # the halves W¹, W² (the middle sample of an odd window is in neither)
    for k in range(9):  # latest ᴱf, then latest ᴮf
        out[_F_E0 + k] = forces_window[w - 1, 9 + k] / scale
        out[_F_B0 + k] = forces_window[w - 1, k] / scale
    change_sq = 0.0
    for axis in range(3):
        newer = older = 0.0
        for t in range(w):
            load = forces_window[t, axis] + forces_window[t, 3 + axis] + forces_window[t, 6 + axis]
            if t == w - 1:
                out[_LOAD0 + axis] = load / scale
            if t >= w - half:
                newer += load
            if t < half:
                older += load
        change_sq += (newer / half - older / half) ** 2
    out[LOAD_CHANGE] = np.sqrt(change_sq) / scale
    for k in range(9):
        total = 0.0
        for t in range(w):
            total += forces_window[t, 9 + k]
        out[_DEVIATION_E0 + k] = (reference_E[k] - total / w) / scale


@numba.njit(cache=True)
def _push_kernel(forces_window, forces_B, forces_E):
    """Shift the window (w, 18) one sample older and put ᴮf (3, 3), ᴱf (3, 3) in its last row."""
    w = forces_window.shape[0]
    for t in range(w - 1):
        for k in range(18):
            forces_window[t, k] = forces_window[t + 1, k]
    for j in range(3):
        for i in range(3):
            forces_window[w - 1, 3 * j + i] = forces_B[j, i]
            forces_window[w - 1, 9 + 3 * j + i] = forces_E[j, i]


class ObservationBuilder:
    """Keeps the window of force samples and turns it into the chosen observation."""

    def __init__(self, mode: str, window: int):
        observation_shape(mode, window)
        if not isinstance(window, (int, np.integer)) or not 2 <= window <= MAX_WINDOW:
            raise ValueError(f"window must be an integer in [2, {MAX_WINDOW}] samples, got {window!r}")
        self.mode, self.window = mode, int(window)
        # raw_changes reads the newest row, then the row each lag before it: only those rows are scaled
        self.change_rows = [-1] + [-1 - lag for lag in change_lags(self.window)] if mode == "raw_changes" else []
        self.forces_window = np.zeros((self.window, 18))  # per sample: ᴮf (9), ᴱf (9)
        self.raw_window = np.zeros((self.window, 3, 20))
        self.reference_E = np.zeros((3, 3))  # ᴱf̄: the settled grasp's reading

    def reset(self, forces_B: np.ndarray, forces_E: np.ndarray, raw: np.ndarray | None) -> None:
        """Fill the window with the settled grasp's sample, which is also the reference ᴱf̄."""
        self.reference_E = forces_E.copy()
        self.forces_window[:] = np.concatenate([forces_B.ravel(), forces_E.ravel()])
        if raw is not None:
            self.raw_window[:] = raw

    def push(self, forces_B: np.ndarray, forces_E: np.ndarray, raw: np.ndarray | None) -> None:
        _push_kernel(self.forces_window, forces_B, forces_E)
        if raw is not None:
            self.raw_window[:-1] = self.raw_window[1:]
            self.raw_window[-1] = raw

    def observation(self) -> np.ndarray:
        if self.mode == "forces":
            return (self.forces_window / FORCE_SCALE_N).astype(np.float32)
        if self.mode == "raw":
            return (self.raw_window / COUNT_SCALE).astype(np.float32)
        if self.mode == "raw_changes":
            rows = (self.raw_window[self.change_rows] / COUNT_SCALE).astype(np.float32)
            return raw_changes(rows[0], rows[1:])
        features = np.empty(FEATURES_DIM, dtype=np.float32)
        _features_kernel(self.forces_window, self.reference_E.ravel(), FORCE_SCALE_N, features)
        return features
