"""Contact detection, contact faults and slip handling of the torso state estimator.

In the filter: ``ContactTracker`` (contact trust with a ramp-in after touch-down, the
touch-down anchors and the contact fault of a foot that left its touch-down point) and
``SlipDetector`` (the chi-square slip gate between the stance legs, which de-weights a
slipping foot to a swing foot), the slips paper §3.1 names as an error cause
(docs/estimator.md, Contact trust, Contact fault, Slip). For the node and the in-process
harness: ``contact_trust`` (trust from the measured normal load), ``contact_flag_mismatch``
(a faulty contact sensor) and ``ContactDebounce``.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from scalf_estimator.estimator_config import EstimatorConfig
from scalf_estimator.estimator_types import NUM_LEGS


class ContactTracker:
    """Per-foot stance time (for the trust ramp-in) and touch-down anchors."""

    def __init__(self, config: EstimatorConfig) -> None:
        """Take the estimator config (trust, ramp and fault thresholds)."""
        self.cfg = config
        self.reset()

    def reset(self) -> None:
        """No foot in stance, no anchor."""
        self._stance_time = np.zeros(NUM_LEGS)
        self._anchor = np.zeros((NUM_LEGS, 3))  # foot position when its stance began
        self._anchor_valid = np.zeros(NUM_LEGS, dtype=bool)

    def trust(self, contact_flags4: Any, contact_trust4: Any, dt: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """In-contact flags, touch-down ramp and effective trust (each (4,)) of this tick.

        ``contact_trust4`` (a contact probability in [0, 1]) overrides the flags.
        """
        cfg = self.cfg
        # --- contact trust with ramp-in after touch-down
        flags = np.asarray(contact_flags4, dtype=bool).reshape(4)
        if contact_trust4 is None:
            trust_in = flags.astype(float)
        else:
            trust_in = np.nan_to_num(np.asarray(contact_trust4, dtype=float).reshape(4))
            trust_in = np.clip(trust_in, 0.0, 1.0)
        in_contact = trust_in >= cfg.stance_trust_min
        self._stance_time = np.where(in_contact, self._stance_time + dt, 0.0)
        if cfg.touchdown_ramp_time > 0.0:
            ramp = np.clip(self._stance_time / cfg.touchdown_ramp_time, 0.0, 1.0)
            # the first stance sample already counts a little
            ramp = np.where(in_contact, np.maximum(ramp, 1e-3), 0.0)
        else:
            ramp = in_contact.astype(float)
        trust = trust_in * ramp
        return in_contact, ramp, trust

    def contact_fault(self, in_contact: np.ndarray, feet: np.ndarray) -> np.ndarray:
        """(4,) bool: claimed contact, but the foot (``feet`` (4, 3) estimates) left its
        touch-down point by more than ``contact_fault_distance``."""
        cfg = self.cfg
        # contact fault: claimed contact, but the foot left its touch-down point
        anchored = in_contact & self._anchor_valid
        moved = feet - self._anchor
        return anchored & (
            np.einsum("ij,ij->i", moved, moved) > cfg.contact_fault_distance ** 2)

    def anchor(self, stance: np.ndarray, ramp: np.ndarray, feet: np.ndarray) -> None:
        """Anchor the stance feet past their touch-down ramp at their (corrected) estimate."""
        new = stance & (ramp >= 1.0) & ~self._anchor_valid
        self._anchor[new] = feet[new]
        self._anchor_valid |= new

    def release(self, in_contact: np.ndarray) -> None:
        """Drop the anchors of the feet out of contact."""
        self._anchor_valid &= in_contact


class SlipDetector:
    """Slip flags of the stance feet and the IMU-propagated reference velocity."""

    def __init__(self, config: EstimatorConfig) -> None:
        """Take the estimator config (slip gate and times)."""
        self.cfg = config
        self.reset()

    def reset(self) -> None:
        """No foot slipping, zero reference velocity."""
        self.slipping = np.zeros(NUM_LEGS, dtype=bool)
        self._slip_ok_time = np.zeros(NUM_LEGS)
        self._v_ref = np.zeros(3)

    def start(self, v: np.ndarray) -> None:
        """Reference velocity at the filter's initialisation."""
        self._v_ref = v.copy()

    def propagate(self, acc_world: np.ndarray, dt: float) -> None:
        """IMU integration of the reference velocity (its high-frequency part)."""
        self._v_ref += acc_world * dt

    def track(self, v: np.ndarray, dt: float) -> None:
        """Pull the reference toward the estimate ``v`` (its low-frequency part)."""
        alpha = dt / (self.cfg.slip_reference_time_constant + dt)
        self._v_ref += alpha * (v - self._v_ref)

    def gate(self, vel: np.ndarray, stance: np.ndarray, ramp: np.ndarray,
             dt: float) -> np.ndarray:
        """Flag slipping feet from the legs' torso velocities ``vel`` (4, 3); returns the
        stance feet without them."""
        cfg = self.cfg
        # --- slip gate (feet past their touch-down ramp)
        if cfg.slip_detection:
            slipping_now = self._detect_slip(vel, stance & (ramp >= 1.0))
            self._slip_ok_time = np.where(slipping_now, 0.0, self._slip_ok_time + dt)
            self.slipping = stance & (
                slipping_now | (self.slipping & (self._slip_ok_time < cfg.slip_clear_time))
            )
        else:
            self.slipping[:] = False
        return stance & ~self.slipping

    def hold(self, in_contact: np.ndarray, stance: np.ndarray) -> np.ndarray:
        """Without leg measurements: keep the flags of the feet still in contact; returns
        the stance feet without them."""
        self.slipping &= in_contact
        return stance & ~self.slipping

    def _detect_slip(self, vel: np.ndarray, cand: np.ndarray) -> np.ndarray:
        """Flag the stance feet whose velocity disagrees with the other stance feet.

        ``vel`` are the torso velocities implied by each leg (foot assumed fixed). While two
        or more candidates remain and one of them fails the chi-square gate against the
        leave-one-out mean of the others, the failing foot furthest from the IMU-propagated
        reference velocity is flagged and removed. The test between feet is not biased by
        how far a slip has already dragged the torso estimate; the reference breaks ties.
        """
        cfg = self.cfg
        out = np.zeros(NUM_LEGS, dtype=bool)
        left = cand.copy()
        var = cfg.slip_velocity_noise ** 2
        while left.sum() >= 2:
            idx = np.flatnonzero(left)
            m = idx.size
            v = vel[idx]
            dev = v - (v.sum(axis=0) - v) / (m - 1)
            chi2 = np.einsum("ij,ij->i", dev, dev) / (var * (1.0 + 1.0 / (m - 1)))
            bad = chi2 > cfg.slip_chi2_gate
            if not bad.any():
                break
            e_ref = v - self._v_ref
            score = np.where(bad, np.einsum("ij,ij->i", e_ref, e_ref), -1.0)
            j = idx[int(np.argmax(score))]
            out[j] = True
            left[j] = False
        return out


