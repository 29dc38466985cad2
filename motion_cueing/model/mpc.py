# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
Model-predictive motion cueing (``cueing.algorithm: mpc``), the third algorithm.

Beside the seed's filters (2.2.2.3): instead of filtering the input, each control step
plans the platform's motion over a horizon by a quadratic program (OSQP), so that what
the simulator pilot *perceives* (the otolith and canal models of seed 4.1, linear,
inside the prediction model) follows what the airplane pilot perceives, with every
actuator inside the usable stroke (eq. 2-69/2-70 linearised about the previous plan,
re-linearised every step), rate and acceleration bounds, and the tilt rate below the
rotation threshold. The problem's matrices are in :mod:`motion_cueing.model.mpc_problem`
(built once); here is what happens at every step (docs/mpc.md):

1. the airplane pilot's perception advances to the new sample (first-order hold, as
   :class:`motion_cueing.perception.vestibular.VestibularFilter`);
2. the previous plan, shifted by one step, is the warm start and the trajectory about
   which the legs and the cab signals are linearised (numba kernels of
   :mod:`motion_cueing.model.linearisation`);
3. q, the bounds and the leg rows' values are written into OSQP (``update``), which is
   warm-started from the shifted plan and the previous duals and solved;
4. the first block's acceleration drives the internal model over the step (the exact
   cab signals along the way); its command pose is the step's output.

A solve that fails (status other than solved, or "solved inaccurate" with a primal
residual above ``mpc.accept_primal_residual``, or out of ``mpc.time_budget_s``) is
replaced by the shifted previous plan: the command goes on as planned, without a jump,
and the failure is counted. The plan is a whole horizon ending at rest in the null
pose, so it stays usable for about ``mpc.failure_limit_s``; after that many failures in
a row :attr:`MPCCueing.fallback_due` tells the pipeline to fall back
(:class:`motion_cueing.model.cueing.CueingPipeline`).

Input: the airplane pilot's specific force (body FRD, m/s^2) and body rates (rad/s).
Steps longer than 1.5 control periods are split into whole periods (input interpolated
or held as ``input_hold`` says); a step that is not a whole period drives the internal
model over its real length (the matrices of that length are computed once and cached);
a step shorter than half a period (input arriving in a burst) solves no QP: the move
applied last goes on over it.
Deterministic: without a time budget the same inputs give the same commands to the
last bit.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import signal
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
import osqp

from motion_cueing.model import linearisation as lz
from motion_cueing.model.mpc_problem import (C, CondensedProblem, CV, Discretised,
                                             first_order_hold)
from motion_cueing.model.params import MotionCueingParams

FloatArray = NDArray[np.float64]
_Hold = tuple[FloatArray, FloatArray, FloatArray]  # (Phi, G0, G1) of a first-order hold

#: OSQP status values (osqp 1.x ``info.status_val``); SOLVER_ERROR: OSQP raised.
SOLVED, SOLVED_INACCURATE, INTERRUPTED = 1, 2, 10
SOLVER_ERROR = -100
#: Status of a step shorter than half a control period: no QP, the move goes on.
HELD = 0
#: OSQP settings that are not parameters: adaptive rho at a fixed iteration interval
#: (OSQP's default, interval 0, adapts by measured time: not reproducible), termination
#: checked every 5 iterations, no polishing.
ADAPTIVE_RHO_INTERVAL = 25
CHECK_TERMINATION = 5
#: OSQP's own "no time limit" (its default; 0 is rejected).
NO_TIME_LIMIT_S = 1e10
#: Cached discretisations of steps that are not a whole control period.
_CACHE_SIZE = 64


def _pass_on_interrupt(status: int) -> None:
    """Raise a SIGINT again that OSQP caught during its solve.

    OSQP handles a SIGINT that arrives while it iterates (it stops, prints "Solver
    interrupted" and returns the status "interrupted"), so the process's own handler
    (the shared Ctrl-C handling of the console scripts) would never see that Ctrl-C.
    """
    if status == INTERRUPTED:
        signal.raise_signal(signal.SIGINT)


@dataclass(frozen=True)
class MPCStep:
    """What one control step did.

    ``pose`` (6,) command pose [x, y, z, roll, pitch, yaw], m and rad, motion_base_ned;
    ``rate`` (6,) its rate; ``acceleration`` (6,) the applied block acceleration
    (m/s^2, rad/s^2 of the Euler angles); ``solved``: the QP's plan was used (False:
    the shifted previous plan); ``status``: OSQP's status value; ``iterations``.
    """

    pose: FloatArray
    rate: FloatArray
    acceleration: FloatArray
    solved: bool
    status: int
    iterations: int


