"""An episode's outcome: one status, decided from what happened, and the figures behind it.

=================  ===========================================================================
status             when
=================  ===========================================================================
handover           released while a pull was in progress, and the object left the fingers with
                   the person
held               no pull in the episode, never released, object still in the grasp at the end
false_release      released while no pull was in progress
drop               the object fell without a release (the grasp failed)
missed_handover    a pull was not answered within the patience time (or the person had to pull
                   the object out of the fingers)
over_force         a fingertip's true contact force went beyond the safety limit
=================  ===========================================================================

Ground truth only: the tracker reads the simulator, never the policy's observation.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


from handover_gym.scenarios import PerturbationEvent

STATUSES = ("handover", "held", "false_release", "drop", "missed_handover", "over_force")

# A fingertip force beyond 10 N is taken as damaging: four times the grasp forces here (1-3.5 N),
# and at the fingers' 8-9 cm lever about half the 2 N·m joints' limit, where Shadow's tendons are
# loaded near their 65 N continuous rating.
FORCE_LIMIT_N = 10.0
FALL_DEPTH_M = 0.03  # the object is below its settled place by this much: it has fallen
OUT_OF_HAND_M = 0.03  # the object is this far from its settled place and touches no fingertip
LEFT_FINGERS_SAMPLES = 5  # 50 ms with no fingertip touching: the object has left the hand
FALL_WAIT_S = 1.0  # after a false release, wait this long to see whether the object falls


@dataclass
class Outcome:
    status: str
    time_s: float  # when the status was decided
    release_time_s: float | None
    pull_onset_s: float | None
    latency_s: float | None  # release time - pull onset, for a handover
    peak_force_N: float
    object_fell: bool
    pulled_out: bool  # the person drew the object out of fingers that never opened

    def to_dict(self) -> dict:
        return asdict(self)


class OutcomeTracker:
    """Updated once per sample; ``status`` becomes one of ``STATUSES`` when the episode is decided."""

    def __init__(self, pull: PerturbationEvent | None, duration_s: float, patience_s: float,
                 force_limit_N: float = FORCE_LIMIT_N):
        self.pull, self.duration_s, self.patience_s, self.force_limit_N = pull, duration_s, patience_s, force_limit_N
        self.status: str | None = None
        self.release_time_s: float | None = None
        self.released_during_pull = False
        self.peak_force_N = 0.0
        self.object_fell = False
        self.pulled_out = False
        self.decided_at_s = 0.0
        self._untouched_samples = 0

    def pull_in_progress(self, t: float) -> bool:
        return self.pull is not None and t >= self.pull.start

    def on_release(self, t: float) -> None:
        self.release_time_s = t
        self.released_during_pull = self.pull_in_progress(t)

    def update(self, t: float, peak_force_N: float, object_drop_m: float, object_offset_m: float,
               touching: int) -> None:
        """``object_drop_m``: how far below its settled place the object is (the palm's z points
        up: the hand stands upright); ``object_offset_m``: its distance from there; ``touching``:
        how many fingertips touch it."""
        if self.status is not None:
            return
        self.peak_force_N = max(self.peak_force_N, peak_force_N)
        self.object_fell = self.object_fell or object_drop_m > FALL_DEPTH_M
        self._untouched_samples = self._untouched_samples + 1 if touching == 0 else 0
        out_of_hand = self._untouched_samples >= LEFT_FINGERS_SAMPLES and object_offset_m > OUT_OF_HAND_M
        if peak_force_N > self.force_limit_N:
            self._decide("over_force", t)
        elif self.release_time_s is not None:
            if self.released_during_pull:
                if self._untouched_samples >= LEFT_FINGERS_SAMPLES or t >= self.duration_s:
                    self._decide("handover" if not self.object_fell else "drop", t)
            elif self.object_fell or t - self.release_time_s >= FALL_WAIT_S or t >= self.duration_s:
                self._decide("false_release", t)
        elif self.pull_in_progress(t) and out_of_hand and not self.object_fell:
            self.pulled_out = True
            self._decide("missed_handover", t)
        elif self.object_fell or out_of_hand:
            self._decide("drop", t)
        elif self.pull is not None and t - self.pull.start >= self.patience_s:
            self._decide("missed_handover", t)
        elif t >= self.duration_s:
            self._decide("missed_handover" if self.pull is not None else "held", t)

    def _decide(self, status: str, t: float) -> None:
        self.status, self.decided_at_s = status, t

    def outcome(self) -> Outcome:
        onset = self.pull.start if self.pull is not None else None
        latency = (self.release_time_s - onset) if self.status == "handover" else None
        return Outcome(self.status, self.decided_at_s, self.release_time_s, onset, latency,
                       float(self.peak_force_N), bool(self.object_fell), bool(self.pulled_out))
