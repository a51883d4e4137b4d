"""Unsteady 2-D limits at the mid-span of high-aspect-ratio wings.

Wagner: impulsive start, Jones' approximation of Wagner's function
    Phi(s) = 1 - 0.165 exp(-0.0455 s) - 0.335 exp(-0.3 s),  s = 2 U t / c
(R. T. Jones, NACA Report 681, 1940), 5 % for s in [2, 20] (issue 3). AR = 100 so that
the trailing-vortex downwash, which builds up over a wake as long as the span and is
in the final steady value only, changes the ratio by < 2 % over that range (at AR 20 it
is 7 %: the issue's AR >= 20 allows the larger value).

Theodorsen / Garrick: plunge h(t) = h0 sin(w t) (z down), reduced frequency k = w c / (2U).
Lift per unit span (Bisplinghoff, Ashley & Halfman, Aeroelasticity, eq. 5-308, h down,
L up, b = c/2):
    L = pi rho b^2 h'' + rho U b a_s C(k) h'
and Garrick's mean thrust (NACA Report 567, 1936; leading-edge suction) per unit span
    T = (a_s / 2 pi)^2 pi rho b w^2 h0^2 |C(k)|^2,
where the 2-D lift slope 2 pi of the circulatory terms is replaced by the section's own
steady lift slope a_s (measured on the same lattice), so that the finite-span downwash,
present in both, cancels: once in the lift, squared in the thrust, a suction quadratic in the
circulatory loading (the steady lattice's suction is (a_s / 2 pi)^2 times the 2-D value to 1e-4;
with the factor once, as until 2026-12-24, the reference was 1 % high: found in a review). The added-mass term is a local, non-circulatory term and is
kept 2-D. Tolerances from issue 3: amplitude 5 %, phase 5 deg, thrust 10 %.
"""

import numpy as np
import pytest

from cfd.geometry import build_wing_lattice
from cfd.theodorsen import theodorsen
from cfd.uvlm import UVLMOptions, UVLMSolver

CHORD = 1.0
SPEED = 1.0
RHO = 1.0


def _solver(nc, ns, freestream, wake="prescribed"):
    opt = UVLMOptions(freestream=freestream, density=RHO, core_radius=1e-3, wake=wake, symmetry=True,
                      shed_fraction=0.25, far_field_theta=0.0)
    return UVLMSolver([(nc, ns)], opt)


def _strip_force(result, width):
    """Force per unit span (3,) of the mid-span strip (the root strip j = 0, next to the symmetry plane)."""
    return result.panel_forces[0][:, 0].sum(axis=0) / width


def _steady_section(wing, alpha):
    """Final steady mid-span force per unit span at incidence alpha (wake panels 2 chords long, 80 steps)."""
    nc, ns = wing.shape[0] - 1, wing.shape[1] - 1
    vinf = -SPEED * np.array([np.cos(alpha), 0.0, np.sin(alpha)])
    solver = _solver(nc, ns, vinf)
    for _ in range(80):
        res = solver.step([wing], [np.zeros_like(wing)], 2.0 * CHORD / SPEED)
    return _strip_force(res, wing[0, 1, 1] - wing[0, 0, 1])


def _two_dimensional_wing():
    """(lattice, mid-span strip width, steady lift slope a_s [1/rad] of that strip at 1 degree) of the AR-100 wing
    of 8 x 8 panels whose mid-span strip is the 2-D section of the harmonic tests."""
    wing = build_wing_lattice("rectangle", 100.0 * CHORD / 2.0, CHORD, 8, 8)
    alpha_ref = np.radians(1.0)
    a_s = (_steady_section(wing, alpha_ref) @ np.array([np.sin(alpha_ref), 0.0, -np.cos(alpha_ref)])
           / (0.5 * RHO * SPEED**2 * CHORD * alpha_ref))
    return wing, wing[0, 1, 1] - wing[0, 0, 1], a_s


