"""Prescribed wing kinematics, attitude utilities and the load models of the dynamics module."""

import numpy as np
import pytest

from stability.attitude import euler_to_quat, quat_to_dcm, quat_to_euler, rot_x, rot_y, rot_z
from stability.load_table import LoadTable
from stability.loads import LoadContext
from stability.quasi_steady import QuasiSteadyLoads, Strips
from cfd.kinematics import FourierMotion
from stability.wing_motion import WingMotion, wing_pose


MOTION = WingMotion(-1, FourierMotion.sinusoid(10.0, 0.6, 0.1, 0.3), FourierMotion(10.0, 0.1, (0.05,), (0.2,)),
                    FourierMotion(10.0, 0.05, (0.3,), (0.1, 0.02)))


def test_fourier_rates_are_derivatives():
    """Analytic ȧ, ä against central differences; the truncation error of a central difference
    is below h²/6 max|f'''|, i.e. h²/6 Σ (kΩ)³ |amp_k| for ȧ and (kΩ)⁴ for ä (plus rounding)."""
    m = FourierMotion(7.0, 0.2, (0.1, -0.05, 0.01), (0.5, 0.02))
    k = 2 * np.pi * 7.0 * np.arange(1, 4)
    amp = np.array([0.1 + 0.5, 0.05 + 0.02, 0.01])
    h = 1e-5
    for t in (0.0, 0.013, 0.4):
        a, ad, add = m.evaluate(t)
        ap, adp, _ = m.evaluate(t + h)
        am, adm, _ = m.evaluate(t - h)
        assert ad == pytest.approx((ap - am) / (2 * h), abs=h**2 / 6 * (k**3 * amp).sum() + 1e-9)
        assert add == pytest.approx((adp - adm) / (2 * h), abs=h**2 / 6 * (k**4 * amp).sum() + 1e-7)
    assert m.evaluate(0.0)[0] == pytest.approx(0.2 + 0.1 - 0.05 + 0.01, rel=1e-15)
    s = FourierMotion.sinusoid(7.0, 0.5, 0.1, 0.4)
    assert s.evaluate(0.03)[0] == pytest.approx(0.1 + 0.5 * np.sin(2 * np.pi * 7.0 * 0.03 + 0.4), rel=1e-14)


def test_wing_pose_rotation_and_rates():
    """R = R_x(-sφ) R_z(sΛ) R_y(θ); [ω_rel]x = Ṙ Rᵀ and α_rel = dω_rel/dt by central
    differences (O(h²) truncation, 1e-7 relative)."""
    h = 1e-6
    for t in (0.0, 0.0137, 0.071):
        R, w, a = wing_pose(MOTION, t)
        phi, lam, th = MOTION.flap.evaluate(t)[0], MOTION.sweep.evaluate(t)[0], MOTION.pitch.evaluate(t)[0]
        np.testing.assert_allclose(R, rot_x(phi) @ rot_z(-lam) @ rot_y(th), atol=1e-15)  # side -1: +φ, -Λ
        Rp, wp, _ = wing_pose(MOTION, t + h)
        Rm, wm, _ = wing_pose(MOTION, t - h)
        W = (Rp - Rm) / (2 * h) @ R.T
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], w, rtol=1e-7, atol=1e-6)
        np.testing.assert_allclose((wp - wm) / (2 * h), a, rtol=1e-6, atol=1e-4)


def test_flap_sign_convention():
    """DESIGN §3: φ > 0 is tip up; the right wing turns by -φ about +x_body, the left by +φ."""
    up = FourierMotion(mean=0.3)
    tip = np.array([0.0, 1.0, 0.0])
    R_right = wing_pose(WingMotion(1, up), 0.0)[0]
    R_left = wing_pose(WingMotion(-1, up), 0.0)[0]
    assert (R_right @ tip)[2] == pytest.approx(-np.sin(0.3))          # z down: tip up is -z
    assert (R_left @ -tip)[2] == pytest.approx(-np.sin(0.3))
    np.testing.assert_allclose(R_right, rot_x(-0.3), atol=1e-15)


