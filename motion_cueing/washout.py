# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
The four adaptive washout channels of seed 2.2.2.3 (eq. 2-28 .. 2-66, Table 2.1).

Frame transformations of 2.2.2.2 are done here too, because they depend on the
platform attitude that the filters integrate: a_i = B f_c' + (0, 0, g) (eq. 2-18,
2-20) and the Euler-rate command T_E^-1 omega' (eq. 2-26, 2-27), with B and T_E
taken at the platform's current commanded angles (the filter outputs).

One state vector (``STATE_SIZE`` values, index constants below) holds the filter
states, the adaptive gains and the sensitivities. The seed writes the sensitivity
equations as second derivatives (2-33, 2-34, 2-47, 2-48, 2-59) and uses
d theta / d delta_x without saying where it comes from (2-36); here every
sensitivity is an integrated state (SEED_NOTES item 5): dX/dlambda, dXdot/dlambda,
dX/ddelta, dXdot/ddelta, dtheta/ddelta, the same for the lateral channel,
dZ/deta, dZdot/deta and dpsi/deta. The derivative function works on any leading
batch shape ``(..., STATE_SIZE)``.

Gains follow the steepest descent (2-30, 2-44, 2-57, 2-63), then the lower bound
on their rate (2-38, 2-52, 2-60, 2-66, SEED_NOTES item 12), then the gain bounds
without wind-up: a gain at a bound has zero rate outward, and :meth:`project`
puts states back inside the bounds after each integration stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.kinematics import euler_rates_from_body_rates, rotation_base_platform
from motion_cueing.params import WashoutParams

FloatArray = NDArray[np.float64]

# Longitudinal channel (surge X, pitch theta).
X, XD, THETA, LAMBDA_X, DELTA_X = 0, 1, 2, 3, 4
S_X_LAMBDA, S_XD_LAMBDA, S_X_DELTA, S_XD_DELTA, S_THETA_DELTA = 5, 6, 7, 8, 9
# Lateral channel (sway Y, roll phi).
Y, YD, PHI, LAMBDA_Y, DELTA_Y = 10, 11, 12, 13, 14
S_Y_LAMBDA, S_YD_LAMBDA, S_Y_DELTA, S_YD_DELTA, S_PHI_DELTA = 15, 16, 17, 18, 19
# Vertical channel (heave Z).
Z, ZD, ETA_Z, S_Z_ETA, S_ZD_ETA = 20, 21, 22, 23, 24
# Directional channel (yaw psi).
PSI, ETA_PSI, S_PSI_ETA = 25, 26, 27
STATE_SIZE = 28

#: State indices of the gains, in the order of ``GAIN_NAMES`` of :mod:`cueing`.
GAIN_INDEX = (LAMBDA_X, DELTA_X, LAMBDA_Y, DELTA_Y, ETA_Z, ETA_PSI)
#: State indices of the pose [x, y, z, roll, pitch, yaw].
POSE_INDEX = (X, Y, Z, PHI, THETA, PSI)


@dataclass(frozen=True)
class WashoutEvaluation:
    """
    One evaluation of the washout at a state and input (all with leading dims ...).

    ``derivative`` (..., STATE_SIZE); ``a_inertial_mps2`` (..., 3) a_i (eq. 2-20);
    ``euler_rates_input_radps`` (..., 3) [roll, pitch, yaw] rate commands (eq. 2-26);
    ``platform_acceleration_mps2`` (..., 3) [Xdd, Ydd, Zdd] (eq. 2-28, 2-42, 2-55).
    """

    derivative: FloatArray
    a_inertial_mps2: FloatArray
    euler_rates_input_radps: FloatArray
    platform_acceleration_mps2: FloatArray


def _gain_rate(rate: FloatArray, gain: FloatArray, lo: float, hi: float,
               rate_min: float) -> FloatArray:
    """Apply the gain-rate lower bound, then stop integrating outward at a bound."""
    rate = np.maximum(rate, rate_min)  # eq. 2-38 / 2-52 / 2-60 / 2-66, rate bound
    return np.where(((gain >= hi) & (rate > 0.0)) | ((gain <= lo) & (rate < 0.0)),
                    0.0, rate)


