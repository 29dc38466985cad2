# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
The model-predictive cueing's prediction model and its condensed quadratic program.

Built once per control period ``h`` from the parameters (:class:`CondensedProblem`);
:mod:`motion_cueing.model.mpc` fills in the parts that change every step. Notation and
choices (docs/mpc.md, "Formulation"):

- **Platform**, per DOF of the command pose c = [x, y, z, roll, pitch, yaw]: a double
  integrator c'' = u with u constant over each move block; with ``mpc.actuator_lag``
  the achieved pose pa follows the first-order actuator model of eq. 2-73 per DOF,
  pa' = w_b (c - pa), and the pilot feels pa. State x = [c, c', pa, z] (33,).
- **Perceived-body kinematics** K = [P, V, Acc] (18,) of pa: ``K = Kx x + Ku u``.
- **Simulator pilot's input**, linearised about the level pose (``L``): s_f = a +
  (g theta, -g phi, 0) + alpha x r_head, s_w = the Euler rates; plus a known correction
  d (:func:`motion_cueing.model.linearisation.signal_correction`), evaluated per block
  along the previous plan, so that only the linear term of the cost changes with it.
- **Perception** z: the otolith and canal transfer functions of
  :mod:`motion_cueing.model.vestibular_models`, one balanced state-space block per
  channel; perceived y = C z, on the change from the 1 g rest.
- **Airplane pilot** (the reference): the same perception models driven by the
  airplane's input deviation w, which over the horizon decays with
  ``mpc.force_decay_s`` / ``mpc.rate_decay_s`` (the future input is unknown).
- Exact zero-order-hold discretisation (``expm``: the canal's 200 rad/s pole is stiff).

QP variables: U (6 nb,), index ``d * nb + b`` (DOF d, block b). Cost: per horizon step
the perceived error in threshold units, position and velocity penalties; per block the
acceleration and its change; terminal position and velocity (washout to the null
pose). Scaled so that the Hessian's largest diagonal is 1 (OSQP converges in far fewer
iterations). Constraint rows: the box on U (6 nb), the rates at every block end (6 nb;
the roll and pitch rows also carry the tilt-rate bound), the six leg extensions at
every block end (6 nb) with a fixed sparsity pattern whose values change every step.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray
import scipy.linalg as sla
import scipy.signal as ssig
import scipy.sparse as sp

from motion_cueing.model.params import MotionCueingParams, MPCParams, PerceptionParams
from motion_cueing.model.vestibular_models import channel_tfs

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Slices of the state x: command pose, its rate, achieved pose (with actuator lag).
C, CV, PA = slice(0, 6), slice(6, 12), slice(12, 18)


class MPCSetupError(ValueError):
    """The MPC cannot be built with these parameters (horizon shorter than the blocks)."""


def perception_state_space(p: PerceptionParams) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return (A, B, C) of the six channel models, block diagonal, each block balanced.

    Strictly proper (the models have no direct term). ``tf2ss``'s companion form is
    badly scaled for tau_s = 0.005 s; a diagonal similarity (``matrix_balance``) fixes it.
    """
    a_blocks, b_blocks, c_blocks = [], [], []
    for num, den in channel_tfs(p):
        a, b, c, d = (np.asarray(m, dtype=np.float64) for m in ssig.tf2ss(num, den))
        if not np.allclose(d, 0.0):
            raise MPCSetupError('the perception models must be strictly proper')
        _, (scale, _perm) = sla.matrix_balance(a, permute=False, separate=True)
        a_blocks.append((a * scale[None, :]) / scale[:, None])
        b_blocks.append(b / scale[:, None])
        c_blocks.append(c * scale[None, :])
    return (sla.block_diag(*a_blocks), sla.block_diag(*b_blocks),
            sla.block_diag(*c_blocks))


def zero_order_hold(a: FloatArray, b: FloatArray, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """Return (Phi, Gamma): x+ = Phi x + Gamma u for u held over ``dt_s``."""
    n, m = b.shape
    em = np.zeros((n + m, n + m))
    em[:n, :n] = a * dt_s
    em[:n, n:] = b * dt_s
    e = sla.expm(em)
    return e[:n, :n], e[:n, n:]


def first_order_hold(a: FloatArray, b: FloatArray, dt_s: float
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return (Phi, G0, G1): x+ = Phi x + G0 u_k + G1 u_k+1 for u linear over ``dt_s``."""
    n, m = b.shape
    em = np.zeros((n + 2 * m, n + 2 * m))
    em[:n, :n] = a * dt_s
    em[:n, n:n + m] = b * dt_s
    em[n:n + m, n + m:] = np.eye(m)
    e = sla.expm(em)
    phi, gamma, ramp = e[:n, :n], e[:n, n:n + m], e[:n, n + m:]
    return phi, gamma - ramp, ramp


