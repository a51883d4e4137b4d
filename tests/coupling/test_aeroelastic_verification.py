"""The standard verifications of a UVLM + beam code on a straight cantilever wing in a steady stream
(coupling/fixed_wing.py): static divergence against strip theory, and the flutter of the Goland wing found
in the time domain against strip theory with Theodorsen's function and SHARPy's UVLM + beam. The full
Goland study (convergence, sea level, the two-dimensional limit) is verification/goland.py, its results
docs/verification.md."""

import numpy as np
import pytest

from coupling.acceleration import make_acceleration
from coupling.fixed_wing import GOLAND, StraightWing, disturbed_growth, flutter_speed, goland_wing
from coupling.schemes import CoupledMarch
from coupling.strip_flutter import strip_flutter
from structure.model import rayleigh_coefficients
from structure.modal import solve_modes
from structure.sections import general

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def test_flutter_speed_brackets_the_crossing_from_stable_to_growing():
    """flutter_speed on growth rates with known zeros: widened upwards and downwards from the starting speeds to a
    bracket, the crossing from negative to positive growth found exactly for a linear rate (the interpolation in
    the final bracket), the lowest crossing taken, and an error where none is found in the evaluations."""
    u, w, evaluations = flutter_speed(lambda v: (v - 150.0, 70.0), (100.0, 120.0))
    assert u == pytest.approx(150.0, rel=1e-12) and w == 70.0 and len(evaluations) <= 8
    u, _, _ = flutter_speed(lambda v: (v - 50.0, 60.0), (100.0, 120.0))
    assert u == pytest.approx(50.0, rel=1e-12)
    # stable again above 200 m/s (a hump mode): the lowest crossing, 120 m/s, is the flutter speed
    u, _, _ = flutter_speed(lambda v: (-(v - 120.0) * (v - 200.0), 70.0), (100.0, 150.0), tolerance=1e-6,
                            max_evaluations=40)
    assert u == pytest.approx(120.0, rel=1e-5)
    with pytest.raises(ValueError, match="no flutter crossing"):
        flutter_speed(lambda v: (-1.0, 70.0), (100.0, 120.0), max_evaluations=4)
    with pytest.raises(ValueError, match="flutters at every speed"):
        flutter_speed(lambda v: (1.0, 70.0), (100.0, 120.0))


def test_the_growth_rate_is_the_least_damped_mode_even_weakly_excited():
    """coupling.fixed_wing.growth_rate (matrix pencil) on sampled signals of known poles, 34 samples per period of
    the slower mode over 10 of its periods: a 40 rad/s mode decaying at 0.5 /s read alone (-0.5, 40); with a 140 rad/s
    mode growing at 0.3 /s from 0.5 % of its amplitude, that one (a pole judged by its amplitude at the record's
    start alone was left out: "stable", a review); with noise of up to 1 % and no second mode, no spurious growing
    pole (the filter's purpose), also where the mode decays away within the record (4 /s: the poles fitting the noise
    are then the largest at its end, and read a growing mode until they had to stand above the fit's residual)."""
    from coupling.fixed_wing import growth_rate

    t = np.arange(0.0, 10 * 2 * np.pi / 40, 2 * np.pi / 40 / 34)
    decaying = np.exp(-0.5 * t) * np.cos(40 * t)
    sigma, omega = growth_rate(t, decaying, (10.0, 200.0))
    assert sigma == pytest.approx(-0.5, abs=1e-6) and omega == pytest.approx(40.0, abs=1e-6)
    sigma, omega = growth_rate(t, decaying + 0.005 * np.exp(0.3 * t) * np.cos(140 * t + 0.3), (10.0, 200.0))
    assert sigma == pytest.approx(0.3, abs=1e-6) and omega == pytest.approx(140.0, abs=1e-6)
    rng = np.random.default_rng(1)
    for rate, noise in ((-0.5, 1e-4), (-0.5, 1e-3), (-0.5, 1e-2), (-2.0, 1e-2), (-4.0, 1e-4), (-4.0, 1e-3)):
        for _ in range(5):
            signal = np.exp(rate * t) * np.cos(40 * t) + noise * rng.standard_normal(t.size)
            sigma, omega = growth_rate(t, signal, (10.0, 200.0))
            assert sigma == pytest.approx(rate, abs=0.05) and omega == pytest.approx(40.0, abs=0.05), (rate, noise)


