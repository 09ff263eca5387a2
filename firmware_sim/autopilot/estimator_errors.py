"""PX4 SIH's estimator, as seen from outside: velocities that disagree with the positions, and
an attitude it holds that is not quite the one it is asked for.

Measured against SIH's own ground truth (docs/px4-conformance.md, docs/px4-sih.md): PX4 SIH's
EKF reports LOCAL_POSITION_NED velocities that differ from the true ones (and from the
derivative of its own positions, which follows the truth) by 0.1-0.4 m/s rms, slowly, for
seconds at a time. The mock adds such an error to the velocity it reports: per vehicle and axis
a seeded sum of three slow sinusoids (periods 3-15 s), `velocity_error_m_s` rms horizontally and
a third of it vertically. Its positions stay exact. It reproduces the size and slowness of PX4's
error, not its spectrum or cause.

PX4 SIH's vehicles also accelerate 0.2-0.5 m/s² horizontally more or less than their attitude
setpoints ask, per vehicle, varying over seconds (a tilt-estimate or trim error; the disturbance
observer of gcs measures it). `TiltError` is that error as a small rotation of the attitude the
airframe holds: per vehicle, north and east tilt angles as seeded sums of three sinusoids
(periods 20-60 s), `tilt_error_deg` rms per axis (1.75° ≈ 0.3 m/s²).
"""

from __future__ import annotations

import math

import numpy as np

ERROR_STREAM = 3  # a vehicle's fourth seeded stream (links 0, 1; origin 2)
TILT_STREAM = 4
TERMS = 3


class VelocityError:
    def __init__(self, seed: int, index: int, rms_m_s: float) -> None:
        rng = np.random.default_rng((seed, index, ERROR_STREAM))
        # sum of TERMS sinusoids of amplitude a has rms a * sqrt(TERMS / 2)
        amp = rms_m_s / math.sqrt(TERMS / 2) * np.array([1.0, 1.0, 1.0 / 3.0])
        self._amp = [float(a) for a in amp]
        self._omega = (2 * math.pi / rng.uniform(3.0, 15.0, (3, TERMS))).tolist()
        self._phase = rng.uniform(0, 2 * math.pi, (3, TERMS)).tolist()
        self.enabled = rms_m_s > 0

    def at(self, t_s: float) -> tuple[float, float, float]:
        """The error (NED, m/s) at simulated time t_s; scalar math, once per snapshot."""
        if not self.enabled:
            return (0.0, 0.0, 0.0)
        out = []
        for axis in range(3):
            w, p = self._omega[axis], self._phase[axis]
            out.append(self._amp[axis] * sum(math.sin(w[k] * t_s + p[k]) for k in range(TERMS)))
        return out[0], out[1], out[2]


class TiltError:
    """The whole fleet's tilt errors, vectorised: `quaternions(t)` (n, 4), NED-frame rotations."""

    def __init__(self, seed: int, rms_deg: np.ndarray) -> None:
        n = len(rms_deg)
        amp = np.radians(np.asarray(rms_deg, float)) / math.sqrt(TERMS / 2)
        self._amp = amp[:, None, None]
        rngs = [np.random.default_rng((seed, i, TILT_STREAM)) for i in range(n)]
        self._omega = np.stack([2 * math.pi / r.uniform(20.0, 60.0, (2, TERMS)) for r in rngs])
        self._phase = np.stack([r.uniform(0, 2 * math.pi, (2, TERMS)) for r in rngs])
        self.enabled = bool(np.any(np.asarray(rms_deg) > 0))

    def quaternions(self, t_s: float) -> np.ndarray:
        """(w, x, y, z) per vehicle: tilt about north (x) and east (y) by the error angles."""
        angles = (self._amp * np.sin(self._omega * t_s + self._phase)).sum(axis=2)  # (n, 2)
        half = 0.5 * angles
        q = np.zeros((len(angles), 4))
        q[:, 1], q[:, 2] = np.sin(half[:, 0]), np.sin(half[:, 1])
        q[:, 0] = np.sqrt(np.maximum(0.0, 1.0 - q[:, 1] ** 2 - q[:, 2] ** 2))
        return q