def block_steps(n_steps: int, n_blocks: int, single: int) -> IntArray:
    """Return the block lengths in steps (n_blocks,), summing to ``n_steps``.

    ``single`` blocks of one step, then lengths growing geometrically (rounded, >= 1).
    """
    if n_steps < n_blocks:
        raise MPCSetupError(f'the horizon has {n_steps} steps, fewer than the {n_blocks} '
                            'blocks (lengthen mpc.horizon_s or use fewer mpc.blocks)')
    rest_n, rest_b = n_steps - single, n_blocks - single
    if rest_b == 0:
        if rest_n != 0:
            raise MPCSetupError('mpc.single_step_blocks = mpc.blocks needs a horizon of '
                                'exactly that many steps')
        return np.ones(n_blocks, dtype=np.int64)
    lo, hi = 1.0, 10.0
    powers = np.arange(1, rest_b + 1)
    for _ in range(60):  # the ratio whose rounded lengths just reach the horizon
        ratio = 0.5 * (lo + hi)
        total = np.maximum(1, np.round(ratio ** powers)).sum()
        lo, hi = (ratio, hi) if total < rest_n else (lo, ratio)
    steps = np.maximum(1, np.round(hi ** powers)).astype(np.int64)
    steps[-1] += rest_n - int(steps.sum())
    while steps[-1] < 1:  # rounding overshoot: take it from the longest others
        k = int(np.argmax(steps[:-1]))
        steps[k] -= 1
        steps[-1] += 1
    out = np.concatenate([np.ones(single, dtype=np.int64), np.sort(steps)])
    assert int(out.sum()) == n_steps and np.all(out >= 1)
    return out


@dataclass(frozen=True)
class Discretised:
    """The augmented system over one step: x+ = Phi x + Gu u + Gd d."""

    phi: FloatArray
    gu: FloatArray
    gd: FloatArray