def test_strip_theory_reproduces_the_goland_references():
    """Our strip-theory flutter (two bending and two torsion modes, Theodorsen's function, the k method) gives
    the textbook values 137 m/s at 70 rad/s at sea level and 147 m/s at rho = 1.02 (Hodges & Pierce 2011; the
    issue's references), within 0.5 %."""
    g = GOLAND
    u, w = strip_flutter(g["semi_span"], g["chord"], g["elastic_axis"], g["EI"], g["GJ"], g["mass"], g["I_alpha"],
                         g["cg_offset"], 1.225)
    assert u == pytest.approx(137.0, rel=5e-3) and w == pytest.approx(70.0, rel=5e-3)
    u, _ = strip_flutter(g["semi_span"], g["chord"], g["elastic_axis"], g["EI"], g["GJ"], g["mass"], g["I_alpha"],
                         g["cg_offset"], 1.02)
    assert u == pytest.approx(147.0, rel=5e-3)


@pytest.mark.slow
def test_goland_flutter_in_the_time_domain():
    """The coupled solver finds the Goland wing's flutter at rho = 1.02 from the growth of a small disturbance
    at two speeds that bracket it, interpolated (4 x 16 panels, a wake of 10 chords, 16 elements: the coarse version of
    verification/goland.py): within 5 % of SHARPy's 166 m/s (UVLM + geometrically exact beam, its regression
    test) with a flutter frequency within 10 % of 70 rad/s. Measured: 172.9 m/s, 67.5 rad/s (171.8 m/s, 68.6 rad/s
    before each panel's unsteady term took its own potential jump, cfd.panel_loads.panel_jump_rate; 171.6 m/s,
    69.5 rad/s before the RBF measured its distances along the spar, coupling.rbf); 170.6 m/s with 8
    chordwise panels (verification/goland.py). It lies above strip theory's 147 m/s: the finite wing's tip relief lowers the lift and
    its slope near the tip, where the torsion mode twists most."""
    wing = goland_wing()
    flutter, frequency, evaluations = flutter_speed(lambda u: disturbed_growth(wing, u, 1.02, (30.0, 150.0)),
                                                    (165.0, 178.0), max_evaluations=2)
    rates = [e[1] for e in evaluations]
    assert rates[0] < 0.0 < rates[1]  # the two speeds bracket the flutter speed: interpolated between them
    assert flutter == pytest.approx(166.0, rel=0.05)  # hence above strip theory's 147 m/s
    assert frequency == pytest.approx(70.0, rel=0.10)


