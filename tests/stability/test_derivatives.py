"""Derivative fits from perturbed runs (stability/derivatives.py).

The synthetic "vehicle" returns body-axis forces built from known stability-axis
derivatives, so the fit must return them: exactly (round-off, 1e-9) for a
linear model, and also for a mild quadratic term because the steps are
symmetric (odd moments vanish: least squares slope = central difference, which
is blind to even terms). Central differences on a smooth nonlinear model
converge as O(h^2) (Taylor series): halving h divides the error by ~4.
"""

import numpy as np
import pytest

from stability.derivatives import (
    Sample,
    body_to_stability,
    central_difference,
    fit_derivatives,
    mirrored,
    perturbation_plan,
    stability_to_body,
)

U0, ALPHA0 = 4.0, np.radians(4.0)
TRUE = {"Xu": -0.012, "Xw": 0.0043, "Zu": -0.094, "Zw": -0.151, "Mu": 0.0021, "Mw": -0.00087}
F0 = (0.0, -0.392, 0.0)  # trim forces in stability axes: X = 0, Z = -m g, M = 0


def make_model(quad=0.0, cubic=0.0):
    """(U, alpha) -> body-axis (X, Z, M) from stability-axis derivatives (+ even/odd nonlinear terms)."""
    def f(U, alpha):
        u = U * np.cos(alpha - ALPHA0) - U0  # velocity perturbation in the trim stability axes
        w = U * np.sin(alpha - ALPHA0)
        out = []
        for k, F in zip("XZM", F0):
            val = F + TRUE[k + "u"] * u + TRUE[k + "w"] * w
            val += quad * abs(TRUE[k + "u"]) * (u * u + w * w) + cubic * abs(TRUE[k + "u"]) * (u**3 + w**3)
            out.append(val)
        Xb, Zb = stability_to_body(out[0], out[1], ALPHA0)
        return Xb, Zb, out[2]
    return f


def run_plan(f, du=(0.2, 0.4), da_deg=(0.5, 1.0)):
    plan = perturbation_plan(U0, ALPHA0, mirrored(du), np.radians(mirrored(da_deg)))
    return [Sample(p, *f(p.velocity, p.angle_of_attack)) for p in plan]


def test_plan_holds_attitude_and_perturbs_in_stability_axes():
    plan = perturbation_plan(U0, ALPHA0, mirrored([0.3]), np.radians(mirrored([2.0])))
    assert [p.series for p in plan] == ["trim", "u", "u", "w", "w"]
    for p in plan:
        u = p.velocity * np.cos(p.angle_of_attack - ALPHA0) - U0
        w = p.velocity * np.sin(p.angle_of_attack - ALPHA0)
        if p.series == "u":
            assert (u, w) == (pytest.approx(p.value), pytest.approx(0.0, abs=1e-15))
        if p.series == "w":  # w = U tan(d_alpha) at fixed u
            assert (u, w) == (pytest.approx(0.0, abs=1e-14), pytest.approx(p.value))
            assert p.value == pytest.approx(U0 * np.tan(np.sign(p.value) * np.radians(2.0)))


def test_linear_model_recovered_exactly():
    fit = fit_derivatives(run_plan(make_model()), ALPHA0)
    for k, v in TRUE.items():
        assert getattr(fit.derivatives, k) == pytest.approx(v, rel=1e-9, abs=1e-15)
        assert fit.r2[k] == pytest.approx(1.0, abs=1e-12)
        assert np.max(np.abs(fit.fits[k].residuals)) < 1e-12
    assert fit.warnings == []


