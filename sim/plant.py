"""The coupled shaker + beam plant and its compiled fixed-step integrator.

State ``[x, x_t, g_hat, g_hat_t, y_amp]``: base (armature) displacement and velocity, beam-centre
displacement and velocity relative to the supports, amplifier output. The joint mass matrix of
the armature and the beam's first mode is ``[[M_t, P], [P, M]]`` (kinetic energy of eq 4.1 with
the base motion), so each step solves a 2x2 system for the two accelerations; see
``sim.shaker`` and ``sim.motor`` for the equations.

The drive is a zero-order hold of the DAC samples. Within a sample interval the amplifier's
first-order response to the held input is integrated exactly (an exponential), so a wide
amplifier bandwidth costs nothing; the mechanical states take ``substeps`` classical RK4 steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.motor import MotorParams
from sim.shaker import ShakerParams

# Parameter vector layout.
(P_IDEAL, P_MT, P_M, P_P, P_C, P_CA, P_K1, P_K3, P_KS, P_CS, P_GAIN, P_TAU, P_ULIM, P_YLIM,
 P_DT, P_WC, P_ZC, P_IM_MM, P_IM_P, P_IM_MT, P_INV_M, P_COUNT) = range(22)

#: State indices: base (armature) displacement and velocity, beam-centre displacement and
#: velocity relative to the supports, amplifier output.
X_BASE, XD_BASE, X_BEAM, XD_BEAM, Y_AMP = range(5)
STATE_SIZE = 5
#: Rows of the per-sample output: base acceleration, velocity and displacement, beam g_hat and
#: g_hat_t (relative to the supports), and the force driving the armature (N: the coil's,
#: amplifier output times the force constant; an ideal shaker's, what moves the armature and
#: the beam's supports by the commanded acceleration).
OUT_BASE_A, OUT_BASE_V, OUT_BASE_X, OUT_BEAM_X, OUT_BEAM_V, OUT_FORCE = range(6)
OUT_ROWS = 6

#: Centring of the ideal shaker's base displacement: well below any drive frequency.
IDEAL_CENTRING_HZ = 0.2


def plant_vector(
    motor: MotorParams, shaker: ShakerParams, sample_rate_hz: float, substeps: int
) -> np.ndarray:
    """Pack the plant's coefficients for the kernel."""
    p = np.zeros(P_COUNT)
    m = motor
    rigid = m.rigid_mass
    p[P_IDEAL] = 1.0 if shaker.ideal else 0.0
    p[P_MT] = shaker.moving_mass(rigid)
    p[P_M] = m.modal_mass
    p[P_P] = m.participation
    p[P_C] = m.eta * m.modal_mass * m.omega0
    p[P_CA] = m.eta_a * m.modal_mass / m.length
    p[P_K1] = m.modal_stiffness * m.linear_coefficient
    p[P_K3] = m.modal_stiffness * m.cubic_coefficient / m.length**2
    ks, cs = shaker.suspension(rigid)
    p[P_KS] = ks
    p[P_CS] = cs
    p[P_GAIN] = shaker.ideal_accel_per_volt if shaker.ideal else shaker.force_per_volt
    p[P_TAU] = shaker.amplifier_time_constant
    p[P_ULIM] = shaker.input_limit_v
    p[P_YLIM] = shaker.input_limit_v
    p[P_DT] = 1.0 / sample_rate_hz
    p[P_WC] = 2.0 * math.pi * IDEAL_CENTRING_HZ
    p[P_ZC] = 0.7
    # inverse of the joint mass matrix [[M_t, P], [P, M]], precomputed for the kernel
    det = p[P_MT] * p[P_M] - p[P_P] ** 2
    p[P_IM_MM] = p[P_M] / det
    p[P_IM_P] = p[P_P] / det
    p[P_IM_MT] = p[P_MT] / det
    p[P_INV_M] = 1.0 / p[P_M]
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    return p