def _first_harmonic(t, values, omega) -> complex:
    """The complex amplitude A + i B of a cycle's samples ``values`` = c + A sin(w t) + B cos(w t) (least squares):
    relative to a motion sin(w t), d/dt is i w."""
    basis = np.column_stack([np.ones(len(t)), np.sin(omega * t), np.cos(omega * t)])
    coef = np.linalg.lstsq(basis, np.asarray(values), rcond=None)[0]
    return coef[1] + 1j * coef[2]


@pytest.mark.parametrize("nc, panels_per_step", [(4, 1.0), (8, 0.5)])  # measured 1.4 % and 3.5 %
def test_wagner_impulsive_start(nc, panels_per_step):
    """Jones's approximation of Wagner's function, s in [2, 20] chords of travel, within 5 %. At one panel of travel
    per step the newest shed row lies on the last ring's closing segment (the Kutta-tied ring has no length): the
    best step for a lattice; halving it on the same 4 panels puts the early lift 4.4 % off (5.8 % at 0.3 panel per
    step), so a finer step needs finer panels too (a review): half a panel per step on 8 panels is within 3.5 %
    (measured with each panel's own potential jump in the unsteady term, cfd.panel_loads.panel_jump_rate; with
    Katz & Plotkin's ring jump 2.8, 6.3, 7.5 and 4.5 %)."""
    ns, aspect_ratio = 8, 100.0
    wing = build_wing_lattice("rectangle", aspect_ratio * CHORD / 2.0, CHORD, nc, ns)
    width = wing[0, 1, 1] - wing[0, 0, 1]
    alpha = np.radians(1.0)
    lift_dir = np.array([np.sin(alpha), 0.0, -np.cos(alpha)])
    final = _steady_section(wing, alpha) @ lift_dir
    vinf = -SPEED * np.array([np.cos(alpha), 0.0, np.sin(alpha)])
    solver = _solver(nc, ns, vinf)
    dt = panels_per_step * CHORD / (nc * SPEED)
    s, ratio = [], []
    for k in range(int(20.0 / (2.0 * SPEED * dt / CHORD)) + 1):
        res = solver.step([wing], [np.zeros_like(wing)], dt)
        s.append(2.0 * SPEED * k * dt / CHORD)
        ratio.append(_strip_force(res, width) @ lift_dir / final)
    s, ratio = np.array(s), np.array(ratio)
    jones = 1.0 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)
    window = (s >= 2.0) & (s <= 20.0)
    error = np.abs(ratio[window] / jones[window] - 1.0)
    print(f"Wagner: largest relative error for s in [2, 20]: {error.max():.4f}")
    assert error.max() < 0.05, error.max()


@pytest.mark.slow
@pytest.mark.parametrize("k", [0.1, 0.3, 0.5])
def test_theodorsen_plunge_lift_and_garrick_thrust(k):
    wing, width, a_s = _two_dimensional_wing()
    nc, ns = wing.shape[0] - 1, wing.shape[1] - 1
    omega = 2.0 * k * SPEED / CHORD
    period = 2.0 * np.pi / omega
    h0 = 0.01 * CHORD  # small amplitude: linear theory
    steps, cycles = 40, (4 if k < 0.2 else 3)  # the low-k start-up transient decays more slowly
    dt = period / steps
    solver = _solver(nc, ns, np.array([-SPEED, 0.0, 0.0]))
    t_hist, lift, thrust = [], [], []
    for n in range(cycles * steps):
        t = n * dt
        x = wing + np.array([0.0, 0.0, h0 * np.sin(omega * t)])
        v = np.zeros_like(wing)
        v[..., 2] = h0 * omega * np.cos(omega * t)
        f = _strip_force(solver.step([x], [v], dt), width)
        t_hist.append(t)
        lift.append(-f[2])
        thrust.append(f[0])
    measured = _first_harmonic(np.array(t_hist[-steps:]), lift[-steps:], omega)  # relative to h = h0 sin(w t)
    b = CHORD / 2.0
    c_k = theodorsen(k)
    expected = (np.pi * RHO * b**2 * (-omega**2) + RHO * SPEED * b * a_s * c_k * 1j * omega) * h0
    garrick = (a_s / (2.0 * np.pi)) ** 2 * np.pi * RHO * b * omega**2 * h0**2 * abs(c_k) ** 2
    mean_thrust = float(np.mean(thrust[-steps:]))
    print(f"k = {k}: lift amplitude ratio {abs(measured) / abs(expected):.4f}, phase error "
          f"{np.degrees(np.angle(measured / expected)):.2f} deg, thrust / Garrick {mean_thrust / garrick:.4f}")
    assert abs(abs(measured) / abs(expected) - 1.0) < 0.05, abs(measured) / abs(expected)
    assert abs(np.degrees(np.angle(measured / expected))) < 5.0, np.degrees(np.angle(measured / expected))
    assert abs(mean_thrust / garrick - 1.0) < 0.10, mean_thrust / garrick


