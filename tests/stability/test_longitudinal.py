"""Longitudinal system matrix, eigen-analysis and stability verdict.

References: DESIGN.md §7 (the equations, Etkin & Reid eq. 4.9,18 without w-dot
terms) for the matrix entries; the characteristic quartic is expanded by hand
(cofactors along the theta row, see _char_poly) and its roots found by
numpy.roots, a path independent of numpy.linalg.eig on the matrix; the
Routh-Hurwitz criterion for a quartic (Etkin & Reid §6.2) judges stability.
Tolerances are round-off level (1e-9 relative) because all paths are exact algebra.
"""

import numpy as np
import pytest

from stability.longitudinal import (
    Derivatives,
    FlightCondition,
    analyse,
    is_stable,
    routh_hurwitz_stable,
    system_matrix,
)

D = Derivatives(Xu=-0.012, Xw=0.004, Zu=-0.09, Zw=-0.15, Mu=0.0021, Mw=-0.0009, Xq=0.001, Zq=-0.002, Mq=-0.0003)
FC = FlightCondition(mass=0.04, pitch_inertia=2.0e-4, U0=4.0, gravity=9.81)


def test_matrix_entries_hand_derived():
    m, iy, g, U0 = FC.mass, FC.pitch_inertia, FC.gravity, FC.U0
    A = system_matrix(D, FC)  # pitch-rate derivatives off by default (the study's choice)
    expected = [
        [D.Xu / m, D.Xw / m, 0.0, -g],
        [D.Zu / m, D.Zw / m, U0, 0.0],
        [D.Mu / iy, D.Mw / iy, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ]
    np.testing.assert_allclose(A, expected, rtol=1e-14, atol=0)
    # With pitch-rate terms, W0 and a climb angle Theta0 (body-axis form of §7)
    fc = FlightCondition(mass=m, pitch_inertia=iy, U0=3.9, W0=0.3, theta0=0.2, gravity=g)
    A = system_matrix(D, fc, include_pitch_rate=True)
    assert A[0, 2] == pytest.approx(D.Xq / m - 0.3, rel=1e-14)
    assert A[1, 2] == pytest.approx(D.Zq / m + 3.9, rel=1e-14)
    assert A[2, 2] == pytest.approx(D.Mq / iy, rel=1e-14)
    assert A[0, 3] == pytest.approx(-g * np.cos(0.2), rel=1e-14)
    assert A[1, 3] == pytest.approx(-g * np.sin(0.2), rel=1e-14)


def _char_poly(d: Derivatives, fc: FlightCondition, pitch_rate: bool) -> np.ndarray:
    """det(sI - A) expanded by hand for Theta0 = W0 = 0.

    With a=Xu/m, b=Xw/m, c=Xq/m, dd=Zu/m, e=Zw/m, f=Zq/m+U0, h=Mu/Iy, i=Mw/Iy, j=Mq/Iy:
    det = s*{(s-a)[(s-e)(s-j) - f i] - b[dd(s-j) + f h] - c[dd i + h(s-e)]} + g(h s + dd i - h e)
    (cofactor expansion along the theta row, then the first row).
    """
    m, iy, g = fc.mass, fc.pitch_inertia, fc.gravity
    a, b, dd, e, h, i = d.Xu / m, d.Xw / m, d.Zu / m, d.Zw / m, d.Mu / iy, d.Mw / iy
    c, f, j = (d.Xq / m, d.Zq / m + fc.U0, d.Mq / iy) if pitch_rate else (0.0, fc.U0, 0.0)
    P = np.polynomial.polynomial  # coefficient arrays, lowest power first
    s = np.array([0.0, 1.0])
    sa, se, sj = np.array([-a, 1.0]), np.array([-e, 1.0]), np.array([-j, 1.0])
    t1 = P.polymul(sa, P.polysub(P.polymul(se, sj), [f * i]))
    t2 = P.polymul([b], P.polyadd(P.polymul([dd], sj), [f * h]))
    t3 = P.polymul([c], P.polyadd([dd * i], P.polymul([h], se)))
    det3 = P.polysub(P.polysub(t1, t2), t3)
    full = P.polyadd(P.polymul(s, det3), [g * (dd * i - h * e), g * h])
    return full[::-1]  # highest power first, monic


@pytest.mark.parametrize("pitch_rate", [False, True])
def test_eigenvalues_are_roots_of_hand_quartic(pitch_rate):
    res = analyse(system_matrix(D, FC, include_pitch_rate=pitch_rate), FC.U0, 0.08)
    roots = np.roots(_char_poly(D, FC, pitch_rate))
    key = lambda z: (round(z.real, 8), round(z.imag, 8))
    np.testing.assert_allclose(sorted(res.eigenvalues, key=key), sorted(roots, key=key), rtol=1e-9, atol=1e-9)


def test_verdict_agrees_with_routh_hurwitz_on_random_matrices():
    rng = np.random.default_rng(1234)
    agree = checked = stable_count = 0
    for _ in range(2000):
        vals = rng.normal(size=9) * np.array([0.02, 0.02, 0.2, 0.2, 0.004, 0.004, 0.002, 0.01, 0.0005])
        d = Derivatives(*vals)
        fc = FlightCondition(mass=0.04 * rng.uniform(0.5, 2), pitch_inertia=2e-4 * rng.uniform(0.5, 2),
                             U0=rng.uniform(0.0, 15.0))
        pr = bool(rng.integers(2))
        lam = analyse(system_matrix(d, fc, include_pitch_rate=pr), max(fc.U0, 1.0), 0.1).eigenvalues
        if np.min(np.abs(lam.real)) < 1e-8 * max(1.0, np.max(np.abs(lam))):
            continue  # marginal: the verdict is decided by round-off
        checked += 1
        stable_count += is_stable(lam)
        agree += is_stable(lam) == routh_hurwitz_stable(_char_poly(d, fc, pr))
    assert checked > 1900 and agree == checked
    assert 0 < stable_count < checked  # both verdicts occur, so the test can fail


def _matrix_with_eigenvalues(lams_real_blocks, seed=0):
    """Real A = V B V^-1 with B block-diagonal: a 2x2 block [[s, w], [-w, s]] per complex pair."""
    B = np.zeros((4, 4))
    k = 0
    for blk in lams_real_blocks:
        if isinstance(blk, complex):
            B[k:k + 2, k:k + 2] = [[blk.real, blk.imag], [-blk.imag, blk.real]]
            k += 2
        else:
            B[k, k] = blk
            k += 1
    V = np.random.default_rng(seed).normal(size=(4, 4)) + 2 * np.eye(4)
    return V @ B @ np.linalg.inv(V)


def test_modes_classification_time_constants_and_eigenvectors():
    U, c = 5.0, 0.1
    A = _matrix_with_eigenvalues([complex(-1.0, 2.0), -3.0, 0.5])
    res = analyse(A, U, c)
    kinds = {m.kind: m for m in res.modes}
    assert sorted(kinds) == ["divergence", "oscillatory", "subsidence"] and len(res.modes) == 3
    osc, sub, div = kinds["oscillatory"], kinds["subsidence"], kinds["divergence"]
    assert osc.eigenvalue == pytest.approx(complex(-1.0, 2.0), rel=1e-10)
    assert osc.time_to_half_s == pytest.approx(np.log(2.0) / 1.0, rel=1e-10)
    assert osc.period_s == pytest.approx(np.pi, rel=1e-10)
    assert osc.damping_ratio == pytest.approx(1.0 / np.sqrt(5.0), rel=1e-10)
    zeta = 1.0 / np.sqrt(5.0)  # cycles to half amplitude, ln2 sqrt(1 - zeta^2) / (2 pi zeta): Etkin & Reid sec. 6.2
    assert osc.summary()["cycles_to_half"] == pytest.approx(np.log(2.0) * np.sqrt(1 - zeta ** 2) / (2 * np.pi * zeta))
    assert "cycles_to_half" not in sub.summary() and "cycles_to_double" not in osc.summary()
    assert sub.time_to_half_s == pytest.approx(np.log(2.0) / 3.0, rel=1e-10)
    assert div.time_to_double_s == pytest.approx(np.log(2.0) / 0.5, rel=1e-10)
    assert not res.stable
    scale = np.array([1 / U, 1 / U, c / U, 1.0])
    for mode in res.modes:
        v = mode.eigenvector  # SI (u, w [m/s], q [rad/s], theta): an eigenvector of A
        assert v[3] == pytest.approx(1.0 + 0j, abs=1e-12)  # normalised to theta, phase 0
        np.testing.assert_allclose(A @ v, mode.eigenvalue * v, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(mode.eigenvector_nondim, v * scale, rtol=1e-14)  # (u/U, w/U, q c/U, theta)
        s = mode.summary()
        assert s["eigenvector"]["theta"] == [pytest.approx(1.0), pytest.approx(0.0, abs=1e-9)]
        assert s["eigenvector"]["u"][0] == pytest.approx(abs(v[0]))  # m/s per rad of theta, DESIGN.md §3, §6
        assert s["eigenvector_nondim"]["u"][0] == pytest.approx(abs(v[0]) / U)
    assert analyse(_matrix_with_eigenvalues([complex(-0.2, 1.0), -3.0, -0.5]), U, c).stable


@pytest.mark.parametrize("double", [-0.5, 0.0])
def test_a_double_real_root_is_two_real_modes(double):
    """Where a CG sweep turns a complex pair into two real roots the matrix has a double (defective) root, which the
    eigensolver returns as a pair whose imaginary part is about sqrt(eps) of the matrix's scale (measured 1.1e-8 for
    a root at 0, of any size against the root itself). Those are two real modes, not an oscillation of period 5.6e8 s:
    the imaginary part is judged against the largest |eigenvalue| (1e-5 of it), so an oscillation stays one down to
    periods of about 1e5 times the fastest mode's time scale."""
    rng = np.random.default_rng(3)
    P = rng.normal(size=(4, 4))
    J = np.array([[double, 1.0, 0.0, 0.0], [0.0, double, 0.0, 0.0], [0.0, 0.0, -2.0, 0.0], [0.0, 0.0, 0.0, 0.3]])
    A = P @ J @ np.linalg.inv(P)
    res = analyse(A, 5.0, 0.1)
    assert abs(np.linalg.eigvals(A).imag).max() > 1e-12  # the split the classification must see through
    assert "oscillatory" not in [m.kind for m in res.modes] and len(res.modes) == 4
    reals = sorted(m.eigenvalue.real for m in res.modes)
    np.testing.assert_allclose(reals, sorted([double, double, -2.0, 0.3]), atol=1e-7)
    # a genuine slow oscillation, with a period 1e4 times the fastest mode's time scale, stays one
    slow = analyse(_matrix_with_eigenvalues([complex(-0.1, 2e-4 * 3.0), -3.0, 0.5]), 5.0, 0.1)
    assert [m.kind for m in slow.modes].count("oscillatory") == 1


def test_a_conventional_aircrafts_phugoid_is_lanchesters():
    """An independent check of the whole chain (matrix, eigen-analysis, classification, eigenvector): a 1000 kg
    aircraft at 100 m/s with L/D = 15 (Xu = -2 D/U, Zu = -2 L/U, Mu = 0) and a stiff, well damped short period
    has Lanchester's phugoid (Etkin & Reid, Dynamics of Flight, sec. 6.3): omega = sqrt(2) g / U, damping ratio
    1 / (sqrt(2) L/D), and in its eigenvector |u| / (U |theta|) = 1 / sqrt(2), u a quarter period from theta, w
    about 0. Tolerances are the approximation's (it holds the incidence constant, which the strong static stability
    Mw nearly does; measured: frequency 0.24 % low, damping ratio 1.6 %, speed ratio 0.24 %, phase 92.8 degrees):
    1 % on the frequency and the speed ratio, 5 % on the damping ratio, 10 degrees on the phase."""
    m, U, g, ld = 1000.0, 100.0, 9.81, 15.0
    L = m * g
    d = Derivatives(Xu=-2.0 * L / ld / U, Xw=0.0, Zu=-2.0 * L / U, Zw=-2000.0, Mu=0.0, Mw=-2000.0, Mq=-500.0)
    res = analyse(system_matrix(d, FlightCondition(mass=m, pitch_inertia=1000.0, U0=U, gravity=g),
                                include_pitch_rate=True), U, 1.5)
    slow = min((mo for mo in res.modes if mo.kind == "oscillatory"), key=lambda mo: mo.natural_frequency_rad_s)
    assert slow.natural_frequency_rad_s == pytest.approx(np.sqrt(2.0) * g / U, rel=0.01)
    assert slow.damping_ratio == pytest.approx(1.0 / (np.sqrt(2.0) * ld), rel=0.05)
    u, w, _, theta = slow.eigenvector
    assert abs(u) / (U * abs(theta)) == pytest.approx(1.0 / np.sqrt(2.0), rel=0.01)
    assert abs(abs(np.degrees(np.angle(u / theta))) - 90.0) < 10.0 and abs(w) < 0.05 * abs(u)
    assert res.stable
    assert slow.name == "phugoid" and [mo.name for mo in res.modes].count("short period") == 1


def test_etkin_and_reids_boeing_747_has_its_published_roots():
    """A published case (Etkin & Reid, Dynamics of Flight, 3rd ed., Example 6.2: the Boeing 747 at 40,000 ft and
    Mach 0.8, dimensional derivatives of their Table 6.1): short period -0.3719 +- 0.8875i, phugoid
    -0.003289 +- 0.06723i [1/s]. Their equations carry the w-dot terms Zw_dot = 1.909e3 N s^2/m and
    Mw_dot = -1.702e4 N s^2, ours do not (DESIGN.md §7); in level flight (Theta0 = 0) those terms fold exactly into
    effective derivatives: the w-row divided by (m - Zw_dot) / m, and Mw_dot times that row added to the M-row. The
    tolerance, 0.2 % of each root's modulus, is the table's four digits (measured: 0.064 % on the short period,
    0.042 % on the phugoid; without the pitch-rate terms the roots are 22 % and 8 % off)."""
    m, iy, u0, g = 2.83176e6 / 9.81, 0.449e8, 235.9, 9.81
    Xu, Xw, Zu, Zw, Mu, Mw, Zq, Mq = -1.982e3, 4.025e3, -2.595e4, -9.030e4, 1.593e4, -1.563e5, -4.524e5, -1.521e7
    zwd, mwd = 1.909e3, -1.702e4
    den = m - zwd
    w_row = np.array([Zu, Zw, Zq + m * u0]) / den  # dw/dt per (u, w, q) of their equations
    Zu_e, Zw_e, zq_total = m * w_row  # the same rate in ours, m dw/dt = Zu u + Zw w + (Zq + m U0) q
    Mu_e, Mw_e, Mq_e = np.array([Mu, Mw, Mq]) + mwd * w_row
    d = Derivatives(Xu=Xu, Xw=Xw, Zu=Zu_e, Zw=Zw_e, Mu=Mu_e, Mw=Mw_e, Xq=0.0, Zq=zq_total - m * u0, Mq=Mq_e)
    res = analyse(system_matrix(d, FlightCondition(mass=m, pitch_inertia=iy, U0=u0, gravity=g),
                                include_pitch_rate=True), u0, 8.324)
    modes = sorted((mo for mo in res.modes if mo.kind == "oscillatory"), key=lambda mo: mo.natural_frequency_rad_s)
    assert len(modes) == 2 and res.stable
    for mode, published in zip(modes, (complex(-0.003289, 0.06723), complex(-0.3719, 0.8875))):
        lam = complex(mode.eigenvalue.real, abs(mode.eigenvalue.imag))
        assert abs(lam - published) < 2e-3 * abs(published), (lam, published)
    assert [mo.name for mo in modes] == ["phugoid", "short period"]  # as Etkin & Reid name them
    assert [mo.summary()["name"] for mo in modes] == ["phugoid", "short period"]


def test_a_split_phugoid_is_named_aperiodic_and_mixed_or_close_modes_are_not_named():
    """stability.longitudinal.mode_names. The Lanchester aircraft above with a tuck (Mu = -500 N s: the nose drops
    as the speed grows, Zu - Zw Mu / Mw > 0, no speed stability left) splits its phugoid into a divergence and a
    subsidence moving mainly in speed (|u/U| = 4 |w/U|), while the short period stays: named "phugoid (aperiodic)"
    twice and "short period". With Mu = -3000 N s the split roots move more in incidence than in speed (|w| = 1.5 |u|):
    not the phugoid's character, so no names. Four real modes of chosen eigenvectors are named only in the classic
    pattern (the slow ones mainly in speed), not inverted, and not when the time scales are 1.5 apart."""
    m, U, g, ld = 1000.0, 100.0, 9.81, 15.0
    L = m * g
    fc = FlightCondition(mass=m, pitch_inertia=1000.0, U0=U, gravity=g)

    def modes(Mu):
        d = Derivatives(Xu=-2.0 * L / ld / U, Xw=0.0, Zu=-2.0 * L / U, Zw=-2000.0, Mu=Mu, Mw=-2000.0, Mq=-500.0)
        return analyse(system_matrix(d, fc, include_pitch_rate=True), U, 1.5)

    kinds = sorted((mo.kind, mo.name) for mo in modes(-500.0).modes)
    assert kinds == [("divergence", "phugoid (aperiodic)"), ("oscillatory", "short period"),
                     ("subsidence", "phugoid (aperiodic)")], kinds
    assert [mo.name for mo in modes(-3000.0).modes] == [None] * 3
    # four real modes of chosen eigenvectors (columns: two mainly in u, two mainly in w; x = (u, w, q, theta))
    vectors = np.array([[1.0, 0.8, 0.1, 0.05], [0.1, 0.05, 1.0, 0.7], [0.01, 0.02, 0.3, 0.5], [0.5, 0.4, 0.2, 0.3]])

    def names(rates):
        A = vectors @ np.diag(rates) @ np.linalg.inv(vectors)
        res = analyse(A, 1.0, 1.0)
        return {round(mo.eigenvalue.real, 6): mo.name for mo in res.modes}

    assert names([-0.1, -0.2, -5.0, -8.0]) == {-0.1: "phugoid (aperiodic)", -0.2: "phugoid (aperiodic)",
                                               -5.0: "short period (aperiodic)", -8.0: "short period (aperiodic)"}
    assert set(names([-5.0, -8.0, -0.1, -0.2]).values()) == {None}  # slow in incidence, fast in speed
    assert set(names([-0.5, -0.8, -1.2, -2.0]).values()) == {None}  # 1.5 apart, below MODE_SEPARATION


def test_the_rigid_doves_modes_near_its_neutral_point_are_not_named():
    """A review's case (2026-12-25): the bundled rigid dove's derivatives (cases/dove-rigid.toml's stability stage,
    trim 9.536 m/s, 113.9 g) with the CG moved through the sweep's own transfer (stability.sweep.CGModel). At its own
    CG (0.39 MAC) the phugoid is split and the short period an oscillation, both named. At 0.47 MAC, near the neutral
    point (0.48), a root of |u/U| = 0.83 |w/U| (-3.37 1/s) and one of -1.1 1/s, which merge into one pair by 0.475, had
    been named the short period and the phugoid, 3.05 apart: now no mode there is named."""
    from stability.sweep import CGModel

    d = Derivatives(Xu=-0.03822807820629729, Xw=-0.08315297942728704, Zu=-0.19467192211474305,
                    Zw=-1.7604426008259786, Mu=-0.001837326313935828, Mw=-0.015657711180509005)
    U, c = 9.536455985773037, 0.10185918696652911
    fc = FlightCondition(mass=0.11387364130229624, pitch_inertia=0.00040994510868826644, U0=U, gravity=9.81)
    model = CGModel(derivatives=d, condition=fc, cg_ref=(-0.04, 0.01), alpha0=np.radians(4.0))
    own = analyse(model.matrix_at("x", -0.04), U, c)
    assert sorted(mo.name for mo in own.modes) == ["phugoid (aperiodic)", "phugoid (aperiodic)", "short period"]
    near = analyse(model.matrix_at("x", -0.47 * c), U, c)
    assert [mo.kind for mo in near.modes].count("oscillatory") == 0
    assert [mo.name for mo in near.modes] == [None] * 4


def test_a_root_at_zero_within_round_off_is_neutral_and_not_stable():
    """A real root within round-off of 0 (stability.longitudinal.NEUTRAL_TOL of the largest |eigenvalue|) is neutral:
    no time to half or double (it was a subsidence with no time at exactly 0, and a divergence doubling in 1e14 s at
    +3.6e-15 /s), and the vehicle is not called stable, whichever sign the round-off gives; a slow but real root of
    1e-6 of the scale keeps its time."""
    for root in (0.0, -3.6e-15, 3.6e-15, -1e-6 * 30.0):
        A = np.diag([root, -2.0, -30.0, -5.0])
        res = analyse(A, 8.0, 0.1)
        mode = next(m for m in res.modes if m.eigenvalue.real == root)
        neutral = abs(root) < 1e-12
        assert mode.neutral == neutral and mode.summary()["neutral"] == neutral
        assert (mode.time_to_half_s is None and mode.time_to_double_s is None) == neutral
        assert res.stable == (not neutral)


def test_an_eigenvector_components_phase_lies_in_the_half_open_interval():
    """(-180, 180] degrees: a negative real component reads 180 whatever the sign of its zero imaginary part (a
    user's trial read 180 in one scaling and -180 in the other for the same component), a positive real one 0, not
    -0; a complex one as np.angle gives it."""
    from stability.longitudinal import phase_deg

    assert phase_deg(complex(-2.0, -0.0)) == 180.0 and phase_deg(complex(-2.0, 0.0)) == 180.0
    zero = phase_deg(complex(3.0, -0.0))
    assert zero == 0.0 and np.copysign(1.0, zero) == 1.0
    assert phase_deg(-1j) == -90.0 and phase_deg(complex(-1.0, -1e-9)) == pytest.approx(-180.0)