@pytest.mark.slow
def test_static_divergence_follows_strip_theory():
    """A straight wing (aspect ratio 20, 0.1 m chord) on a torsionally soft beam at 45 % chord, its
    aerodynamic centre (the quarter chord) ahead of the elastic axis: at increasing dynamic pressure the steady
    lift grows as A / (1 - q / q_D) (the one-mode amplification of a divergent wing; within 5 % over
    amplifications of 3 to 7, measured 0.5 %, A = 0.89), and the divergence pressure q_D fitted to the
    coupled solver's lifts at 80, 90 and 95 % of strip theory's value is within 10 % of strip theory's
    q_D = (pi / 2 s)^2 GJ / (e c a), computed with the UVLM's own lift slope a of this wing (rigid runs) and e
    the distance of the quarter chord ahead of the axis. Measured: 8.7 % above, the tip relief of the finite
    wing (the torsion mode twists the tip most, where the finite wing carries less lift); and within 2 % of a
    Rayleigh-Ritz estimate with the finite wing's own loads: the rigid UVLM wing twisted as theta0 sin(pi y / 2s)
    about the elastic axis, q_D = q GJ (pi / 2s)^2 (s / 2) theta0 / Q, Q the generalised moment of its vertex loads
    about the axis (measured 1.085 of strip theory against the fit's 1.087, a review; the 10 % bound alone let an
    error lowering q_D by 18 % pass). At 0.5 degrees, where
    the tip twists by 0.085 rad at 95 %: the theory is linear, and the transfer's small rotations stretch a chord
    by theta^2 / 2; at 2 degrees (until 2026-12-24) the tip twisted by 0.4 rad and more at 95 % and, once the
    transfer's weights no longer smoothed the chords' twist along the span (coupling.rbf), that run ran away
    (lift 42 N, then 138 N after 800 steps). With the weights measured in space, at 0.5 degrees: 10.9 % above."""
    c, s = 0.1, 1.0
    wing = StraightWing(s, c, 0.45, general(EA=1e8, EIy=500.0, EIz=5e4, GJ=0.69, mass=0.1, torsional_inertia=6.25e-5),
                        16, 4, 16, "cosine")
    model = wing.model()
    w = solve_modes(model.K_free, model.M_free, 2).omega
    rayleigh = rayleigh_coefficients(0.3, w[0], w[1])  # heavy damping: the steady state is reached quickly
    alpha, rho = np.radians(0.5), 1.225  # linear: the tip twists by 0.085 rad at 95 % (below)

    def steady_lift(velocity, rigid):
        """The steady lift [N] (both wings) after an impulsive start: 800 steps (200 chords of travel), and for
        the coupled wing the limit of its exponential approach by Aitken's delta-squared on the lifts after
        500, 650 and 800 steps (near divergence the aeroelastic feedback stretches the wake's Wagner lag: a
        time constant near 80 steps at 95 %), a correction asserted below 1 %."""
        steps = 800
        if rigid:
            from cfd.uvlm import UVLMOptions, UVLMSolver

            lattice = wing.lattice()
            solver = UVLMSolver([(4, 16)], UVLMOptions(
                freestream=-velocity * np.array([np.cos(alpha), 0.0, np.sin(alpha)]), density=rho, core_radius=1e-3,
                wake="prescribed", shed_fraction=0.25, far_field_theta=0.0, symmetry=True, max_wake_rows=40))
            for _ in range(steps):
                res = solver.step([lattice], [np.zeros_like(lattice)], wing.time_step(velocity))
            return -res.force[2]
        fluid, structure = wing.coupled(velocity, rho, alpha, wake_chords=10.0, rayleigh=rayleigh, model=model)
        march = CoupledMarch(fluid, structure, "strong", make_acceleration("iqn-ils", 0.5), 1e-7, 50)
        lifts = []
        for k in range(steps + 1):
            march.step(k)
            lifts.append(-fluid.last[3].force[2])
        l1, l2, l3 = lifts[500], lifts[650], lifts[800]
        limit = l3 - (l3 - l2) ** 2 / ((l3 - l2) - (l2 - l1))
        assert abs(limit / l3 - 1.0) < 0.01
        return limit

    u_ref = 5.0
    lift_slope = steady_lift(u_ref, True) / (0.5 * rho * u_ref**2 * 2.0 * s * c * alpha)
    e = (0.45 - 0.25) * c
    q_strip = (np.pi / (2.0 * s)) ** 2 * 0.69 / (e * c * lift_slope)
    fractions = (0.8, 0.9, 0.95)
    q = np.array(fractions) * q_strip
    ratios = []
    for qi in q:
        u = np.sqrt(2.0 * qi / rho)
        ratios.append(steady_lift(u, False) / steady_lift(u, True))
    ratios = np.array(ratios)
    assert np.all(np.diff(ratios) > 0) and ratios[-1] > 4.0
    slope, intercept = np.polyfit(q, 1.0 / ratios, 1)  # 1 / ratio = (1 - q / q_D) / A
    q_fit, amplification = -intercept / slope, 1.0 / intercept
    residual = np.abs(1.0 / np.polyval([slope, intercept], q) / ratios - 1.0).max()
    assert residual < 0.05  # the one-mode form leaves out the higher modes and the spanwise redistribution (0.5 %)
    assert 0.8 < amplification < 1.0
    assert q_fit == pytest.approx(q_strip, rel=0.10)
    # Rayleigh-Ritz with the finite wing's loads: the rigid wing twisted by the assumed mode at one speed
    from cfd.uvlm import UVLMOptions, UVLMSolver

    flat, theta0, axis = wing.lattice(), 0.01, -0.45 * c
    arm = flat[..., 0] - axis
    twist = theta0 * np.sin(np.pi * flat[..., 1] / (2.0 * s))
    twisted = flat.copy()
    twisted[..., 0] = axis + arm * np.cos(twist)
    twisted[..., 2] = -arm * np.sin(twist)
    solver = UVLMSolver([(4, 16)], UVLMOptions(freestream=np.array([-u_ref, 0.0, 0.0]), density=rho, core_radius=1e-3,
                                               wake="prescribed", shed_fraction=0.25, far_field_theta=0.0,
                                               symmetry=True, max_wake_rows=40))
    for _ in range(800):
        res = solver.step([twisted], [np.zeros_like(twisted)], wing.time_step(u_ref))
    f = res.vertex_forces[0]
    moment = twisted[..., 2] * f[..., 0] - (twisted[..., 0] - axis) * f[..., 2]  # about the axis, nose up
    Q = np.sum(moment * np.sin(np.pi * twisted[..., 1] / (2.0 * s)))
    q_ritz = 0.5 * rho * u_ref**2 * 0.69 * (np.pi / (2.0 * s)) ** 2 * (s / 2.0) * theta0 / Q
    assert q_fit == pytest.approx(q_ritz, rel=0.02)