def test_sweep_and_feathering_sign_conventions():
    """Sweep Λ > 0 is tip aft (-x) on both wings, mirror images of each other (fsi/case/dynamics.py
    `sweep_deg`, docs/multibody.md §1); feathering θ > 0 lifts the leading edge (-z) on both wings,
    as in cfd/kinematics.py.  Exact geometry: the tip of a wing swept by Λ is at (-sin Λ, ±cos Λ, 0)."""
    lam, th = 0.3, 0.2
    swept = FourierMotion(mean=lam)
    tip = np.array([0.0, 1.0, 0.0])
    tip_right = wing_pose(WingMotion(1, sweep=swept), 0.0)[0] @ tip
    tip_left = wing_pose(WingMotion(-1, sweep=swept), 0.0)[0] @ -tip
    np.testing.assert_allclose(tip_right, [-np.sin(lam), np.cos(lam), 0.0], atol=1e-15)
    np.testing.assert_allclose(tip_left, [-np.sin(lam), -np.cos(lam), 0.0], atol=1e-15)
    leading_edge = np.array([1.0, 0.0, 0.0])
    for side in (1, -1):
        le = wing_pose(WingMotion(side, pitch=FourierMotion(mean=th)), 0.0)[0] @ leading_edge
        np.testing.assert_allclose(le, [np.cos(th), 0.0, -np.sin(th)], atol=1e-15)


def test_euler_quaternion_round_trip():
    """3-2-1 Euler angles -> quaternion -> DCM -> Euler (Stevens & Lewis §1.8)."""
    e = np.array([0.3, -0.4, 1.2])
    q = euler_to_quat(*e)
    np.testing.assert_allclose(quat_to_euler(q), e, atol=1e-14)
    np.testing.assert_allclose(quat_to_dcm(q), rot_z(e[2]) @ rot_y(e[1]) @ rot_x(e[0]), atol=1e-15)
    # pitched up by 180 deg with zeros of negative sign: roll and yaw in (-180, 180] read +180, as in a loop
    np.testing.assert_array_equal(quat_to_euler(np.array([-0.0, 0.0, 1.0, -0.0])), [np.pi, 0.0, np.pi])


def test_load_table_interpolates_periodically_with_shift():
    """The spline passes through the table, is 1/f periodic, and the phase shift moves it."""
    n = 36
    phase = np.arange(n) / n
    loads = np.zeros((n, 6))
    loads[:, 0] = np.sin(2 * np.pi * phase)
    loads[:, 2] = -1.0 + np.cos(2 * np.pi * phase)
    loads[:, 4] = 0.1 * np.sin(4 * np.pi * phase)
    table = LoadTable(phase, loads, 5.0)
    for k in (0, 7, 35):
        F, M = table.at_time(phase[k] / 5.0 + 3 / 5.0)
        np.testing.assert_allclose(np.r_[F, M], loads[k], atol=1e-13)
    # between samples the periodic cubic spline of a sinusoid is accurate to ~(2π/n)^4
    F, _ = table.at_time(0.0137)
    assert F[0] == pytest.approx(np.sin(2 * np.pi * 5.0 * 0.0137), abs=2e-4)
    shifted = LoadTable(phase, loads, 5.0, phase_shift=np.pi / 2)
    np.testing.assert_allclose(shifted.at_time(0.0)[0], table.at_time(0.05)[0], atol=1e-13)
    F_mean, _ = table.mean()
    assert F_mean[2] == pytest.approx(-1.0, abs=1e-12)
    # moments given about a point r are transferred to O: M_O = M_r + r × F
    moved = LoadTable(phase, loads, 5.0, reference=np.array([0.02, 0.0, 0.01]))
    F, M = moved.at_time(0.01)
    F0, M0 = table.at_time(0.01)
    np.testing.assert_allclose(M, M0 + np.cross([0.02, 0.0, 0.01], F0), atol=1e-15)


def _ctx(velocity, omega=np.zeros(3), wings=None):
    return LoadContext(0.0, np.zeros(3), np.eye(3), np.asarray(velocity, float), np.asarray(omega, float), wings)


def test_quasi_steady_steady_translation_matches_strip_sum():
    """A rectangular wing pair at rest relative to the body, flying at U and incidence α: every
    strip sees the same flow, so F = q S (C_L n_L + C_D n_D) with the flat-plate coefficients,
    the moment about O that of that force at the quarter chord, and no side force / roll / yaw."""
    U, alpha, chord, span = 8.0, np.radians(6.0), 0.08, 0.2
    qs = QuasiSteadyLoads(Strips.from_edges(np.linspace(0, span, 9), np.zeros(8), np.full(8, -chord)),
                          air_density=1.2, lift_slope=5.5, cd0=0.03, cd90=1.8)
    wings = ((np.eye(3), np.zeros(3), np.array([0.01, 0.02, 0.0]), 1),
             (np.eye(3), np.zeros(3), np.array([0.01, -0.02, 0.0]), -1))
    F, M = qs(_ctx([U * np.cos(alpha), 0.0, U * np.sin(alpha)], wings=wings))
    q, S = 0.5 * 1.2 * U**2, 2 * span * chord
    CL, CD = 5.5 * np.sin(alpha) * np.cos(alpha), 0.03 + 1.8 * np.sin(alpha) ** 2
    X = q * S * (CL * np.sin(alpha) - CD * np.cos(alpha))
    Z = -q * S * (CL * np.cos(alpha) + CD * np.sin(alpha))
    np.testing.assert_allclose(F, [X, 0.0, Z], rtol=1e-13, atol=1e-15)
    x_qc = 0.01 - 0.25 * chord
    np.testing.assert_allclose(M, [0.0, -x_qc * Z, 0.0], rtol=1e-13, atol=1e-15)


