"""Footholds, the ground plane and the terrain angles of the torso state estimator.

The plane z = h + g . (xy - c) through the footholds (where each foot touched down), with a
ridge prior on its gradient; the foot heights on it are a measurement of the filter, and it
gives the height above ground (blending in the step a new foothold makes) and the filtered
pitch / roll of the virtual slope of paper §2.3.5 (docs/estimator.md, Height above ground,
Terrain).
"""
from __future__ import annotations

import math

import numpy as np

from scalf_estimator.estimator_config import EstimatorConfig
from scalf_estimator.estimator_types import NUM_LEGS

# A touch-down point is interpolated between the last two foot estimates only if they are
# at most this far apart in time [s] (one tick at >= 200 Hz); else the newer one is taken.
_TOUCHDOWN_MIDPOINT_MAX_DT = 0.005


class TerrainPlane:
    """Footholds (``footholds``, ``foothold_valid``) and the plane fitted to them."""

    def __init__(self, config: EstimatorConfig, foot_radius: float) -> None:
        """Take the estimator config and the foot sphere radius [m]."""
        self.cfg = config
        self._foot_radius = float(foot_radius)
        lam = config.terrain_prior_weight
        self._terrain_lambda = np.diag([lam, lam * config.terrain_roll_prior_ratio])
        self.reset()

    def reset(self) -> None:
        """No foothold, no plane."""
        self._ground_offset = 0.0  # output ground minus plane surface, decays to 0 [m]
        self._was_contact = np.zeros(NUM_LEGS, dtype=bool)
        self._foot_prev = np.zeros((NUM_LEGS, 3))  # foot estimates of the previous tick
        self._touchdown = np.zeros((NUM_LEGS, 3))  # estimated touch-down point this stance
        self._touchdown_open = np.zeros(NUM_LEGS, dtype=bool)  # not yet made a foothold
        # the foothold of the foot's current contact is taken (its own touch-down point)
        self.foothold_in_stance = np.zeros(NUM_LEGS, dtype=bool)
        # the sensor's own flags (before the node's debounce): where each foot's contact
        # began, kept while the sensor's flag stays on
        self._raw_was = np.zeros(NUM_LEGS, dtype=bool)
        self._raw_touchdown = np.zeros((NUM_LEGS, 3))
        self._raw_touchdown_valid = np.zeros(NUM_LEGS, dtype=bool)
        # terrain: footholds (world) and plane z = h + g . (xy - c)
        self.footholds = np.zeros((NUM_LEGS, 3))
        self.foothold_valid = np.zeros(NUM_LEGS, dtype=bool)
        self._plane_c = np.zeros(3)  # plane point (x, y, z)
        self._plane_g_raw = np.zeros(2)  # world gradient dz/dx, dz/dy (last fit)
        self._plane_g = np.zeros(2)  # low-pass filtered gradient
        self._plane_valid = False

    @property
    def valid(self) -> bool:
        """A plane has been fitted."""
        return self._plane_valid

    def start(self, feet: np.ndarray, stance: np.ndarray, R: np.ndarray) -> None:
        """At the filter's initialisation: the stance feet (of ``feet`` (4, 3)) are the
        footholds; fit the plane (``R`` the torso attitude, for the yaw)."""
        self.footholds[:] = feet
        self.foothold_valid[:] = stance
        self._was_contact = stance.copy()
        self._raw_was = stance.copy()
        self._raw_touchdown_valid[:] = False
        self._foot_prev = self.footholds.copy()
        self._touchdown_open[:] = False
        self.foothold_in_stance = stance.copy()
        self._plane_valid = False
        self._fit_plane(0.0, R)

    def rolling_gradient(self) -> tuple[float, float] | list[float]:
        """World gradient (dz/dx, dz/dy) of the plane the foot spheres roll on."""
        return self._plane_g_raw.tolist() if self._plane_valid else (0.0, 0.0)

    def feet_ground(self, feet: np.ndarray) -> np.ndarray:
        """Height (4,) of the foot-centre plane (last fit) under each foot of ``feet``."""
        return self._plane_c[2] + (feet[:, :2] - self._plane_c[:2]) @ self._plane_g_raw

    def decay_offset(self, dt: float) -> None:
        """Let the blended-in ground step decay over ``ground_blend_time``."""
        tau_b = self.cfg.ground_blend_time  # the blended-in ground step decays
        self._ground_offset *= tau_b / (tau_b + dt) if tau_b > 0.0 else 0.0

    def _contact_point(self, mask: np.ndarray, feet_now: np.ndarray, dt: float) -> np.ndarray:
        """Where the ``mask`` feet touched down this tick: midway between their last
        estimate before the contact and their first in contact (a hard landing sinks the
        foot into a compliant ground within a tick), or the new one after lost samples."""
        if dt <= _TOUCHDOWN_MIDPOINT_MAX_DT:
            return 0.5 * (self._foot_prev[mask] + feet_now[mask])
        return feet_now[mask]  # samples were lost: the last estimate is too old

    def update(self, feet_now: np.ndarray, torso_xy: np.ndarray, in_contact: np.ndarray,
               stance: np.ndarray, contact_fault: np.ndarray, trust: np.ndarray, dt: float,
               R: np.ndarray, raw_contact: np.ndarray | None = None) -> None:
        """After the correction: touch-down points, footholds, and the plane refitted.

        ``feet_now`` (4, 3) are the corrected foot estimates, ``torso_xy`` the torso (x, y),
        ``raw_contact`` (4,) bool the contact sensor's flags before any debounce (None: the
        ``in_contact`` flags).
        """
        cfg = self.cfg
        # a foothold is where the foot touched down, taken for the plane once the contact
        # is trusted and kept for the rest of the stance, so the foot's compression under
        # load and its rebound before lift-off do not move the ground. The touch-down is
        # where the sensor's flag rose: a debounced contact starts ticks later, with the
        # foot already millimetres into a compliant ground, and every step would then
        # lower the ground by that much (docs/estimator.md, Footholds)
        raw = in_contact if raw_contact is None else raw_contact
        raw_up = raw & ~self._raw_was
        if raw_up.any():
            self._raw_touchdown[raw_up] = self._contact_point(raw_up, feet_now, dt)
            self._raw_touchdown_valid |= raw_up
        self._raw_touchdown_valid &= raw
        self._raw_was = raw.copy()
        td = in_contact & ~self._was_contact
        if td.any():
            self._touchdown[td] = self._contact_point(td, feet_now, dt)
            early = td & self._raw_touchdown_valid
            self._touchdown[early] = self._raw_touchdown[early]
            self._touchdown_open |= td
        hold = (self._touchdown_open & stance & ~contact_fault
                & (trust >= cfg.foothold_trust_min))
        new_foothold = bool(hold.any())
        if new_foothold:
            self.footholds[hold] = self._touchdown[hold]
            self.foothold_valid |= hold
            self._touchdown_open &= ~hold
            self.foothold_in_stance |= hold
        self._touchdown_open &= in_contact
        self.foothold_in_stance &= in_contact & ~contact_fault
        self._was_contact = in_contact.copy()
        self._foot_prev = feet_now.copy()
        # a new foothold moves the ground under the torso in a step (after a flight, by
        # the drift of the torso estimate in the air): blend it in
        before = self._surface_at(torso_xy) if new_foothold and self._plane_valid else None
        self._fit_plane(dt, R)
        if before is not None:
            self._ground_offset += before - self._surface_at(torso_xy)

    def ground_height(self, xy: np.ndarray) -> float:
        """Output ground height at (x, y): the surface plus the blended-in step [m]."""
        return self._surface_at(xy) + self._ground_offset

    def _ground_at(self, xy: np.ndarray) -> float:
        """Height of the foot-centre plane (last fit, unfiltered) at world (x, y)."""
        return float(self._plane_c[2] + self._plane_g_raw @ (xy - self._plane_c[:2]))

    def _surface_at(self, xy: np.ndarray) -> float:
        """Ground surface height at (x, y): foot-centre plane minus the foot radius."""
        g = self._plane_g_raw
        return self._ground_at(xy) - self._foot_radius * math.sqrt(1.0 + float(g @ g))

    def _fit_plane(self, dt: float, R: np.ndarray) -> None:
        """Fit z = h + g.(xy - c) to the footholds, with a ridge prior g ~ filtered gradient.

        The prior is set in the yaw-aligned frame and is stiffer across (roll) than along
        (pitch) the heading, so two diagonal stance feet give the pitch of the line through
        the front and the hind foot at the current roll estimate.
        """
        valid = self.foothold_valid
        if not valid.any():
            return
        pts = self.footholds[valid]
        c = pts.sum(axis=0) / pts.shape[0]
        yaw = math.atan2(R[1, 0], R[0, 0])
        cy, sy = math.cos(yaw), math.sin(yaw)
        rot = np.array([[cy, sy], [-sy, cy]])
        d = (pts[:, :2] - c[:2]) @ rot.T  # yaw-frame offsets
        lam_m = self._terrain_lambda
        prior = rot @ self._plane_g if self._plane_valid else np.zeros(2)
        a = d.T @ d + lam_m
        b = d.T @ (pts[:, 2] - c[2]) + lam_m @ prior
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]  # > 0: a is SPD (ridge)
        g = np.array([a[1, 1] * b[0] - a[0, 1] * b[1], a[0, 0] * b[1] - a[1, 0] * b[0]]) / det
        self._plane_g_raw = rot.T @ g
        self._plane_c = c
        if not self._plane_valid:
            self._plane_g = self._plane_g_raw.copy()
            self._plane_valid = True
        else:
            alpha = dt / (self.cfg.terrain_time_constant + dt) if dt > 0.0 else 0.0
            self._plane_g += alpha * (self._plane_g_raw - self._plane_g)

    def angles(self, R: np.ndarray) -> tuple[float, float]:
        """Pitch and roll of the filtered ground plane in the yaw-aligned frame."""
        yaw = math.atan2(R[1, 0], R[0, 0])
        cy, sy = math.cos(yaw), math.sin(yaw)
        gx, gy = self._plane_g
        slope_fwd = cy * gx + sy * gy
        slope_left = -sy * gx + cy * gy
        pitch = -math.atan(slope_fwd)
        roll = math.atan(slope_left * math.cos(pitch))
        return pitch, roll