class CondensedProblem:
    """The prediction model, cost and constraint matrices for a control period ``h``."""

    def __init__(self, params: MotionCueingParams, h_s: float) -> None:
        """Build everything that does not change between steps (0.1 .. 1 s)."""
        if params.mpc is None:
            raise MPCSetupError('mpc.* parameters are missing')
        m: MPCParams = params.mpc
        self.mpc = m
        self.h = h = float(h_s)
        self.g = g = float(params.gravity_mps2)
        pp = params.perception
        self.head_m = np.array(pp.head_position_m, dtype=np.float64)
        self.threshold = np.concatenate([pp.specific_force_threshold_mps2,
                                         pp.rate_threshold_radps])
        self.tilt_rate_max = (np.asarray(pp.rate_threshold_radps[:2], dtype=np.float64)
                              - m.tilt_rate_margin_radps)
        if np.any(self.tilt_rate_max <= 0.0):
            raise MPCSetupError('mpc.tilt_rate_margin_radps must be below the roll and '
                                'pitch rate thresholds')
        self.stroke_m = params.platform.usable_stroke_m - m.stroke_margin_m
        if self.stroke_m <= 0.0:
            raise MPCSetupError('mpc.stroke_margin_m must be below platform.usable_stroke_m')
        self.velocity_max = m.velocity_max
        self.acceleration_max = m.acceleration_max

        # ------------------------------------------------------ continuous model
        af, bf, cf = perception_state_space(pp)
        self.af, self.bf, self.cf = af, bf, cf
        nz = af.shape[0]
        self.lag = lag = bool(m.actuator_lag)
        wb = float(params.platform.actuator_bandwidth_radps)
        nk = 18 if lag else 12
        self.nz, self.nx = nz, nk + nz
        nx = self.nx
        self.z = slice(nk, nx)
        eye = np.eye(6)
        kx = np.zeros((18, nx))  # K = [P, V, Acc] of the perceived (achieved) pose
        ku = np.zeros((18, 6))
        if lag:
            kx[0:6, PA] = eye
            kx[6:12, C], kx[6:12, PA] = wb * eye, -wb * eye
            kx[12:18, CV], kx[12:18, C], kx[12:18, PA] = wb * eye, -wb * wb * eye, wb * wb * eye
        else:
            kx[0:6, C] = eye
            kx[6:12, CV] = eye
            ku[12:18, :] = eye
        self.kx, self.ku = kx, ku
        lin = np.zeros((6, 18))  # s = L K (+ d)
        lin[0:3, 12:15] = np.eye(3)
        lin[0, 4] = g  # + g theta
        lin[1, 3] = -g  # - g phi
        rx, ry, rz = self.head_m
        lin[0:3, 15:18] = np.array([[0.0, rz, -ry], [-rz, 0.0, rx], [ry, -rx, 0.0]])  # alpha x r
        lin[3:6, 9:12] = np.eye(3)  # Euler rates
        self.linear = lin
        a = np.zeros((nx, nx))
        a[C, CV] = eye
        if lag:
            a[PA, C], a[PA, PA] = wb * eye, -wb * eye
        a[self.z, :] += bf @ lin @ kx
        a[self.z, self.z] += af
        bu = np.zeros((nx, 6))
        bu[CV, :] = eye
        bu[self.z, :] = bf @ lin @ ku
        bd = np.zeros((nx, 6))
        bd[self.z, :] = bf
        self.a_c, self.b_c = a, np.hstack([bu, bd])
        self.step_h = self.discretise(h)
        ad, bud, bdd = self.step_h.phi, self.step_h.gu, self.step_h.gd

        # Airplane pilot: z_air and the input deviation w, decaying over the horizon.
        decay = np.array([1.0 / m.force_decay_s] * 3 + [1.0 / m.rate_decay_s] * 3)
        aa = np.zeros((nz + 6, nz + 6))
        aa[:nz, :nz], aa[:nz, nz:], aa[nz:, nz:] = af, bf, -np.diag(decay)
        air_step = sla.expm(aa * h)

        # ------------------------------------------------------ horizon, blocks
        n_steps = int(round(m.horizon_s / h))
        steps = block_steps(n_steps, int(m.blocks), int(m.single_step_blocks))
        nb = steps.size
        nu = 6 * nb
        self.n_steps, self.nb, self.nu = n_steps, nb, nu
        self.block_steps = steps
        self.block_end = np.cumsum(steps)  # step index of each block end
        self.t_ends = self.block_end * h
        block_of = np.repeat(np.arange(nb), steps)
        dof_cols = np.arange(6) * nb

        # x_k as affine in [x0, U, D] (D like U: channel c, block b at c * nb + b).
        nin = nx + 2 * nu
        xk = np.zeros((n_steps + 1, nx, nin))
        xk[0, :, :nx] = np.eye(nx)
        for k in range(n_steps):
            b = block_of[k]
            nxt = ad @ xk[k]
            nxt[:, nx + dof_cols + b] += bud
            nxt[:, nx + nu + dof_cols + b] += bdd
            xk[k + 1] = nxt
        ends = xk[self.block_end]
        # Kinematics at each block's middle step (where its correction is evaluated).
        mids = np.concatenate([[0], self.block_end[:-1]]) + (steps - 1) // 2
        kmid = np.einsum('ij,njk->nik', kx, xk[mids])
        for b in range(nb):
            kmid[b][:, nx + dof_cols + b] += ku
        self.kmid_x = np.ascontiguousarray(kmid[:, :, :nx])
        self.kmid_u = np.ascontiguousarray(kmid[:, :, nx:nx + nu])
        xa = np.zeros((n_steps + 1, nz + 6, nz + 6))
        xa[0] = np.eye(nz + 6)
        for k in range(n_steps):
            xa[k + 1] = air_step @ xa[k]

        # ------------------------------------------------------ cost
        # Rows of weighted residuals r = Sx [x0, U, D] + Sa xa0 + Sp u_prev.
        sx, sa, sp_ = [], [], []
        zero_a, zero_p = np.zeros((6, nz + 6)), np.zeros((6, 6))
        w_y = np.sqrt(m.perceived_weight * h) / self.threshold
        w_p, w_v = np.sqrt(m.position_weight * h), np.sqrt(m.velocity_weight * h)
        for k in range(1, n_steps + 1):
            sx.append(w_y[:, None] * (cf @ xk[k][self.z, :]))
            sa.append(-w_y[:, None] * (cf @ xa[k][:nz, :]))
            sp_.append(zero_p)
            sx += [w_p[:, None] * xk[k][C, :], w_v[:, None] * xk[k][CV, :]]
            sa += [zero_a, zero_a]
            sp_ += [zero_p, zero_p]
        w_move = np.sqrt(m.move_weight)
        for b in range(nb):
            r = np.zeros((6, nin))
            r[np.arange(6), nx + dof_cols + b] = np.sqrt(m.acceleration_weight * steps[b] * h)
            sx.append(r)
            sa.append(zero_a)
            sp_.append(zero_p)
            r = np.zeros((6, nin))
            r[np.arange(6), nx + dof_cols + b] = w_move
            rp = zero_p
            if b > 0:
                r[np.arange(6), nx + dof_cols + b - 1] = -w_move
            else:
                rp = -np.diag(w_move)  # the change from the move applied last
            sx.append(r)
            sa.append(zero_a)
            sp_.append(rp)
        sx += [np.sqrt(m.terminal_position_weight)[:, None] * xk[n_steps][C, :],
               np.sqrt(m.terminal_velocity_weight)[:, None] * xk[n_steps][CV, :]]
        sa += [zero_a, zero_a]
        sp_ += [zero_p, zero_p]
        s_x, s_a, s_p = np.vstack(sx), np.vstack(sa), np.vstack(sp_)
        s_u = s_x[:, nx:nx + nu]
        hessian = 2.0 * s_u.T @ s_u
        self.cost_scale = cs = 1.0 / float(np.max(np.diag(hessian)))
        # q = Gx x0 + Ga xa0 + Gd D + Gp u_prev
        self.g_x = cs * 2.0 * s_u.T @ s_x[:, :nx]
        self.g_d = cs * 2.0 * s_u.T @ s_x[:, nx + nu:]
        self.g_a = cs * 2.0 * s_u.T @ s_a
        self.g_p = cs * 2.0 * s_u.T @ s_p
        self.p_upper = sp.triu(sp.csc_matrix(cs * hessian)).tocsc()

        # ------------------------------------------------------ constraints
        self.pose_x = np.ascontiguousarray(ends[:, C, :nx])  # (nb, 6, nx) command pose
        self.pose_u = np.ascontiguousarray(ends[:, C, nx:nx + nu])  # (nb, 6, nu)
        self.rate_x = np.ascontiguousarray(ends[:, CV, :nx])
        rate_u = ends[:, CV, nx:nx + nu]
        theta = self.pose_u[:, 0, 0:nb]  # pose coefficient of u[d, b]: the same for every d
        self.box = np.repeat(self.acceleration_max, nb)
        self.row_rate, self.row_leg = nu, 2 * nu
        self.n_rows = 3 * nu
        rate_rows = sp.csc_matrix(rate_u.reshape(nb * 6, nu))  # row j * 6 + d
        pattern = np.zeros((nb * 6, nu), dtype=bool)  # leg row j * 6 + i: every u[d, b<=j]
        for j in range(nb):
            cols = (dof_cols[:, None] + np.arange(j + 1)[None, :]).ravel()
            pattern[j * 6:(j + 1) * 6, cols] = True
        rr, cc = np.nonzero(pattern)
        leg_rows = sp.csc_matrix((np.ones(rr.size), (rr, cc)), shape=pattern.shape)
        a_full = sp.vstack([sp.eye(nu, format='csc'), rate_rows, leg_rows]).tocsc()
        a_full.sort_indices()
        self.a_matrix = a_full
        col_of = np.repeat(np.arange(nu), np.diff(a_full.indptr))
        row_of = a_full.indices
        is_leg = row_of >= self.row_leg
        self.leg_data = np.flatnonzero(is_leg)  # where the leg values go in A.data
        leg_row = row_of[is_leg] - self.row_leg
        leg_col = col_of[is_leg]
        self.leg_j, self.leg_i = leg_row // 6, leg_row % 6
        self.leg_d = leg_col // nb
        self.leg_theta = theta[self.leg_j, leg_col % nb]

        # Shift: new block b covers old time [h + T_b, h + T_b + tau_b]; the average of
        # the old piecewise-constant plan there (the last period of the horizon: zero).
        starts = np.concatenate([[0], self.block_end[:-1]])
        shift = np.zeros((nb, nb))
        for b in range(nb):
            for k in range(starts[b] + 1, starts[b] + 1 + steps[b]):
                if k < n_steps:
                    shift[b, block_of[k]] += 1.0 / steps[b]
        self.shift = shift
        # The airplane's rates at the block ends for the tilt-rate bound: measured at
        # the first block end (the new sample's time), decaying from there.
        self.rate_decay = (np.exp(-(self.t_ends - h) / m.rate_decay_s) if math.isfinite(
            m.rate_decay_s) else np.ones(nb))

    def discretise(self, dt_s: float) -> Discretised:
        """Return the augmented system held over ``dt_s`` (exact zero-order hold)."""
        phi, gamma = zero_order_hold(self.a_c, self.b_c, dt_s)
        return Discretised(phi=phi, gu=np.ascontiguousarray(gamma[:, :6]),
                           gd=np.ascontiguousarray(gamma[:, 6:]))

    def shifted(self, plan: FloatArray) -> FloatArray:
        """Return the plan (nu,) moved on by one step (warm start, failure, linearisation)."""
        return (plan.reshape(6, self.nb) @ self.shift.T).ravel()


__all__ = ['CondensedProblem', 'Discretised', 'MPCSetupError', 'block_steps',
           'first_order_hold', 'perception_state_space', 'zero_order_hold']