@pytest.mark.slow
@pytest.mark.parametrize("axis_chords, a", [(0.25, -0.5), (0.0, -1.0)])  # quarter chord, leading edge
def test_theodorsen_pitch_lift(axis_chords, a):
    """Pitch theta(t) = theta0 sin(w t) (nose up) about an axis at ``axis_chords`` behind the leading edge, a = -0.5
    or -1 half chords behind mid-chord, k = 0.3 (an audit found only plunge checked). Theodorsen's lift per unit span
    (Bisplinghoff, Ashley & Halfman eq. 5-308 with h = 0, b = c/2):
        L = pi rho b^2 (U theta' - b a theta'') + rho U b a_s C(k) (U theta + b (1/2 - a) theta'),
    the circulatory slope 2 pi replaced by the section's own a_s as in the plunge test. Tolerances of issue 3
    (amplitude 5 %, phase 5 deg); measured in the audit with its own Theodorsen: 1.0040 and 1.0039, +0.66 deg
    (at k = 1, not asserted: 1.059 and 1.063, the lattice's 8 chordwise panels, docs/verification.md)."""
    k = 0.3
    wing, width, a_s = _two_dimensional_wing()
    nc, ns = wing.shape[0] - 1, wing.shape[1] - 1
    omega = 2.0 * k * SPEED / CHORD
    steps, cycles = 40, 3
    dt = 2.0 * np.pi / omega / steps
    theta0 = np.radians(0.5)  # small: linear theory
    pivot = -axis_chords * CHORD  # the wing frame's x, forward from the leading edge
    arm = wing[..., 0] - pivot
    solver = _solver(nc, ns, np.array([-SPEED, 0.0, 0.0]))
    lift = []
    for n in range(cycles * steps):
        t = n * dt
        theta, rate = theta0 * np.sin(omega * t), theta0 * omega * np.cos(omega * t)
        x = wing.copy()  # nose up about the pivot (y axis; z down): z = -arm sin(theta), x = pivot + arm cos(theta)
        x[..., 0] = pivot + arm * np.cos(theta)
        x[..., 2] = -arm * np.sin(theta)
        v = np.zeros_like(wing)
        v[..., 0] = -arm * np.sin(theta) * rate
        v[..., 2] = -arm * np.cos(theta) * rate
        lift.append(-_strip_force(solver.step([x], [v], dt), width)[2])
    t = np.arange((cycles - 1) * steps, cycles * steps) * dt
    measured = _first_harmonic(t, lift[-steps:], omega)  # relative to theta = theta0 sin(w t)
    b, c_k, iw = CHORD / 2.0, theodorsen(k), 1j * omega
    expected = (np.pi * RHO * b**2 * (SPEED * iw + b * a * omega**2)
                + RHO * SPEED * b * a_s * c_k * (SPEED + b * (0.5 - a) * iw)) * theta0
    ratio, phase = abs(measured) / abs(expected), np.degrees(np.angle(measured / expected))
    print(f"pitch about {axis_chords} c: lift amplitude ratio {ratio:.4f}, phase error {phase:.2f} deg")
    assert abs(ratio - 1.0) < 0.05, ratio
    assert abs(phase) < 5.0, phase
