"""scalf_estimator.terrain.TerrainPlane: a foothold is where the contact sensor's flag rose,
not where the debounced contact began (the foot is millimetres deeper by then)."""

from __future__ import annotations

import numpy as np

from scalf_estimator.estimator_config import load_estimator_config
from scalf_estimator.terrain import TerrainPlane

DT = 0.002
R = np.eye(3)
ALL = np.ones(4, dtype=bool)
# foot 0 descends, the sensor's flag rises at z = 0.040, the debounced contact two ticks later
FOOT0_Z = (0.050, 0.040, 0.036, 0.033, 0.032)
RAW0 = (False, True, True, True, True)
DEBOUNCED0 = (False, False, False, True, True)


def _feet(z0: float) -> np.ndarray:
    feet = np.array([[0.8, 0.3, 0.03], [0.8, -0.3, 0.03], [-0.8, 0.3, 0.03],
                     [-0.8, -0.3, 0.03]])
    feet[0, 2] = z0
    return feet


def _foothold_z(raw0: tuple[bool, ...] | None) -> float:
    """Foot 0's foothold z after the sequence, given its raw flags (None: not given)."""
    plane = TerrainPlane(load_estimator_config(), foot_radius=0.03)
    start = ALL.copy()
    start[0] = False
    plane.start(_feet(FOOT0_Z[0]), start, R)
    for k, z in enumerate(FOOT0_Z):
        contact = ALL.copy()
        contact[0] = DEBOUNCED0[k]
        raw = None
        if raw0 is not None:
            raw = ALL.copy()
            raw[0] = raw0[k]
        plane.update(_feet(z), np.zeros(2), contact, contact, np.zeros(4, dtype=bool),
                     contact.astype(float), DT, R, raw)
    assert plane.foothold_valid[0]
    return float(plane.footholds[0, 2])


def test_the_foothold_is_where_the_sensor_flag_rose() -> None:
    # midway between the estimate before the flag and the first with it
    assert abs(_foothold_z(RAW0) - 0.045) < 1e-12


def test_without_the_sensor_flags_the_debounced_contact_places_it() -> None:
    assert abs(_foothold_z(None) - 0.0345) < 1e-12


def test_a_flag_that_dropped_before_the_contact_counted_is_not_the_touch_down() -> None:
    # a flicker: the flag rose, fell, and rose again one tick before the debounced contact
    flicker = (False, True, False, True, True)
    # the touch-down is the second rise: midway between 0.036 and 0.033
    assert abs(_foothold_z(flicker) - 0.0345) < 1e-12