def contact_trust(force_z4: Any, contact4: Any, f_low: float, f_high: float,
                  planned_stance4: Any = None, swing_trust: float = 0.3,
                  out: np.ndarray | None = None) -> np.ndarray:
    """Per-foot contact trust in [0, 1] from the measured normal load and the gait plan.

    A contact that carries less than `f_low` [N] is no foothold (the foot is lifting or
    touching down), full trust above `f_high`, linear in between; a contact the gait plans as
    swing is capped at `swing_trust`. Shared by the node and the in-process harness.
    """
    fz = np.asarray(force_z4, dtype=float)
    trust = out if out is not None else np.empty(4)
    np.clip((fz - f_low) / max(f_high - f_low, 1e-9), 0.0, 1.0, out=trust)
    trust *= np.asarray(contact4, dtype=bool)
    if planned_stance4 is not None:
        planned = np.asarray(planned_stance4, dtype=bool)
        np.minimum(trust, np.where(planned, 1.0, swing_trust), out=trust)
    return trust


def contact_flag_mismatch(force4: Any, contact4: Any, min_load: float,
                          full_load: float) -> np.ndarray:
    """Per foot (4,) bool: the contact flag disagrees with the measured load (a flag with
    less than `min_load` [N] of normal load, or no flag under more than `full_load`): the
    sensor is faulty. `force4` is (4, 3) [N]. The trust already needs both (contact_trust),
    so such a foot is no foothold; this only names the fault (FAULT_CONTACT).

    The sim's flag is |force| > 1 N and friction is at most mu f_z, so a true reading has
    f_z > 1 / sqrt(1 + mu^2) (0.78 N at mu 0.8) with the flag and f_z <= 1 N without it."""
    f = np.asarray(force4, dtype=float).reshape(4, 3)
    c = np.asarray(contact4, dtype=bool).reshape(4)
    return (c & (f[:, 2] < min_load)) | (~c & (f[:, 2] > full_load))


class ContactDebounce:
    """A contact counts once it has lasted `ticks` consecutive samples.

    A swing foot that scuffs the ground flickers in and out of contact while it moves at
    ground speed; trusting it as a foothold pulls the velocity estimate toward zero
    (docs/estimator.md). A real touch-down only starts counting a few ms later. Shared by
    the node and the in-process harness.
    """

    def __init__(self, ticks: int) -> None:
        self.ticks = max(1, int(ticks))
        self._count = np.zeros(4, dtype=int)

    def update(self, contact4: Any) -> np.ndarray:
        """Debounced contact flags (4,) bool for this sample."""
        c = np.asarray(contact4, dtype=bool)
        self._count = np.where(c, self._count + 1, 0)
        return self._count >= self.ticks