def test_quasi_steady_flapping_downstroke_gives_thrust():
    """A wing moving down through the air in forward flight tilts its lift forward (Knoller–
    Betz effect): on the downstroke of the right wing (ω_rel = -φ̇ e_x with φ̇ < 0) Fx > 0."""
    qs = QuasiSteadyLoads(Strips.from_edges(np.linspace(0, 0.2, 11), np.zeros(10), np.full(10, -0.08)),
                          cd0=0.0, cd90=0.0)
    down = ((np.eye(3), np.array([5.0, 0.0, 0.0]), np.zeros(3), 1),)   # -φ̇ = 5 rad/s: tip moving down
    F, M = qs(_ctx([6.0, 0.0, 0.0], wings=down))
    assert F[0] > 0.0 and F[2] < 0.0
    # and the roll moment of the right wing's lift is to port (negative L): lift -z at +y
    assert M[0] < 0.0


def test_quasi_steady_body_rates_damp_roll_pitch_and_yaw():
    """The body's rates enter every strip's velocity as omega x r: a rolling, pitching or yawing vehicle meets air
    that opposes the rotation, L_p < 0, M_q < 0 and N_r < 0 (finite differences of the loads about O at 8 m/s, 6
    degrees; the strips' quarter chord 70 mm behind O). With the rates' sign reversed (v - omega x r) every test of
    the model passed (a review); these fail."""
    qs = QuasiSteadyLoads(Strips.from_edges(np.linspace(0, 0.2, 11), np.zeros(10), np.full(10, -0.08)),
                          air_density=1.2, lift_slope=5.0, cd0=0.05, cd90=1.5)
    wings = ((np.eye(3), np.zeros(3), np.array([-0.05, 0.02, 0.0]), 1),
             (np.eye(3), np.zeros(3), np.array([-0.05, -0.02, 0.0]), -1))
    v = 8.0 * np.array([np.cos(np.radians(6.0)), 0.0, np.sin(np.radians(6.0))])
    h = 1e-3

    def moment(axis, rate):
        omega = np.zeros(3)
        omega[axis] = rate
        return qs(_ctx(v, omega, wings))[1][axis]

    for axis in range(3):
        derivative = (moment(axis, h) - moment(axis, -h)) / (2 * h)
        assert derivative < 0.0, ("LMN"[axis], derivative)


def test_massless_wings_hinge_reactions_are_their_aerodynamic_loads():
    """A massless wing carries nothing but its own air load, so the body holds it against exactly that: the hinge
    force is -F_W and the moment about the hinge -(M_W - h x F_W) (stability.multibody.hinge_history with the
    quasi-steady loads' wing_loads), at every sample of a short flight of the bundled case with the wings' mass
    moved into the body. With the air load added instead of subtracted every test passed (a review)."""
    import tomllib

    from casedata import CASES
    from fsi.case import parse_case
    from fsi.stages.dynamics import build_loads, build_model, initial_vector
    from stability.multibody import _load_context, _wing_terms, hinge_history, simulate

    data = tomllib.loads((CASES / "multibody-forward-flight-quasi-steady.toml").read_text())
    data["dynamics"].update(wing_mass=0.0, wing_inertia=[0.0, 0.0, 0.0], body_mass=0.13)
    data["kinematics"].update(pitch_amplitude_deg=15.0, pitch_axis_chord_fraction=0.3)
    case = parse_case(data, CASES / "multibody-forward-flight-quasi-steady.toml")
    model, offset = build_model(case)
    loads, _ = build_loads(case, offset)
    trajectory = simulate(model, initial_vector(case), 0.05, loads, t_eval=np.linspace(0.0, 0.05, 11))
    force, moment, _ = hinge_history(model, trajectory, loads)
    for k, t in enumerate(trajectory.t):
        y = trajectory.state(k)
        ctx = _load_context(model, t, y, [_wing_terms(w, t) for w in model.wings], quat_to_dcm(y[3:7]))
        for i, wing in enumerate(model.wings):
            F, M = loads.wing_loads(ctx, i)
            scale = np.abs(F).max()
            np.testing.assert_allclose(force[k, i], -F, rtol=0, atol=1e-9 * scale)
            np.testing.assert_allclose(moment[k, i], -(M - np.cross(wing.hinge, F)), rtol=0, atol=1e-9 * scale)