class MPCCueing:
    """The model-predictive controller at a fixed control period ``dt_s``."""

    def __init__(self, params: MotionCueingParams, dt_s: float) -> None:
        """Build the problem and the solver (0.1 .. 1 s); compile the kernels now."""
        self.params = params
        self.problem = pb = CondensedProblem(params, dt_s)
        self.h = pb.h
        m = pb.mpc
        self._rest = np.array([0.0, 0.0, -params.gravity_mps2, 0.0, 0.0, 0.0])
        self._first_order = params.input_hold == 'first_order'
        geo = params.platform
        self._geometry = (np.array(geo.upper_joints_platform_m),
                          np.array(geo.lower_joints_base_m), float(geo.neutral_length_m))
        self._head = np.array(pb.head_m)
        self._ax = pb.a_matrix.data.copy()
        self._air_h = first_order_hold(pb.af, pb.bf, pb.h)
        self._cache: dict[int, tuple[Discretised, _Hold]] = {}
        self.failure_limit_steps = max(1, math.ceil(m.failure_limit_s / pb.h - 1e-9))
        self._accept_res = float(m.accept_primal_residual)
        self.solver = osqp.OSQP()
        lo, hi = self._bounds_template()
        budget = float(m.time_budget_s)
        self.solver.setup(pb.p_upper, np.zeros(pb.nu), pb.a_matrix, lo, hi, verbose=False,
                          eps_abs=float(m.eps_abs), eps_rel=float(m.eps_rel),
                          max_iter=int(m.max_iterations),
                          time_limit=budget if budget > 0.0 else NO_TIME_LIMIT_S,
                          warm_starting=True, polishing=False, adaptive_rho=True,
                          adaptive_rho_interval=ADAPTIVE_RHO_INTERVAL,
                          check_termination=CHECK_TERMINATION)
        self._lo, self._hi = lo, hi
        nb = pb.nb
        self._ext = np.empty((nb, 6))
        self._jac = np.empty((nb, 6, 6))
        self._corr = np.empty((nb, 6))
        self._corr0 = np.empty((1, 6))
        self._v_max = np.tile(pb.velocity_max, (nb, 1))
        self.failures = 0
        self.steps = 0
        self.held_steps = 0
        self.last_iterations = 0
        self.last_status = 0
        self.last_solve_s = 0.0
        lz.warm_up()
        self.reset()

    # ------------------------------------------------------------------ state

    def _bounds_template(self) -> tuple[FloatArray, FloatArray]:
        pb = self.problem
        lo, hi = np.full(pb.n_rows, -1e3), np.full(pb.n_rows, 1e3)
        lo[:pb.nu], hi[:pb.nu] = -pb.box, pb.box
        return lo, hi

    def reset(self) -> None:
        """Return to the quiescent state: null pose at rest, pilots adapted to 1 g."""
        self.engage(np.zeros(6), np.zeros(6))

    def engage(self, pose: ArrayLike, velocity: ArrayLike | None = None) -> None:
        """Start from ``pose`` (6,) moving at ``velocity`` (6,), no acceleration.

        The simulator pilot's perception starts adapted to the cab signals there; the
        airplane pilot's starts adapted to the next input; no plan, no failures.
        """
        pb = self.problem
        c = np.asarray(pose, dtype=np.float64).reshape(6)
        v = np.zeros(6) if velocity is None else np.asarray(velocity, dtype=np.float64)
        v = v.reshape(6)
        x = np.zeros(pb.nx)
        x[C], x[CV] = c, v
        if pb.lag:
            x[12:18] = c
        kin = np.concatenate([c, v, np.zeros(6)])[None, :]
        s = np.empty((1, 6))
        lz.cab_signals(kin, self._head, pb.g, s)
        x[pb.z] = -np.linalg.solve(pb.af, pb.bf @ s[0])  # perception in steady state
        self.x = x
        self._air: FloatArray | None = None
        self._w_last: FloatArray | None = None
        self.plan = np.zeros(pb.nu)
        self._duals: FloatArray | None = None
        self.u_prev = np.zeros(6)
        self.failure_streak = 0

    @property
    def fallback_due(self) -> bool:
        """Whether the solver has failed ``mpc.failure_limit_s`` long in a row."""
        return self.failure_streak >= self.failure_limit_steps

    @property
    def command_pose(self) -> FloatArray:
        """Return the current command pose (6,)."""
        return self.x[C].copy()

    @property
    def command_rate(self) -> FloatArray:
        """Return the current command pose rate (6,)."""
        return self.x[CV].copy()

    @property
    def state(self) -> FloatArray:
        """Return a copy of the internal model's state vector: platform, actuators, pilot."""
        return self.x.copy()

    def airplane_perceived(self) -> FloatArray | None:
        """Return the airplane pilot's perceived channels (6,) as the MPC sees them."""
        return None if self._air is None else self._rest + self.problem.cf @ self._air

    def simulator_perceived(self) -> FloatArray:
        """Return the simulator pilot's perceived channels (6,) of the internal model."""
        return self._rest + self.problem.cf @ self.x[self.problem.z]

    # ------------------------------------------------------------------ stepping

    def _discretised(self, dt_s: float) -> tuple[Discretised, _Hold]:
        """Return the plant and airplane-filter matrices of a step of ``dt_s``."""
        key = int(round(dt_s * 1e9))
        if key == int(round(self.h * 1e9)):
            return self.problem.step_h, self._air_h
        hit = self._cache.get(key)
        if hit is None:
            hit = (self.problem.discretise(dt_s),
                   first_order_hold(self.problem.af, self.problem.bf, dt_s))
            if len(self._cache) >= _CACHE_SIZE:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def step(self, f_pilot_body_mps2: ArrayLike, omega_body_radps: ArrayLike,
             dt_s: float) -> MPCStep:
        """
        Advance by ``dt_s`` to the new airplane sample and return the command.

        ``f_pilot_body_mps2`` (3,): the airplane pilot's specific force, body FRD;
        ``omega_body_radps`` (3,): the airplane's body rates. The first sample after
        :meth:`reset` or :meth:`engage` starts the airplane pilot adapted to it.
        """
        w = np.concatenate([np.asarray(f_pilot_body_mps2, dtype=np.float64).reshape(3),
                            np.asarray(omega_body_radps, dtype=np.float64).reshape(3)])
        w = (w - self._rest) * self.problem.mpc.reference_scale
        if self._w_last is not None and dt_s < 0.5 * self.h:
            return self._hold_step(w, dt_s)
        n_sub = max(1, int(round(dt_s / self.h))) if dt_s > 1.5 * self.h else 1
        w_from = w if self._w_last is None else self._w_last
        out: MPCStep | None = None
        for j in range(1, n_sub + 1):
            wj = w_from + (j / n_sub) * (w - w_from) if self._first_order else w
            out = self._control_step(wj, dt_s / n_sub)
        assert out is not None
        return out

    def _hold_step(self, w: FloatArray, dt_s: float) -> MPCStep:
        """Follow the current move over a step much shorter than the control period.

        Input that arrives in bursts (a publisher catching up after a stall: steps of
        microseconds) is not planned again: the internal model and the airplane pilot
        advance along the move applied last.
        """
        plant, (a_phi, a_g0, a_g1) = self._discretised(dt_s)
        assert self._air is not None and self._w_last is not None
        self._air = a_phi @ self._air + a_g0 @ self._w_last + a_g1 @ w
        self._w_last = w
        self._advance(plant, self.u_prev)
        self.held_steps += 1
        return MPCStep(pose=self.x[C].copy(), rate=self.x[CV].copy(),
                       acceleration=self.u_prev.copy(), solved=True, status=HELD,
                       iterations=0)

    def _advance(self, plant: Discretised, u0: FloatArray) -> None:
        """Drive the internal model over one step with the acceleration ``u0`` (6,)."""
        pb = self.problem
        d0 = np.zeros(6)
        if pb.mpc.nonlinear_correction:
            kin0 = (pb.kx @ self.x + pb.ku @ u0)[None, :]
            lz.signal_correction(kin0, self._head, pb.g, pb.linear, self._corr0)
            d0 = self._corr0[0]
        self.x = plant.phi @ self.x + plant.gu @ u0 + plant.gd @ d0

    def _control_step(self, w: FloatArray, dt_s: float) -> MPCStep:
        """One QP and one step of the internal model, input deviation ``w`` (6,)."""
        pb = self.problem
        nb, nu = pb.nb, pb.nu
        plant, (a_phi, a_g0, a_g1) = self._discretised(dt_s)
        # The plan starts at the previous sample with the new input from there; the
        # airplane pilot's state then advances to the new sample.
        if self._air is None or self._w_last is None:
            self._air = -np.linalg.solve(pb.af, pb.bf @ w)  # adapted to the first input
            air0 = self._air
        else:
            air0 = self._air
            self._air = a_phi @ self._air + a_g0 @ self._w_last + a_g1 @ w
        self._w_last = w
        air_aug = np.concatenate([air0, w])
        x0 = self.x
        shifted = pb.shifted(self.plan)
        free = pb.pose_x @ x0  # (nb, 6) pose at the block ends without moves
        nominal = free + pb.pose_u @ shifted
        lz.legs_and_jacobian(nominal, *self._geometry, self._ext, self._jac)
        q = pb.g_x @ x0 + pb.g_a @ air_aug + pb.g_p @ self.u_prev
        if pb.mpc.nonlinear_correction:
            kin = pb.kmid_x @ x0 + pb.kmid_u @ shifted  # (nb, 18)
            lz.signal_correction(kin, self._head, pb.g, pb.linear, self._corr)
            q += pb.g_d @ self._corr.T.ravel()
        lo, hi = self._lo, self._hi
        # Rates at the block ends; roll and pitch within the tilt-rate bound of the
        # airplane's own (decaying) rates. Each bound is widened just enough that
        # braking at the acceleration bound from the current rate meets it: a jump of
        # the airplane's rate never makes the problem infeasible.
        v0 = pb.rate_x[0] @ x0
        v_lo, v_hi = -self._v_max.copy(), self._v_max.copy()
        air_rate = (w[3:5] / pb.mpc.reference_scale)[None, :] * pb.rate_decay[:, None]
        # Roll and pitch rates between 0 and the airplane's, widened by the tilt-rate
        # bound: a rotation the airplane does not make stays below the threshold, one
        # it makes may be cued in part or not at all (forcing the cab to follow it
        # tilted it in a coordinated turn: a false lateral force for the whole turn).
        v_lo[:, 3:5] = np.maximum(v_lo[:, 3:5], np.minimum(air_rate, 0.0) - pb.tilt_rate_max)
        v_hi[:, 3:5] = np.minimum(v_hi[:, 3:5], np.maximum(air_rate, 0.0) + pb.tilt_rate_max)
        # An airplane rotating faster than the rate bound plus the threshold: the rate
        # bound wins (the rotation is then cued at the bound, and felt short).
        v_lo = np.minimum(v_lo, v_hi)
        reach = pb.acceleration_max[None, :] * pb.t_ends[:, None]
        v_hi = np.maximum(v_hi, v0[None, :] - reach)
        v_lo = np.minimum(v_lo, v0[None, :] + reach)
        r = pb.row_rate
        lo[r:r + 6 * nb] = (v_lo - v0).ravel()
        hi[r:r + 6 * nb] = (v_hi - v0).ravel()
        # Legs: ext(nominal) + J (p - nominal) within the inner stroke, p = free + Pu U.
        const = self._ext - np.einsum('jid,jd->ji', self._jac, nominal - free)
        r = pb.row_leg
        hi[r:r + 6 * nb] = (pb.stroke_m - const).ravel()
        lo[r:r + 6 * nb] = (-pb.stroke_m - const).ravel()
        self._ax[pb.leg_data] = self._jac[pb.leg_j, pb.leg_i, pb.leg_d] * pb.leg_theta
        t0 = time.perf_counter()
        try:
            self.solver.update(q=q, l=lo, u=hi, Ax=self._ax)
            if self._duals is None:
                self.solver.warm_start(x=shifted)
            else:
                self.solver.warm_start(x=shifted, y=self._duals)
            res = self.solver.solve(raise_error=False)
            status, iterations = int(res.info.status_val), int(res.info.iter)
            _pass_on_interrupt(status)
            solved = ((status == SOLVED or (status == SOLVED_INACCURATE
                                            and res.info.prim_res <= self._accept_res))
                      and bool(np.all(np.isfinite(res.x)))
                      and bool(np.all(np.isfinite(res.y))))
        except (ValueError, RuntimeError):  # the solver refused the data: a failure too
            status, iterations, solved = SOLVER_ERROR, 0, False
        self.last_solve_s = time.perf_counter() - t0
        self.steps += 1
        self.last_status, self.last_iterations = status, iterations
        if solved:
            self.plan = np.array(res.x[:nu])
            self._duals = np.array(res.y)
            self.failure_streak = 0
        else:
            self.plan = shifted
            self.failure_streak += 1
            self.failures += 1
        # The first block's acceleration of every DOF, clipped onto the first block
        # end's rate bounds and the box: OSQP meets its constraints only to its
        # tolerance, the applied move meets them exactly (the guard above makes the
        # interval non-empty).
        t_first = pb.t_ends[0]
        u_lo = np.maximum(-pb.acceleration_max, (v_lo[0] - v0) / t_first)
        u_hi = np.minimum(pb.acceleration_max, (v_hi[0] - v0) / t_first)
        u0 = np.minimum(np.maximum(self.plan[::nb], u_lo), np.maximum(u_lo, u_hi))
        self.plan[::nb] = u0
        self._advance(plant, u0)
        self.u_prev = u0
        return MPCStep(pose=self.x[C].copy(), rate=self.x[CV].copy(), acceleration=u0,
                       solved=solved, status=status, iterations=iterations)

    def diagnostics(self) -> dict[str, Any]:
        """Return the counters and the last solve (for motion/diagnostics/cueing_state)."""
        return {'mpc_steps': self.steps, 'mpc_held_steps': self.held_steps,
                'mpc_failures': self.failures,
                'mpc_failure_streak': self.failure_streak,
                'mpc_last_iterations': self.last_iterations,
                'mpc_last_status': self.last_status,
                'mpc_last_solve_ms': round(self.last_solve_s * 1e3, 3)}


__all__ = ['MPCCueing', 'MPCStep']
