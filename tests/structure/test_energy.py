"""The cycle work balance of a periodic response (structure.energy): in the periodic state the loads' work on the
elastic motion equals the damping's dissipation, to the trapezoidal sums' exactness for Newmark's average
acceleration (its discrete energy identity). The moving frame's part is checked on a coupled flapping run
(tests/fsi/test_fsi_runs.py, the periodic energy balance)."""

from __future__ import annotations

import numpy as np

from beams import straight_rod
from structure.energy import cycle_work, periodic_work_balance
from structure.modal import solve_modes
from structure.model import rayleigh_coefficients, rayleigh_damping
from structure.newmark import Newmark
from structure.sections import Material, circular

CARBON = Material(E=150e9, G=5e9, density=1600.0)


def test_a_harmonically_loaded_damped_cantilever_dissipates_the_work_of_its_load():
    """A carbon rod (0.15 m, 1 mm, 10 elements) with 10 % Rayleigh damping on its first two modes, its tip loaded by
    0.01 sin(omega t) N at 0.8 of its first frequency, 40 steps per cycle: after 40 cycles (the transient's decay
    exp(-zeta omega t) below 1e-12) the last cycle's load work equals the dissipation within 1e-9 of it (measured
    ~1e-13), and it is positive: energy flows in from the load."""
    model = straight_rod(0.15, 10, circular(1e-3, 0.3), CARBON)
    omega = solve_modes(model.K_free, model.M_free, 2).omega
    a, b = rayleigh_coefficients(0.1, omega[0], omega[1])
    damping = rayleigh_damping(model, a, b)
    w = 0.8 * omega[0]
    n = 40
    dt = 2.0 * np.pi / w / n
    integrator = Newmark.for_model(model, dt, damping=damping)
    tip = model.n_nodes - 1
    record = []
    for k in range(1, 40 * n + 1):
        loads = np.zeros((model.n_nodes, 6))
        loads[tip, 2] = 0.01 * np.sin(w * k * dt)
        u, v, _ = integrator.step(loads)
        record.append((k * dt, u, v, loads))
    t, u, v, f = (np.array(column) for column in zip(*record[-n:]))
    balance = periodic_work_balance(model, None, None, t, u, v, f, damping)
    assert balance["external"] > 0.0 and balance["frame"] == 0.0
    assert abs(balance["external"] - balance["damping"]) < 1e-9 * balance["damping"], balance
    assert abs(balance["imbalance"]) < 1e-9


def test_the_cycle_work_of_a_harmonic_pair():
    """int_0^T sin(wt) . w cos(wt + phi) dt = -pi sin(phi) for T = 2 pi / w; the sum of the step means' products
    (Newmark's form, not the trapezoid of the products) takes each harmonic's step mean, cos(w dt / 2) times its
    midpoint value, so it gives exactly cos^2(pi / N) times that."""
    n, w = 16, 3.0
    t = np.arange(n) * 2.0 * np.pi / w / n
    for phi in (0.0, 0.4, np.pi / 2):
        f = np.sin(w * t)[:, None]
        v = (w * np.cos(w * t + phi))[:, None]
        assert abs(cycle_work(f, v, t[1] - t[0]) - (-np.pi * np.sin(phi) * np.cos(np.pi / n) ** 2)) < 1e-12