@njit(cache=True, inline="always")
def _accelerations(p, x, v, g, gd, y):
    """Base acceleration and beam relative acceleration at one instant."""
    ylim = p[P_YLIM]
    if y > ylim:
        y = ylim
    elif y < -ylim:
        y = -ylim
    n = p[P_C] * gd + p[P_CA] * gd * abs(gd) + p[P_K1] * g + p[P_K3] * g * g * g
    if p[P_IDEAL] > 0.5:
        # the base follows the command; a weak centring (far below the drive frequencies)
        # keeps its displacement bounded, and the beam sees exactly the base's acceleration
        wc = p[P_WC]
        a = p[P_GAIN] * y - 2.0 * p[P_ZC] * wc * v - wc * wc * x
        return a, -(n + p[P_P] * a) * p[P_INV_M]
    f = p[P_GAIN] * y - p[P_CS] * v - p[P_KS] * x
    a = p[P_IM_MM] * f + p[P_IM_P] * n
    gdd = -p[P_IM_MT] * n - p[P_IM_P] * f
    return a, gdd


@njit(cache=True, inline="always")
def _force(p, a, gdd, y):
    """The force driving the armature at one instant, N."""
    if p[P_IDEAL] > 0.5:
        return p[P_MT] * a + p[P_P] * gdd
    ylim = p[P_YLIM]
    return p[P_GAIN] * min(max(y, -ylim), ylim)


@njit(cache=True, inline="always")
def _deriv(p, x, v, g, gd, y):
    a, gdd = _accelerations(p, x, v, g, gd, y)
    return v, a, gd, gdd


@njit(cache=True)
def advance(state, drive, p, substeps, out):
    """Integrate the plant over ``len(drive)`` sample intervals.

    Parameters
    ----------
    state : (5,) float64, updated in place
    drive : (n,) float64, volts at the amplifier input, held over each sample interval
    p : plant vector
    substeps : int, RK4 steps per sample interval
    out : (5 or 6, n) float64, the measured quantities at the start of each interval (the
        force row when it has 6)
    """
    dt = p[P_DT]
    h = dt / substeps
    tau = p[P_TAU]
    ulim = p[P_ULIM]
    decay_h = math.exp(-h / tau)
    decay_half = math.exp(-0.5 * h / tau)
    x, v, g, gd, y = state[X_BASE], state[XD_BASE], state[X_BEAM], state[XD_BEAM], state[Y_AMP]
    for k in range(drive.shape[0]):
        u = drive[k]
        if u > ulim:
            u = ulim
        elif u < -ulim:
            u = -ulim
        a, gdd = _accelerations(p, x, v, g, gd, y)
        out[OUT_BASE_A, k] = a
        if out.shape[0] > OUT_FORCE:
            out[OUT_FORCE, k] = _force(p, a, gdd, y)
        out[OUT_BASE_V, k] = v
        out[OUT_BASE_X, k] = x
        out[OUT_BEAM_X, k] = g
        out[OUT_BEAM_V, k] = gd
        for _s in range(substeps):
            y_mid = u + (y - u) * decay_half
            y_end = u + (y - u) * decay_h
            k1x, k1v, k1g, k1d = _deriv(p, x, v, g, gd, y)
            k2x, k2v, k2g, k2d = _deriv(
                p, x + 0.5 * h * k1x, v + 0.5 * h * k1v, g + 0.5 * h * k1g, gd + 0.5 * h * k1d,
                y_mid,
            )
            k3x, k3v, k3g, k3d = _deriv(
                p, x + 0.5 * h * k2x, v + 0.5 * h * k2v, g + 0.5 * h * k2g, gd + 0.5 * h * k2d,
                y_mid,
            )
            k4x, k4v, k4g, k4d = _deriv(
                p, x + h * k3x, v + h * k3v, g + h * k3g, gd + h * k3d, y_end
            )
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            g += h / 6.0 * (k1g + 2.0 * k2g + 2.0 * k3g + k4g)
            gd += h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d)
            y = y_end
    state[X_BASE] = x
    state[XD_BASE] = v
    state[X_BEAM] = g
    state[XD_BEAM] = gd
    state[Y_AMP] = y
