"""Implicit time integration: Newmark average acceleration and the generalised-alpha method.

Generalised-alpha (J. Chung and G. M. Hulbert, "A time integration algorithm
for structural dynamics with improved numerical dissipation: the
generalized-alpha method", J. Appl. Mech. 60 (1993) 371-375):

    (1 - a_m) M a_{n+1} + a_m M a_n + C v_{n+1-a_f} + K u_{n+1-a_f} = F_{n+1-a_f},
    u_{n+1} = u_n + dt v_n + dt^2 [(1/2 - beta) a_n + beta a_{n+1}],
    v_{n+1} = v_n + dt [(1 - gamma) a_n + gamma a_{n+1}],
    x_{n+1-a_f} = (1 - a_f) x_{n+1} + a_f x_n,

with a_m = (2 rho - 1) / (rho + 1), a_f = rho / (rho + 1),
gamma = 1/2 - a_m + a_f, beta = (1 - a_m + a_f)^2 / 4 (their parameter choice),
which is second-order accurate, unconditionally stable, and has the spectral
radius rho = rho_infinity as omega dt -> infinity; like the other dissipative
members of its family it overshoots in the first steps of a mode it does not
resolve: one degree of freedom started from a displacement gains energy by a factor
proportional to (omega dt)^2 before it is damped (0.0039 (omega dt)^2 at the first
step with rho_inf = 0.5, 0.0625 (omega dt)^2 with 0, measured at omega dt = 1000; a
review measured a cantilever's energy from random initial displacements rising 206
times with rho_inf = 0.9); the coupled runs use average acceleration, which has none.
rho_inf=None selects
Newmark's average-acceleration rule (a_m = a_f = 0, beta = 1/4, gamma = 1/2;
N. M. Newmark, J. Eng. Mech. Div. ASCE 85 (1959) 67-94): no numerical
damping, energy conserved for linear free vibration, period elongation
(omega dt)^2 / 12.

The unknown is a_{n+1}; the effective matrix S = (1 - a_m) M + (1 - a_f)
(gamma dt C + beta dt^2 K) is factorised once (SuperLU).  In a moving frame
(:mod:`structure.frame`) the Coriolis, Euler, centrifugal and geometric terms D
vary in time; they are kept implicit: S + D(t) is factorised once per step
(banded LU after a bandwidth-reducing ordering, :mod:`structure.banded`), and a
step made again from a restored state (the sub-iterations of a strong
fluid-structure coupling) reuses that factorisation and the part of its
right-hand side that does not depend on the load, one substitution each. A
periodic frame motion (``period_steps``: the flapping cycle) has the
factorisations of all its phases made together at its first step and reused, phase by phase, in every
period.
The step is exact for any frame rate (a fixed-point iteration on the constant
factorisation of S, used before, contracted by about omega_frame dt per sweep and
needed 9 sweeps, 0.14 ms, on the flexible bird wing against 0.14 ms for the
factorisation and 0.016 ms per solve).
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
import scipy.sparse as sp

from .frame import FrameOperators, FrameState, frame_operators
from .banded import BandedPattern
from .kernels import CSR, Factorized, scatter3
from .model import BeamModel


class NewmarkState(NamedTuple):
    """A snapshot of :class:`Newmark` (free-DOF vectors): time, displacement, velocity, acceleration and the
    total load at t."""

    t: float
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    f: np.ndarray


def generalized_alpha_parameters(rho_inf: float | None) -> tuple[float, float, float, float]:
    """(alpha_m, alpha_f, beta, gamma) of Chung & Hulbert (1993); None -> Newmark average acceleration."""
    if rho_inf is None:
        return 0.0, 0.0, 0.25, 0.5
    if not 0.0 <= rho_inf <= 1.0:
        raise ValueError("rho_infinity must lie in [0, 1]")
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    gamma = 0.5 - am + af
    beta = 0.25 * (1.0 - am + af) ** 2
    return am, af, beta, gamma


def _state_attribute(name: str) -> property:
    """An attribute of the integrator's state (t, u, v, a, f): setting it ends the state's link to the snapshot
    it was restored from, so the next step computes its load-independent part afresh (Newmark._step_base). The
    integrator's own methods replace these arrays and never change them in place; callers should do the same."""
    key = "_" + name

    def get(self):
        return getattr(self, key)

    def put(self, value):
        setattr(self, key, value)
        self._origin = None

    return property(get, put)