def test_mild_quadratic_model_recovered_and_flagged_only_when_strong():
    fit = fit_derivatives(run_plan(make_model(quad=0.05)), ALPHA0)
    for k, v in TRUE.items():
        assert getattr(fit.derivatives, k) == pytest.approx(v, rel=1e-9, abs=1e-14)
    assert all(r2 > 0.99 for r2 in fit.r2.values()) and fit.warnings == []
    strong = fit_derivatives(run_plan(make_model(quad=20.0)), ALPHA0)
    assert min(strong.r2.values()) < 0.99
    # a pure even term: curved, and the slope is still exact (symmetric steps)
    assert strong.warnings and all("curved" in w for w in strong.warnings)
    for k, v in TRUE.items():
        assert getattr(strong.derivatives, k) == pytest.approx(v, rel=1e-9, abs=1e-14)
    # an odd term biases the slope: not linear
    odd = fit_derivatives(run_plan(make_model(cubic=2000.0)), ALPHA0)
    assert odd.warnings and any("not linear" in w for w in odd.warnings)
    # trim and two steps: a parabola fits any three points, so a curvature cannot be told from runs that are not
    # smooth; the warning says so instead of calling the series curved with R^2 = 1 for the parabola (a user's trial
    # read that as reassurance where a tail in the wake made Mu take either sign with the steps)
    three = fit_derivatives(run_plan(make_model(quad=20.0), du=(0.4,), da_deg=(1.0,)), ALPHA0)
    assert three.warnings and all("with three points a parabola fits any series" in w for w in three.warnings)
    assert not any("curved" in w for w in three.warnings)


def test_central_differences_converge_with_step_size():
    # Odd (cubic) terms bias a central difference by O(h^2); the error must fall ~4x per halving.
    f = make_model(cubic=3.0)
    errors = []
    for h in (0.4, 0.2, 0.1, 0.05):
        Xp = body_to_stability(*f(U0 + h, ALPHA0)[:2], ALPHA0)[0]
        Xm = body_to_stability(*f(U0 - h, ALPHA0)[:2], ALPHA0)[0]
        errors.append(abs(central_difference(Xp, Xm, h) - TRUE["Xu"]))
        # the one-step-each-side least-squares fit is the same central difference
        fit = fit_derivatives(run_plan(f, du=(h,), da_deg=(0.5,)), ALPHA0)
        assert fit.derivatives.Xu == pytest.approx(central_difference(Xp, Xm, h), rel=1e-10)
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 4.0, rtol=1e-6)
    assert errors[-1] < 1e-2 * abs(TRUE["Xu"])


def test_pitch_rate_series_gives_q_derivatives():
    q_true = {"Xq": 0.0011, "Zq": -0.0032, "Mq": -4.1e-4}
    lin = make_model()

    def f(U, a, q):
        Xb, Zb, M = lin(U, a)
        Xs, Zs = body_to_stability(Xb, Zb, ALPHA0)
        Xb, Zb = stability_to_body(Xs + q_true["Xq"] * q, Zs + q_true["Zq"] * q, ALPHA0)
        return Xb, Zb, M + q_true["Mq"] * q

    plan = perturbation_plan(U0, ALPHA0, [-0.2, 0.2], np.radians([-0.5, 0.5]), pitch_rate_steps=[-0.5, 0.5])
    assert [p.series for p in plan].count("q") == 2
    fit = fit_derivatives([Sample(p, *f(p.velocity, p.angle_of_attack, p.pitch_rate)) for p in plan], ALPHA0)
    assert fit.pitch_rate
    for k, v in {**TRUE, **q_true}.items():
        assert getattr(fit.derivatives, k) == pytest.approx(v, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("alpha_deg", [-8.0, 4.0, 25.0])
def test_wind_axis_lift_and_drag_are_minus_z_and_minus_x_in_stability_axes(alpha_deg):
    """Independent of the module's rotation: a body flying at incidence alpha (body axes x forward, z down) moves
    with v = U (cos alpha, 0, sin alpha); drag D opposes v and lift L is normal to it, upward. Their body-axis
    components taken to the stability axes of that alpha are X = -D, Z = -L exactly; the synthetic models above
    are built with the module's own stability_to_body, so they would pass with its angle's sign flipped."""
    a = np.radians(alpha_deg)
    lift, drag = 0.73, 0.11
    v = np.array([np.cos(a), np.sin(a)])  # (x, z) direction of flight in body axes
    up = np.array([np.sin(a), -np.cos(a)])  # normal to it, towards -z at alpha = 0
    Xb, Zb = -drag * v + lift * up
    np.testing.assert_allclose(body_to_stability(Xb, Zb, a), (-drag, -lift), rtol=0, atol=1e-15)
    np.testing.assert_allclose(stability_to_body(-drag, -lift, a), (Xb, Zb), rtol=0, atol=1e-15)
