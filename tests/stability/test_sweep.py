"""CG transfer and CG sweep (stability/sweep.py).

Transfer: a synthetic vehicle whose force acts at a known point; moments about
any point are computed directly with a 3-D cross product (r x F), derivatives
fitted from those, and compared with the transferred derivatives (exact algebra,
1e-9). Sweep: the critical CG, where the largest real part crosses zero, is
found independently by brentq on the roots of the hand-expanded characteristic
quartic (test_longitudinal._char_poly) and must agree to the 1e-6-of-range
bisection tolerance the issue asks for.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from stability.derivatives import Sample, fit_derivatives, mirrored, perturbation_plan, stability_to_body
from stability.longitudinal import Derivatives, FlightCondition, analyse
from stability.sweep import CGModel, shifted_inertia, sweep_cg, transfer_derivatives, shift_in_stability_axes

from test_longitudinal import _char_poly  # the hand-expanded quartic (same folder, rootdir import)

U0, ALPHA0 = 4.0, np.radians(4.0)


def force_model(moment_ref_body):
    """Body-axis forces of a 'wing' whose aerodynamic centre moves with the perturbation,
    moments about moment_ref_body = (x, z) [m] from r x F."""
    def f(U, a):
        u = U * np.cos(a - ALPHA0) - U0
        w = U * np.sin(a - ALPHA0)
        Xs = -0.01 * u + 0.004 * w
        Zs = -0.392 - 0.09 * u - 0.15 * w
        Xb, Zb = stability_to_body(Xs, Zs, ALPHA0)
        centre = np.array([-0.03 + 0.002 * u, 0.0, 0.01 - 0.003 * w])  # point of action, body axes
        couple = 0.001 * u - 0.0004 * w
        r = centre - np.array([moment_ref_body[0], 0.0, moment_ref_body[1]])
        M = np.cross(r, [Xb, 0.0, Zb])[1] + couple
        return Xb, Zb, M
    return f


def fitted(ref):
    f = force_model(ref)
    plan = perturbation_plan(U0, ALPHA0, mirrored([0.1, 0.2]), np.radians(mirrored([0.5, 1.0])))
    return fit_derivatives([Sample(p, *f(p.velocity, p.angle_of_attack)) for p in plan], ALPHA0).derivatives


def test_transfer_equals_direct_fit_about_new_cg():
    old, new = (0.0, 0.0), (-0.05, 0.02)
    d_old = fitted(old)
    d_new = fitted(new)
    moved = transfer_derivatives(d_old, shift_in_stability_axes((new[0] - old[0], new[1] - old[1]), ALPHA0))
    # the fits are linear in the samples, the transfer exact for the moment of each sample;
    # the moment arm's own dependence on u, w makes Mu, Mw nonlinear, the same on both sides
    for k in ("Xu", "Xw", "Zu", "Zw", "Mu", "Mw"):
        assert getattr(moved, k) == pytest.approx(getattr(d_new, k), rel=1e-9, abs=1e-15)  # measured 3e-15
    assert abs(d_new.Mu - d_old.Mu) > 1e-3  # the shift matters


def test_pitch_rate_transfer_by_velocity_reparametrisation():
    # A model linear in (u, w, q) about P; forces about P' from u = u' - q dz, w = w' + q dx.
    d = Derivatives(Xu=-0.01, Xw=0.004, Zu=-0.09, Zw=-0.15, Mu=0.002, Mw=-0.0009, Xq=0.001, Zq=-0.003, Mq=-4e-4)
    dx, dz = 0.04, -0.01
    J = np.array([[d.Xu, d.Xw, d.Xq], [d.Zu, d.Zw, d.Zq], [d.Mu, d.Mw, d.Mq]])
    T_vel = np.array([[1, 0, -dz], [0, 1, dx], [0, 0, 1.0]])  # (u, w, q) of P from (u', w', q)
    T_mom = np.array([[1, 0, 0], [0, 1, 0], [-dz, dx, 1.0]])  # (X, Z, M') from (X, Z, M)
    expected = T_mom @ J @ T_vel
    got = transfer_derivatives(d, (dx, dz), pitch_rate=True)
    np.testing.assert_allclose(
        [[got.Xu, got.Xw, got.Xq], [got.Zu, got.Zw, got.Zq], [got.Mu, got.Mw, got.Mq]], expected, rtol=1e-12, atol=1e-15)


D_REF = Derivatives(Xu=-0.06, Xw=0.02, Zu=-0.9, Zw=-1.4, Mu=0.004, Mw=-0.006)
FC = FlightCondition(mass=0.279, pitch_inertia=1.5e-3, U0=14.0)


@pytest.mark.parametrize("inertia", ["held", "parallel-axis"])
def test_sweep_matches_direct_matrices_and_finds_critical_cg(inertia):
    model = CGModel(D_REF, FC, cg_ref=(-0.05, 0.0), alpha0=ALPHA0, inertia=inertia)
    res = sweep_cg(model, "x", -0.3, -0.05, 1000)
    assert res.values.size == 1000 and res.eigenvalues.shape == (1000, 4)
    for i in (0, 417, 999):  # the vectorised stack equals the one-point construction
        lam = np.linalg.eigvals(model.matrix_at("x", res.values[i]))
        np.testing.assert_allclose(sorted(lam, key=lambda z: (-z.real, -z.imag)), res.eigenvalues[i], rtol=1e-9, atol=1e-12)
    assert len(res.critical) >= 1

    def max_real(x):
        shift = (x - model.cg_ref[0], 0.0)
        d = transfer_derivatives(D_REF, shift_in_stability_axes(shift, ALPHA0))
        fc = FlightCondition(FC.mass, shifted_inertia(FC.pitch_inertia, FC.mass, shift, inertia), FC.U0)
        return np.max(np.roots(_char_poly(d, fc, False)).real)

    tol = 1e-6 * 0.25
    for xc in res.critical:
        i = np.searchsorted(res.values, xc)
        ref = brentq(max_real, res.values[i - 1], res.values[i], xtol=1e-12)
        assert abs(xc - ref) <= tol
    # stability changes across each critical value, consistently with the eigen-analysis
    xc = res.critical[0]
    before = analyse(model.matrix_at("x", xc - 1e-3), FC.U0, 0.1).stable
    after = analyse(model.matrix_at("x", xc + 1e-3), FC.U0, 0.1).stable
    assert before != after


def test_inertia_modes():
    assert shifted_inertia(1e-3, 0.2, (0.03, 0.04), "held") == 1e-3
    assert shifted_inertia(1e-3, 0.2, (0.03, 0.04), "parallel-axis") == pytest.approx(1e-3 + 0.2 * 0.0025)
    with pytest.raises(ValueError):
        shifted_inertia(1e-3, 0.2, (0.0, 0.0), "other")


@pytest.mark.parametrize("root, expected", [(lambda v: v, [0.0]), (lambda v: -v * v, []),
                                            (lambda v: np.where(np.abs(v) < 0.6, 0.0, v), [-0.5])])
def test_a_grid_point_on_the_stability_boundary_is_one_crossing(monkeypatch, root, expected):
    """A grid value where the largest real part is exactly 0 is a crossing once, not once for each interval beside
    it; touching 0 and turning back is no crossing (a run of zeros counts at its first point)."""
    import stability.sweep as sweep

    def matrices(model, axis, values):  # diagonal matrices whose largest eigenvalue is root(value)
        out = np.zeros((values.size, 4, 4))
        out[:, 0, 0] = root(values)
        out[:, 1, 1] = out[:, 2, 2] = out[:, 3, 3] = -5.0
        return out

    monkeypatch.setattr(sweep, "_matrices", matrices)
    res = sweep.sweep_cg(CGModel(D_REF, FC, cg_ref=(-0.05, 0.0), alpha0=ALPHA0), "x", -1.0, 1.0, 5)
    assert res.critical == pytest.approx(expected, abs=1e-12) and len(res.critical_direction) == len(expected)
    assert all(d == "destabilising" for d in res.critical_direction)


# A quasi-steady wing and tail (body axes from the wing-root leading edge, x forward, z down): the wing's lift and
# drag scale with the dynamic pressure, plus a lift and a thrust of the flapping that do not (so that Zu is not
# 2 Z0 / U and Mu is not 0 at the trim); the tail's lift in the wing's downwash scales with it, its incidence the trim
# device; a thrust along the body x axis through the CG holds X = 0.
RHO, MASS, G = 1.225, 0.11, 9.81
WING = dict(x=-0.025, z=-0.004, area=0.05, slope=4.5, incidence=np.radians(2.0), cd0=0.02, k=0.06)
TAIL = dict(x=-0.21, z=-0.01, area=0.012, slope=3.5, downwash=0.35)
FLAP = dict(lift=0.35, thrust=0.05)  # N, acting at the wing's centre


def _forces(velocity, alpha, tail_incidence, thrust, cg):
    """(X, Z) [N] in the axes of the velocity (stability axes of this state: x along it, z down), M [N m] about
    ``cg`` (x, z) body, of the vehicle flying at ``velocity`` [m/s], body angle of attack ``alpha`` [rad]."""
    q = 0.5 * RHO * velocity**2
    lift_dir = np.array([np.sin(alpha), -np.cos(alpha)])  # body (x, z) of lift and drag's directions
    drag_dir = -np.array([np.cos(alpha), np.sin(alpha)])
    cl_w = WING["slope"] * (alpha + WING["incidence"])
    wing = (q * WING["area"] * cl_w + FLAP["lift"]) * lift_dir + q * WING["area"] * (
        WING["cd0"] + WING["k"] * cl_w**2) * drag_dir + FLAP["thrust"] * np.array([1.0, 0.0])
    tail = q * TAIL["area"] * TAIL["slope"] * (alpha * (1.0 - TAIL["downwash"]) + tail_incidence) * lift_dir
    propulsion = np.array([thrust, 0.0])  # along the body x axis, through the CG
    arm = lambda x, z: np.array([x - cg[0], z - cg[1]])  # noqa: E731
    moment = sum(a[1] * f[0] - a[0] * f[1] for a, f in ((arm(WING["x"], WING["z"]), wing),
                                                         (arm(TAIL["x"], TAIL["z"]), tail)))  # (r x F)_y
    total = wing + tail + propulsion
    c, s = np.cos(alpha), np.sin(alpha)
    return c * total[0] + s * total[1], -s * total[0] + c * total[1], moment  # body -> the velocity's axes


def _trimmed(cg, velocity=5.0):
    """(alpha0, tail incidence, thrust) of level flight at ``velocity``: X = 0, Z = -m g, M = 0 about ``cg``."""
    from scipy.optimize import fsolve

    def residual(v):
        X, Z, M = _forces(velocity, v[0], v[1], v[2], cg)
        return [X, Z + MASS * G, M]

    solution = fsolve(residual, [0.05, 0.0, 0.1], xtol=1e-13)
    assert np.max(np.abs(residual(solution))) < 1e-12
    return solution


def _derivatives(cg, velocity=5.0, h=1e-4):
    """Derivatives (central differences of u, w in the trim's stability axes) of the vehicle trimmed at ``cg``, and
    its alpha0."""
    alpha0, tail_incidence, thrust = _trimmed(cg, velocity)

    def at(u, w):  # forces in the trim's stability axes at the perturbed velocity (the body's attitude held)
        V, da = np.hypot(velocity + u, w), np.arctan2(w, velocity + u)
        X, Z, M = _forces(V, alpha0 + da, tail_incidence, thrust, cg)
        c, s = np.cos(da), np.sin(da)  # the perturbed velocity's axes turned by da from the trim's
        return np.array([c * X - s * Z, s * X + c * Z, M])

    du = (at(h, 0.0) - at(-h, 0.0)) / (2 * h)
    dw = (at(0.0, h) - at(0.0, -h)) / (2 * h)
    return Derivatives(Xu=du[0], Xw=dw[0], Zu=du[1], Zw=dw[1], Mu=du[2], Mw=dw[2]), alpha0


def test_a_cg_moved_with_the_tail_trimming_again_gives_the_retrimmed_vehicles_derivatives():
    """A CG 10 mm aft (a fifth of the chord), the vehicle trimmed again there by its tail's incidence: the sweep's
    dynamic-pressure retrim gives that vehicle's Mu within 1 % of the term it adds (the first order of the shift),
    the moved derivatives alone miss it by all of it."""
    cg1, cg2 = (-0.03, 0.0), (-0.04, 0.0)
    d1, alpha1 = _derivatives(cg1)
    d2, _ = _derivatives(cg2)
    fc = FlightCondition(MASS, 4e-4, 5.0, G)
    raw = CGModel(d1, fc, cg_ref=cg1, alpha0=alpha1)._at("x", cg2[0])[0]
    moved = CGModel(d1, fc, cg_ref=cg1, alpha0=alpha1, retrim="dynamic-pressure")._at("x", cg2[0])[0]
    term = moved.Mu - raw.Mu  # -2 M0' / U0
    assert abs(term) > 0.5 * abs(d2.Mu - d1.Mu)  # the retrim is most of the change
    assert moved.Mu == pytest.approx(d2.Mu, abs=0.01 * abs(term))
    assert abs(raw.Mu - d2.Mu) > 0.9 * abs(term)
    # what the retrim holds: Mw as moved, the classic static margin, to first order (3.4 % off at this shift, the
    # trim's attitude 0.94 degrees lower behind it); Zu and Zw within 0.3 %; Xu and Xw not (11 % and 4.6 %: the
    # attitude's drag polar), as stability/sweep.py says
    assert moved.Mw == pytest.approx(d2.Mw, abs=0.05 * abs(d2.Mw - d1.Mw))
    assert moved.Zu == pytest.approx(d2.Zu, rel=3e-3) and moved.Zw == pytest.approx(d2.Zw, rel=3e-3)
    assert 0.05 < abs(moved.Xu / d2.Xu - 1.0) < 0.15 and 0.02 < abs(moved.Xw / d2.Xw - 1.0) < 0.08
    # a CG moved 10 mm down instead: the body z shift is along x too in the trim's stability axes (alpha0 9.6 deg)
    cg3 = (-0.03, 0.01)
    d3, _ = _derivatives(cg3)
    model = CGModel(d1, fc, cg_ref=cg1, alpha0=alpha1, retrim="dynamic-pressure")
    low = model._at("z", cg3[1])[0]
    raw_low = CGModel(d1, fc, cg_ref=cg1, alpha0=alpha1)._at("z", cg3[1])[0]
    assert low.Mu == pytest.approx(d3.Mu, abs=0.02 * abs(low.Mu - raw_low.Mu))
    assert abs(raw_low.Mu - d3.Mu) > 0.9 * abs(low.Mu - raw_low.Mu)
    # a constant trim moment (no retrim term) leaves the moved derivatives as they are
    assert CGModel(d1, fc, cg_ref=cg1, alpha0=alpha1, retrim="none")._at("x", cg2[0])[0] == raw
    with pytest.raises(ValueError):
        CGModel(d1, fc, cg_ref=cg1, alpha0=alpha1, retrim="other")._at("x", cg2[0])


def test_the_sweep_retrims_by_the_cases_own_trim_device():
    """[stability] cg_sweep retrim = "trim-device" (the default): a [tail] incidence among the trim's unknowns takes
    the shift's moment up as a load scaling with the dynamic pressure (the dove cases); a given trim or the tunable
    tail's constant moment changes no derivative (the given-derivatives case); a value given is used as given."""
    import tomllib

    from casedata import CASES
    from fsi.case import load_case, parse_case
    from fsi.errors import UserError
    from fsi.stages.sweep import retrim_mode
    from stability.sweep import retrimmed

    assert retrim_mode(load_case(CASES / "dove-rigid.toml")) == "dynamic-pressure"
    assert retrim_mode(load_case(CASES / "given-derivatives.toml")) == "none"
    data = tomllib.loads((CASES / "dove-rigid.toml").read_text())
    data["stability"]["cg_sweep"]["retrim"] = "none"
    assert retrim_mode(parse_case(data, CASES / "dove-rigid.toml")) == "none"
    data["stability"]["cg_sweep"]["retrim"] = "trim-device"
    data["trim"]["unknowns"] = ["velocity"]  # the tail at its fixed incidence: no device, M left as it is
    data["trim"]["tail"] = False
    assert retrim_mode(parse_case(data, CASES / "dove-rigid.toml")) == "none"
    del data["tail"]  # the tunable tail's constant moment
    data["trim"]["tail"] = True
    assert retrim_mode(parse_case(data, CASES / "dove-rigid.toml")) == "none"
    # in hover a tail's trim load follows no flight speed: none, and the dynamic pressure's refused by name
    assert retrim_mode(load_case(CASES / "dove-rigid.toml"), velocity=0.0) == "none"
    data["stability"]["cg_sweep"]["retrim"] = "dynamic-pressure"
    with pytest.raises(UserError, match=r"retrim = 'dynamic-pressure' needs a flight speed"):
        retrim_mode(parse_case(data, CASES / "dove-rigid.toml"), velocity=0.0)
    with pytest.raises(ValueError, match="needs a flight speed"):
        retrimmed(D_REF, FlightCondition(0.1, 1e-4, 0.0), (0.01, 0.0), "dynamic-pressure")