class Newmark:
    """Fixed-step implicit integrator of M u'' + C u' + K u = F (+ moving-frame terms).

    M, K, C: reduced (free-DOF) sparse matrices; dt [s]; rho_inf: None
    (average acceleration) or the generalised-alpha spectral radius at
    infinity.  frame_ops + motion (t -> FrameState) add the moving-frame
    terms.  model: when given, step() takes and returns full nodal arrays
    (n, 6); otherwise free-DOF vectors.  u0, v0: initial state (same layout
    as step's output); t0 [s]; f0: external load at t0. period_steps: the frame motion repeats every this
    many steps (a flapping cycle): the moving-frame terms and the factorisation of S + D of every phase are
    made at the first step and reused in every period (the same matrices to round-off: a factorisation
    costs about eight substitutions).
    """

    t = _state_attribute("t")
    u = _state_attribute("u")
    v = _state_attribute("v")
    a = _state_attribute("a")
    f = _state_attribute("f")

    def __init__(
        self,
        M,
        K,
        dt: float,
        C=None,
        rho_inf: float | None = None,
        frame_ops: FrameOperators | None = None,
        motion: Callable[[float], FrameState] | None = None,
        model: BeamModel | None = None,
        t0: float = 0.0,
        u0=None,
        v0=None,
        f0=None,
        period_steps: int | None = None,
    ):
        if dt <= 0:
            raise ValueError("time step must be positive")
        if (frame_ops is None) != (motion is None):
            raise ValueError("frame_ops and motion go together")
        self.M = sp.csr_matrix(M)
        self.K = sp.csr_matrix(K)
        self.C = None if C is None else sp.csr_matrix(C)
        self.n = self.K.shape[0]
        self.dt = float(dt)
        self.model = model
        self.frame_ops = frame_ops
        self.motion = motion
        self.alpha_m, self.alpha_f, self.beta, self.gamma = generalized_alpha_parameters(rho_inf)
        self.cu = (1.0 - self.alpha_f) * self.beta * dt * dt
        self.cv = (1.0 - self.alpha_f) * self.gamma * dt
        S = (1.0 - self.alpha_m) * self.M + self.cu * self.K
        if self.C is not None:
            S = S + self.cv * self.C
        # S alone is factorised once; in a moving frame S + D(t) is, per step (module docstring)
        self._S = S
        self._lu = Factorized(S) if frame_ops is None else None
        self._K = CSR(self.K, fixed=True)
        self._M = CSR(self.M, fixed=True)
        self._C = None if self.C is None else CSR(self.C, fixed=True)
        self._P = None if frame_ops is None else CSR(frame_ops.pattern.matrix(np.zeros(frame_ops.pattern.nnz)))
        self._banded = None if frame_ops is None else self._step_factors(S)
        self._buf = np.empty(self.n)
        self._free = None if model is None else model.free.astype(np.int64)
        self._frame_cache = None
        # a periodic frame motion's step matrices, per phase: {phase: ((load, dK, dC), factorisation)}
        if period_steps is not None and (motion is None or period_steps != int(period_steps) or period_steps < 1):
            raise ValueError(f"period_steps is a positive whole number of steps of a frame motion, got {period_steps!r}")
        self.period_steps = None if period_steps is None else int(period_steps)
        self._phases = {}
        self._origin = None  # the snapshot whose state the integrator is in (None once the state is set otherwise)
        self._base = None  # (origin, _step_base of a step from it)
        self.t = float(t0)
        self.u = self._restrict(u0)
        self.v = self._restrict(v0)
        f = self._restrict(f0)
        # initial acceleration from the equation of motion at t0
        rhs = f - self.K @ self.u
        if self.C is not None:
            rhs -= self.C @ self.v
        if self.motion is not None:
            state = self.motion(self.t)
            f_frame = self.frame_ops.load(state)
            dK, dC = self.frame_ops.step_data(state)
            rhs += f_frame - self._P.dot(self.u, data=dK) - self._P.dot(self.v, data=dC)
            f = f + f_frame
        self.a = Factorized(self.M).solve(rhs)
        self.f = f  # total load (external + frame) at t_n
        if self.period_steps is not None:
            self._check_period()

    def _step_factors(self, S) -> BandedPattern:
        """The factorisations of S + D(t) on the frame's pattern (module docstring)."""
        return BandedPattern(S, self.frame_ops.pattern.matrix(np.ones(self.frame_ops.pattern.nnz)))

    def add_step_mass(self, mass) -> None:
        """Solve every later step with S + (1 - a_m) M_x, M_x = ``mass`` (free DOFs (n, n), dense or sparse), instead
        of S: a mass that is not the structure's, whose force the caller puts on the other side, M_x a* for an
        estimate a* of the step's acceleration (``step_free``'s ``step_mass_load``; the fluid's apparent mass in a
        partitioned coupling: coupling.beam). The step's solution is the structure's own wherever a* is that solution's
        acceleration. The equation of motion, the energy and the frame's loads are unchanged; the factorisations made
        so far (per phase of a periodic frame) are dropped."""
        extra = sp.csr_matrix(mass) * (1.0 - self.alpha_m)
        if extra.shape != (self.n, self.n):
            raise ValueError(f"a step mass of shape {extra.shape} for {self.n} DOFs")
        S = self._S + extra
        self._S = S
        if self.frame_ops is None:
            self._lu = Factorized(S)
        else:
            self._banded = self._step_factors(S)
        self._phases = {}
        self._frame_cache = None
        self._base = None

    @classmethod
    def for_model(
        cls,
        model: BeamModel,
        dt: float,
        damping=None,
        rho_inf: float | None = None,
        motion: Callable[[float], FrameState] | None = None,
        geometric: bool = True,
        **kw,
    ) -> "Newmark":
        """Integrator of a beam model (full nodal arrays in and out); damping: reduced C or None;
        motion: frame motion t -> FrameState (builds the frame operators, with geometric stiffness if asked)."""
        ops = frame_operators(model, geometric=geometric) if motion is not None else None
        return cls(model.M_free, model.K_free, dt, C=damping, rho_inf=rho_inf, frame_ops=ops, motion=motion, model=model, **kw)

    def set_state(self, t: float, u, v, a, f=None) -> None:
        """Restart from a given state (same layout as step's output), e.g. for a periodic coupling
        iteration that goes back to the start of a cycle; f: total load at t (free DOFs, including the
        frame loads), needed by generalised-alpha; default: the load implied by the equation of motion."""
        self.t = float(t)
        self.u, self.v, self.a = self._restrict(u), self._restrict(v), self._restrict(a)
        if f is None:
            f = self.M @ self.a + self.K @ self.u
            if self.C is not None:
                f = f + self.C @ self.v
            if self.motion is not None:
                dK, dC = self.frame_ops.step_data(self.motion(self.t))
                f = f + self._P.dot(self.u, data=dK) + self._P.dot(self.v, data=dC)
        self.f = np.asarray(f, float).copy()

    def snapshot(self) -> "NewmarkState":
        """The integrator's state (a copy): restore() returns to it, so a step can be tried, dropped and tried
        again with other loads (strong fluid-structure coupling): a step made again from a restored state
        gives the same bits as the first time."""
        state = NewmarkState(self.t, self.u.copy(), self.v.copy(), self.a.copy(), self.f.copy())
        self._origin = state
        return state

    def restore(self, state: "NewmarkState") -> None:
        """Return to a state from snapshot() (the state stays usable for further restores)."""
        self.t = state.t
        self.u, self.v, self.a = state.u.copy(), state.v.copy(), state.a.copy()
        self.f = state.f.copy()
        self._origin = state

    def _frame_terms(self, t1: float):
        """(frame load, dK data, dC data) of the moving frame for the step ending at t1 (the matrices at
        t_n+1-alpha_f), with S + D factorised; the last step's are kept, as the sub-iterations of a coupled
        step repeat it — so ``motion`` must be a function of time alone (it is: the prescribed frame
        motion)."""
        cached = self._frame_cache
        if cached is not None and cached[0] == t1:
            return cached[1]
        phase = self._phase(t1)
        if phase is None:
            terms, factors = self._phase_terms(t1)
        else:
            if phase not in self._phases:
                self._prepare_period(t1, phase)
            terms, factors = self._phases[phase]
        self._banded.use(factors)
        self._frame_cache = (t1, terms)
        return terms

    def _phase_terms(self, t1: float):
        """((frame load, dK data, dC data), factorisation of S + D) of the step ending at t1."""
        state = self.motion(t1)
        load = self.frame_ops.load(state)
        if self.alpha_f:
            state = self.motion(t1 - self.alpha_f * self.dt)
        dK, dC = self.frame_ops.step_data(state)
        return (load, dK, dC), self._banded.factorize(self.cu * dK + self.cv * dC)

    def _prepare_period(self, t1: float, phase: int) -> None:
        """The step matrices of every phase of the frame's period not made yet, one after the other from the step
        ending at t1 (of ``phase``): made together they take half the time they take one per step between a coupled
        run's fluid solves, which push the frame's operators (4.6 MB on the flexible bird wing) and the last
        factorisation out of the processor's caches (40 phases: 46 against 100 ms, measured 2026-12-24)."""
        for j in range(self.period_steps):
            p = (phase + j) % self.period_steps
            if p not in self._phases:
                self._phases[p] = self._phase_terms(t1 + j * self.dt)

    def _check_period(self) -> None:
        """Refuse a ``period_steps`` that the frame motion does not repeat with: its state at 8 instants of the
        first period against one period later (the angular velocity and acceleration and the acceleration each to
        1e-8 of its largest value over those instants, plus 1e-12 in SI units for a quantity that is zero but for
        round-off: round-off passes, another period or a ramp does not)."""
        period = self.period_steps * self.dt
        times = self.t + period * (np.arange(8) + 0.37) / 8.0
        for name in ("omega", "alpha", "accel"):
            now = np.array([np.asarray(getattr(self.motion(t), name), float) for t in times])
            later = np.array([np.asarray(getattr(self.motion(t + period), name), float) for t in times])
            scale = max(np.abs(now).max(), np.abs(later).max())
            if np.abs(later - now).max() > 1e-8 * scale + 1e-12:  # (SI units: 1e-12 is round-off of a zero)
                raise ValueError(f"period_steps = {self.period_steps}: the frame motion does not repeat every "
                                 f"{self.period_steps} steps of {self.dt:g} s (its {name} differs one such period "
                                 "later)")

    def _phase(self, t1: float) -> int | None:
        """The step's phase in the frame motion's period (``period_steps``), None without one or off the
        step grid."""
        if self.period_steps is None:
            return None
        k = t1 / self.dt
        n = round(k)
        if abs(k - n) > 1e-6:  # a sum of steps drifts from the grid by about k eps
            return None
        return n % self.period_steps

    def _restrict(self, x) -> np.ndarray:
        if x is None:
            return np.zeros(self.n)
        x = np.asarray(x, float)
        if self.model is not None:
            return self.model.restrict(x)
        return x.reshape(-1).copy()

    def step(self, external_nodal_loads=None):
        """Advance one step; external_nodal_loads: loads at t_{n+1} ((n, 6) forces and moments in the
        wing frame, N and N m, or free-DOF vector without a model; None = no load).
        Returns (displacements, velocities, accelerations) at t_{n+1}, relative to the wing frame."""
        self.step_free(self._restrict(external_nodal_loads))
        if self.model is None:
            return self.u.copy(), self.v.copy(), self.a.copy()
        # one scatter for the three fields (fresh arrays: callers may keep them)
        full = np.zeros((3, self.model.n_dof))
        scatter3(self._free, self.u, self.v, self.a, full)
        shape = (self.model.n_nodes, 6)
        return full[0].reshape(shape), full[1].reshape(shape), full[2].reshape(shape)

    def step_free(self, f_external: np.ndarray, step_mass_load: np.ndarray | None = None) -> None:
        """Advance one step under the external load at t_{n+1} given on the free DOFs (nf,); the new state is
        in ``u``, ``v``, ``a`` (free DOFs). ``step_mass_load``: M_x a* of a step mass (:meth:`add_step_mass`), which
        balances it and is no load of the structure (not kept in ``f``). A step made again from a restored snapshot
        reuses the part of the step that does not depend on the load (:meth:`_step_base`): one substitution per
        repeat."""
        dt, af, beta, gamma = self.dt, self.alpha_f, self.beta, self.gamma
        t1, u_pred, v_pred, frame_load, rhs0, solve = self._step_base()
        # rhs = (1 - a_f) f_n+1 + a_f f_n - K u_p - a_m M a_n - C v_p - D(u_p, v_p), f_n+1 = external + frame; with a
        # step mass, (1 - a_m) M_x a* (its part of the mass term, (1 - a_m) M a_n+1)
        rhs = rhs0 + (1.0 - af) * f_external
        if step_mass_load is not None:
            rhs = rhs + (1.0 - self.alpha_m) * step_mass_load
        a1 = solve(rhs)
        self.u = u_pred + beta * dt * dt * a1
        self.v = v_pred + gamma * dt * a1
        self.a = a1
        self.f = f_external + frame_load
        self.t = t1

    def _step_base(self):
        """(t_n+1, u_pred, v_pred, frame load, the right-hand side without the external load, the solve of
        the step's matrix) of a step from the present state; kept while the state is that of a snapshot, so
        the repeats of a coupled step from their restored snapshot compute it once."""
        cached = self._base
        if cached is not None and self._origin is not None and cached[0] is self._origin:
            # the kept part is the last one computed (any other step replaces it), so the banded factorisation is
            # still that of its time
            return cached[1]
        dt = self.dt
        am, af, beta, gamma = self.alpha_m, self.alpha_f, self.beta, self.gamma
        u, v, a = self.u, self.v, self.a
        t1 = self.t + dt
        u_pred = u + dt * v + (0.5 - beta) * dt * dt * a
        v_pred = v + (1.0 - gamma) * dt * a
        if af:
            u_p = (1.0 - af) * u_pred + af * u
            v_p = (1.0 - af) * v_pred + af * v
        else:
            u_p, v_p = u_pred, v_pred
        frame = self._frame_terms(t1) if self.motion is not None else None
        frame_load = np.zeros(self.n) if frame is None else frame[0]
        rhs = (1.0 - af) * frame_load
        if af:
            rhs += af * self.f
        buf = self._buf
        rhs -= self._K.dot(u_p, out=buf)
        if am:
            rhs -= am * self._M.dot(a, out=buf)
        if self._C is not None:
            rhs -= self._C.dot(v_p, out=buf)
        if frame is None:
            solve = self._lu.solve
        else:
            _, dK, dC = frame
            rhs -= self._P.dot(u_p, out=buf, data=dK)
            rhs -= self._P.dot(v_p, out=buf, data=dC)
            solve = self._banded.solve
        base = (t1, u_pred, v_pred, frame_load, rhs, solve)
        self._base = (self._origin, base) if self._origin is not None else None
        return base

    def energy(self) -> float:
        """Kinetic plus strain energy 1/2 v^T M v + 1/2 u^T K u [J] of the relative motion."""
        return 0.5 * float(self.v @ (self.M @ self.v) + self.u @ (self.K @ self.u))
