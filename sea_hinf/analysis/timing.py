"""What loop rate a continuous-time controller needs to run as designed.

The paper notes that high-order dynamic controllers "require faster control loop rates";
this makes that a number. Rule used: sample at least ``SAMPLES_PER_MODE`` times per
period of the controller's fastest mode, i.e. ``f_s >= SAMPLES_PER_MODE * |p|max / (2 pi)``.
At that rate a Tustin (bilinear) discretization maps the fastest pole with a frequency
error below about 3 %; a slower loop changes the controller materially.
"""

from __future__ import annotations

import numpy as np

SAMPLES_PER_MODE = 10.0


def fastest_pole(poles: np.ndarray) -> float:
    """Return the largest pole magnitude, rad/s (0 for a static controller)."""
    return float(np.max(np.abs(poles))) if len(poles) else 0.0


def required_loop_rate(poles: np.ndarray) -> float:
    """Return the minimum loop rate, Hz, for a controller with these poles."""
    return SAMPLES_PER_MODE * fastest_pole(poles) / (2 * np.pi)