class AdaptiveWashout:
    """Derivative function of the four adaptive channels (Table 2.1 parameters)."""

    def __init__(self, washout: WashoutParams, gravity_mps2: float) -> None:
        """Keep the channel parameters and gravity (m/s^2)."""
        self.params = washout
        self.gravity_mps2 = float(gravity_mps2)
        lon, lat, ver, dirn = (washout.longitudinal, washout.lateral, washout.vertical,
                               washout.directional)
        self._lo = np.zeros(STATE_SIZE)
        self._hi = np.zeros(STATE_SIZE)
        self._lo[:], self._hi[:] = -np.inf, np.inf
        for idx, lo, hi in ((LAMBDA_X, lon.lambda_min, lon.lambda_max),
                            (DELTA_X, lon.delta_min, lon.delta_max),
                            (LAMBDA_Y, lat.lambda_min, lat.lambda_max),
                            (DELTA_Y, lat.delta_min, lat.delta_max),
                            (ETA_Z, ver.eta_min, ver.eta_max),
                            (ETA_PSI, dirn.eta_min, dirn.eta_max)):
            self._lo[idx], self._hi[idx] = lo, hi

    def initial_state(self) -> FloatArray:
        """Return the quiescent state (STATE_SIZE,): everything zero, gains at *_0."""
        y = np.zeros(STATE_SIZE)
        w = self.params
        y[LAMBDA_X], y[DELTA_X] = w.longitudinal.lambda_0, w.longitudinal.delta_0
        y[LAMBDA_Y], y[DELTA_Y] = w.lateral.lambda_0, w.lateral.delta_0
        y[ETA_Z], y[ETA_PSI] = w.vertical.eta_0, w.directional.eta_0
        return y

    def project(self, state: ArrayLike) -> FloatArray:
        """Return ``state`` with the gains clipped to their bounds (2-38 .. 2-66)."""
        return np.clip(np.asarray(state, dtype=np.float64), self._lo, self._hi)

    def derivative(self, state: ArrayLike, f_scaled_mps2: ArrayLike,
                   omega_scaled_radps: ArrayLike) -> FloatArray:
        """Return d state / dt (..., STATE_SIZE) for f_c' and omega' (..., 3)."""
        return self.evaluate(state, f_scaled_mps2, omega_scaled_radps).derivative

    def evaluate(self, state: ArrayLike, f_scaled_mps2: ArrayLike,
                 omega_scaled_radps: ArrayLike) -> WashoutEvaluation:
        """
        Evaluate the frame transformations and all four channels at one state.

        ``state`` (..., STATE_SIZE); ``f_scaled_mps2`` f_c' (..., 3) body FRD;
        ``omega_scaled_radps`` omega' (..., 3). Shapes broadcast.
        """
        s = np.asarray(state, dtype=np.float64)
        f = np.asarray(f_scaled_mps2, dtype=np.float64)
        w = np.asarray(omega_scaled_radps, dtype=np.float64)
        g = self.gravity_mps2
        lon, lat, ver, dirn = (self.params.longitudinal, self.params.lateral,
                               self.params.vertical, self.params.directional)

        phi, theta, psi = s[..., PHI], s[..., THETA], s[..., PSI]
        b_mat = rotation_base_platform(phi, theta, psi)  # eq. 2-17
        a_i = np.einsum('...ij,...j->...i', b_mat, f)  # eq. 2-18
        a_i[..., 2] += g  # eq. 2-20 (g_i = (0, 0, g) in SI)
        rates = euler_rates_from_body_rates(w, phi, theta)  # eq. 2-26, 2-27
        a_x, a_y, a_z = a_i[..., 0], a_i[..., 1], a_i[..., 2]
        phi_a, theta_a, psi_a = rates[..., 0], rates[..., 1], rates[..., 2]
        fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
        cf, sf = np.cos(phi), np.sin(phi)
        ct, st = np.cos(theta), np.sin(theta)
        cp, sp = np.cos(psi), np.sin(psi)

        # ---- longitudinal, eq. 2-28 .. 2-38
        x, xd = s[..., X], s[..., XD]
        lam, dlt = s[..., LAMBDA_X], s[..., DELTA_X]
        xdd = lam * a_x - lon.d * xd - lon.e * x  # eq. 2-28
        thd = lon.gamma * a_x + dlt * theta_a  # eq. 2-28
        dax_dtheta = -st * cp * fx + ct * cp * sf * fy + ct * cp * cf * fz  # eq. 2-37
        dax_ddelta = dax_dtheta * s[..., S_THETA_DELTA]  # eq. 2-36
        xdd_lam = a_x - lon.d * s[..., S_XD_LAMBDA] - lon.e * s[..., S_X_LAMBDA]  # eq. 2-33
        xdd_dlt = (lam * dax_ddelta - lon.d * s[..., S_XD_DELTA]
                   - lon.e * s[..., S_X_DELTA])  # eq. 2-34
        thd_dlt = lon.gamma * dax_ddelta + theta_a  # eq. 2-35
        dj_dlam = ((xdd - a_x) * xdd_lam + lon.b * x * s[..., S_X_LAMBDA]
                   + lon.c * xd * s[..., S_XD_LAMBDA])  # eq. 2-31
        dj_ddlt = ((a_x - xdd) * (dax_ddelta - xdd_dlt)
                   - lon.w * (theta_a - thd) * thd_dlt
                   + lon.b * x * s[..., S_X_DELTA] + lon.c * xd * s[..., S_XD_DELTA])  # 2-32
        lam_rate = -lon.k_lambda * dj_dlam + lon.ki_lambda * (lon.lambda_0 - lam)  # 2-30
        dlt_rate = -lon.k_delta * dj_ddlt + lon.ki_delta * (lon.delta_0 - dlt)  # 2-30
        lam_rate = _gain_rate(lam_rate, lam, lon.lambda_min, lon.lambda_max,
                              lon.lambda_rate_min)
        dlt_rate = _gain_rate(dlt_rate, dlt, lon.delta_min, lon.delta_max, lon.delta_rate_min)

        # ---- lateral, eq. 2-42 .. 2-52
        yy, yd = s[..., Y], s[..., YD]
        lam_y, dlt_y = s[..., LAMBDA_Y], s[..., DELTA_Y]
        ydd = lam_y * a_y - lat.d * yd - lat.e * yy  # eq. 2-42
        phd = -lat.gamma * a_y + dlt_y * phi_a  # eq. 2-42
        # d a_i,y / d phi from row 2 of B (eq. 2-17). The seed's eq. 2-51 has the sign
        # of the f_y term flipped and drops cos(phi) on the f_z term (SEED_NOTES item 4).
        day_dphi = (cf * st * sp - sf * cp) * fy - (sf * st * sp + cf * cp) * fz
        day_ddelta = day_dphi * s[..., S_PHI_DELTA]  # eq. 2-50
        ydd_lam = a_y - lat.d * s[..., S_YD_LAMBDA] - lat.e * s[..., S_Y_LAMBDA]  # eq. 2-47
        ydd_dlt = (lam_y * day_ddelta - lat.d * s[..., S_YD_DELTA]
                   - lat.e * s[..., S_Y_DELTA])  # eq. 2-48
        phd_dlt = -lat.gamma * day_ddelta + phi_a  # eq. 2-49
        dj_dlam_y = ((ydd - a_y) * ydd_lam + lat.b * yy * s[..., S_Y_LAMBDA]
                     + lat.c * yd * s[..., S_YD_LAMBDA])  # eq. 2-45
        dj_ddlt_y = ((a_y - ydd) * (day_ddelta - ydd_dlt)
                     - lat.w * (phi_a - phd) * phd_dlt
                     + lat.b * yy * s[..., S_Y_DELTA] + lat.c * yd * s[..., S_YD_DELTA])  # 2-46
        lam_y_rate = -lat.k_lambda * dj_dlam_y + lat.ki_lambda * (lat.lambda_0 - lam_y)  # 2-44
        dlt_y_rate = -lat.k_delta * dj_ddlt_y + lat.ki_delta * (lat.delta_0 - dlt_y)  # 2-44
        lam_y_rate = _gain_rate(lam_y_rate, lam_y, lat.lambda_min, lat.lambda_max,
                                lat.lambda_rate_min)
        dlt_y_rate = _gain_rate(dlt_y_rate, dlt_y, lat.delta_min, lat.delta_max,
                                lat.delta_rate_min)

        # ---- vertical, eq. 2-55 .. 2-60
        zz, zd, eta_z = s[..., Z], s[..., ZD], s[..., ETA_Z]
        zdd = eta_z * a_z - ver.d * zd - ver.e * zz  # eq. 2-55
        zdd_eta = a_z - ver.d * s[..., S_ZD_ETA] - ver.e * s[..., S_Z_ETA]  # eq. 2-59
        dj_deta_z = ((zdd - a_z) * zdd_eta + ver.b * zz * s[..., S_Z_ETA]
                     + ver.c * zd * s[..., S_ZD_ETA])  # eq. 2-58
        eta_z_rate = -ver.k_eta * dj_deta_z + ver.ki_eta * (ver.eta_0 - eta_z)  # eq. 2-57
        eta_z_rate = _gain_rate(eta_z_rate, eta_z, ver.eta_min, ver.eta_max, ver.eta_rate_min)

        # ---- directional, eq. 2-61 .. 2-66
        eta_p = s[..., ETA_PSI]
        psd = eta_p * psi_a - dirn.e * psi  # eq. 2-61
        psd_eta = psi_a - dirn.e * s[..., S_PSI_ETA]  # eq. 2-65
        dj_deta_p = (psd - psi_a) * psd_eta + dirn.b * psi * s[..., S_PSI_ETA]  # eq. 2-64
        eta_p_rate = -dirn.k_eta * dj_deta_p + dirn.ki_eta * (dirn.eta_0 - eta_p)  # eq. 2-63
        eta_p_rate = _gain_rate(eta_p_rate, eta_p, dirn.eta_min, dirn.eta_max,
                                dirn.eta_rate_min)

        comps: list[FloatArray] = [xd] * STATE_SIZE
        comps[X], comps[XD], comps[THETA] = xd, xdd, thd
        comps[LAMBDA_X], comps[DELTA_X] = lam_rate, dlt_rate
        comps[S_X_LAMBDA], comps[S_XD_LAMBDA] = s[..., S_XD_LAMBDA], xdd_lam
        comps[S_X_DELTA], comps[S_XD_DELTA] = s[..., S_XD_DELTA], xdd_dlt
        comps[S_THETA_DELTA] = thd_dlt
        comps[Y], comps[YD], comps[PHI] = yd, ydd, phd
        comps[LAMBDA_Y], comps[DELTA_Y] = lam_y_rate, dlt_y_rate
        comps[S_Y_LAMBDA], comps[S_YD_LAMBDA] = s[..., S_YD_LAMBDA], ydd_lam
        comps[S_Y_DELTA], comps[S_YD_DELTA] = s[..., S_YD_DELTA], ydd_dlt
        comps[S_PHI_DELTA] = phd_dlt
        comps[Z], comps[ZD], comps[ETA_Z] = zd, zdd, eta_z_rate
        comps[S_Z_ETA], comps[S_ZD_ETA] = s[..., S_ZD_ETA], zdd_eta
        comps[PSI], comps[ETA_PSI], comps[S_PSI_ETA] = psd, eta_p_rate, psd_eta
        deriv = np.stack(np.broadcast_arrays(*comps), axis=-1)
        accel = np.stack(np.broadcast_arrays(xdd, ydd, zdd), axis=-1)
        return WashoutEvaluation(derivative=deriv, a_inertial_mps2=a_i,
                                 euler_rates_input_radps=rates,
                                 platform_acceleration_mps2=accel)


def pose_from_state(state: ArrayLike) -> FloatArray:
    """Return the pose command [x, y, z, roll, pitch, yaw] (..., 6) of a state."""
    return np.asarray(state, dtype=np.float64)[..., list(POSE_INDEX)]


def gains_from_state(state: ArrayLike) -> FloatArray:
    """Return the gains [lambda_x, delta_x, lambda_y, delta_y, eta_z, eta_psi] (..., 6)."""
    return np.asarray(state, dtype=np.float64)[..., list(GAIN_INDEX)]
