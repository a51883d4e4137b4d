"""Trim search on a synthetic smooth force model (stability/trim.py).

The model is given in wind axes with closed-form equilibria:
thrust - drag X_w = T - k U^2 (1 + e alpha^2), lift L = l U^2 (alpha + a0),
M = m0 - m1 alpha (the tail cancels it). Velocity trim at fixed alpha has the
root U* = sqrt(T / (k (1 + e alpha^2))) and mass L(U*)/g; the tolerance checks
are the [trim] force tolerance itself (what the user asks for). A residual |X| <= tol
leaves the root off by at most tol / |dX/dU| (dX/dU = -2 k U (1 + e alpha^2), about
-0.2 N s/m here: 5e-8 m/s, 1e-8 relative, for tol = 1e-8), so rel=1e-6 on the unknowns
and the mass is that bound with a factor 100 for the conditioning of the two-unknown case.
"""

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from stability.derivatives import stability_to_body
from stability.trim import FailedRun, TrimError, TrimSettings, trim

T, K, E, LL, A0, G = 0.5, 0.02, 10.0, 0.03, 0.02, 9.81


class Model:
    def __init__(self, thrust=T):
        self.calls = 0
        self.thrust = thrust

    def wind(self, U, a):
        return self.thrust - K * U * U * (1 + E * a * a), -LL * U * U * (a + A0)

    def __call__(self, U, a):
        self.calls += 1
        Xw, Zw = self.wind(U, a)
        Xb, Zb = stability_to_body(Xw, Zw, a)  # wind axes of (U, a) -> body axes
        return Xb, Zb, 1e-3 - 1e-2 * a


def test_velocity_trim_with_mass_from_lift():
    f = Model()
    a = np.radians(4.0)
    s = TrimSettings(unknowns=("velocity",), velocity_bounds=(0.5, 30.0), force_tolerance=1e-8)
    r = trim(f, 10.0, a, s)
    U_star = np.sqrt(T / (K * (1 + E * a * a)))
    assert r.converged and abs(r.residual["X"]) <= 1e-8
    assert r.velocity == pytest.approx(U_star, rel=1e-6)
    assert r.mass == pytest.approx(LL * U_star**2 * (a + A0) / G, rel=1e-6)
    assert r.residual["Z"] == pytest.approx(0.0, abs=1e-12)
    assert r.tail_moment == pytest.approx(-(1e-3 - 1e-2 * a)) and r.residual["M"] == 0.0
    assert f.calls == len(r.evaluations) <= s.max_evaluations  # every evaluation cached


def test_alpha_trim_with_mass_from_lift():
    f = Model()
    U = 4.5
    s = TrimSettings(unknowns=("angle_of_attack",), alpha_bounds=(0.0, np.radians(30)), force_tolerance=1e-9)
    r = trim(f, U, np.radians(5.0), s)
    a_star = np.sqrt((T / (K * U * U) - 1) / E)
    assert r.converged and abs(r.residual["X"]) <= 1e-9
    assert r.angle_of_attack == pytest.approx(a_star, rel=1e-6)


def test_two_unknowns_with_given_mass_newton():
    f = Model()
    mass = 0.01  # weight 0.098 N; lift at X = 0 peaks at ~0.13 N, so a solution exists
    s = TrimSettings(unknowns=("velocity", "angle_of_attack"), mass=mass, force_tolerance=1e-9,
                     velocity_bounds=(0.5, 30.0), alpha_bounds=(np.radians(-5), np.radians(30)))
    r = trim(f, 4.0, np.radians(10.0), s)
    assert r.converged and abs(r.residual["X"]) <= 1e-9 and abs(r.residual["Z"]) <= 1e-9

    def eqs(x):
        Xw, Zw = f.wind(*x)
        return [Xw, Zw + mass * G]
    ref = fsolve(eqs, [4.0, np.radians(10.0)], xtol=1e-13)
    assert r.velocity == pytest.approx(ref[0], rel=1e-6)
    assert r.angle_of_attack == pytest.approx(ref[1], rel=1e-6)
    assert r.mass == mass and f.calls == len(r.evaluations) < 30


def test_no_equilibrium_reports_scanned_values():
    f = Model(thrust=100.0)  # thrust exceeds drag at every speed in the bounds
    s = TrimSettings(unknowns=("velocity",), velocity_bounds=(1.0, 20.0), scan_points=5)
    with pytest.raises(TrimError) as err:
        trim(f, 4.0, np.radians(4.0), s)
    msg = str(err.value)
    assert "no equilibrium" in msg and "exceeds zero" in msg and "thrust exceeds drag" in msg
    for U in np.linspace(1.0, 20.0, 5):
        assert f"{U:8.4f}" in msg  # the scanned speeds are shown
    assert len(err.value.evaluations) == 6  # 5 scan points + the start


def test_budget_and_bad_unknowns():
    s = TrimSettings(unknowns=("velocity",), max_evaluations=3, force_tolerance=1e-12)
    with pytest.raises(TrimError, match="budget"):
        trim(Model(), 4.0, np.radians(4.0), s)
    with pytest.raises(ValueError, match="from-lift"):
        trim(Model(), 4.0, 0.1, TrimSettings(unknowns=("velocity", "angle_of_attack")))
    # a given mass no run lifts (a user's trial raised the budget in vain): the message says how far the lift fell short
    heavy = TrimSettings(unknowns=("velocity", "angle_of_attack"), mass=10.0, max_evaluations=12,
                         velocity_bounds=(1.0, 12.0), alpha_bounds=(0.0, np.radians(20.0)))
    with pytest.raises(TrimError) as err:
        trim(Model(), 4.0, np.radians(4.0), heavy)
    most = max(-e["Z_wind"] for e in err.value.evaluations)
    assert most < 10.0 * G and f"at most {most:.4g} N" in str(err.value) and "from-lift" in str(err.value)
    # and which speeds the runs flew (a user's trial was told the trim may not exist where Newton from a slow start
    # had flown only a part of the bounds, the trim lying beyond)
    speeds = [e["velocity"] for e in err.value.evaluations]
    assert f"The runs flew U = {min(speeds):.4g} to {max(speeds):.4g} m/s" in str(err.value)
    # the weight is not an equation of a speed-only trim (X alone): no word of the lift then
    with pytest.raises(TrimError) as err:
        trim(Model(), 1.0, np.radians(4.0), TrimSettings(unknowns=("velocity",), mass=10.0, velocity_bounds=(0.5, 2.0)))
    assert "lift reached the weight" not in str(err.value)


def test_batch_evaluation_used_for_the_scan():
    f = Model()
    batches = []

    def batch(points):
        batches.append(len(points))
        return [f(*p) for p in points]

    r = trim(f, 4.0, np.radians(4.0), TrimSettings(scan_points=7, velocity_bounds=(0.5, 30.0)), batch=batch)
    assert r.converged and batches == [7]


def test_a_scan_run_that_fails_is_left_out_and_named():
    """A run of the scan that fails (FailedRun from the batch: a coupled wing beyond its limit at the upper bound) is
    left out: the root lies between the other points and the trim is the one without the failing point (the same
    Brent iterates, so the same result to the last bit), named in failed_scan and the message, and never flown
    again. Where the failed points leave fewer than two (the start, a single run before the scan, always flies), or
    no bracket, the trim says so, naming them; a failed run of a Newton step (two unknowns) ends the trim with its
    message."""
    a = np.radians(4.0)
    U_star = np.sqrt(T / (K * (1 + E * a * a)))  # 4.91 m/s
    bounds = (1.0, 9.0)

    def batch_failing(limit, model):
        def batch(points):
            return [FailedRun(f"diverged at U = {p[0]:g}") if p[0] > limit else model(*p) for p in points]
        return batch

    f = Model()
    s = TrimSettings(unknowns=("velocity",), velocity_bounds=bounds, scan_points=5, force_tolerance=1e-9)
    r = trim(f, 4.0, a, s, batch=batch_failing(8.0, f))
    assert r.converged and r.velocity == pytest.approx(U_star, rel=1e-6)
    assert r.failed_scan == [{"velocity": 9.0, "angle_of_attack_deg": pytest.approx(4.0),
                              "message": "diverged at U = 9"}]
    assert "U = 9 m/s" in r.message and "left out" in r.message
    assert all(e["velocity"] != 9.0 for e in r.evaluations)
    # the same search without the failing point's run: bounds (1, 7) scan 1, 3, 5, 7 as the first four of (1, 9)
    plain = trim(Model(), 4.0, a, TrimSettings(unknowns=("velocity",), velocity_bounds=(1.0, 7.0), scan_points=4,
                                                  force_tolerance=1e-9))
    assert r.velocity == plain.velocity and plain.failed_scan == []

    with pytest.raises(TrimError, match="fewer than two") as error:  # only the start (a single run) flies
        trim(Model(), 4.0, a, s, batch=batch_failing(0.5, Model()))
    assert "U = 1 m/s" in str(error.value) and "diverged at U = 9" in str(error.value)
    with pytest.raises(TrimError, match="no sign change") as error:  # 1, 3 and the start 4 m/s fly: below the root
        trim(Model(), 4.0, a, s, batch=batch_failing(3.5, Model()))
    assert "may lie where the runs failed" in str(error.value) and "U = 5 m/s" in str(error.value)
    assert "widen" not in str(error.value)
    # a run failing inside the range is left out as well; the failed runs count against the budget, and a failed
    # point is not flown again
    r = trim(Model(), 4.0, a, s, batch=lambda points: [FailedRun("no") if p[0] == 7.0 else Model()(*p) for p in points])
    assert r.velocity == pytest.approx(U_star, rel=1e-6) and [e["velocity"] for e in r.failed_scan] == [7.0]
    with pytest.raises(TrimError, match="budget"):
        trim(Model(), 4.0, a, TrimSettings(unknowns=("velocity",), velocity_bounds=bounds, scan_points=5,
                                           max_evaluations=5), batch=batch_failing(8.0, Model()))

    newton = TrimSettings(unknowns=("velocity", "angle_of_attack"), mass=0.01, force_tolerance=1e-9,
                          velocity_bounds=(0.5, 30.0), alpha_bounds=(np.radians(-5), np.radians(30)))
    with pytest.raises(TrimError, match="the runs? failed") as error:
        trim(Model(), 4.0, np.radians(10.0), newton, batch=lambda points: [FailedRun("no") for _ in points])
    assert "lift reached" not in str(error.value)  # the weight is not judged from the runs that flew before


def test_a_failed_scan_run_with_the_tail_incidence_as_an_unknown():
    """With the tail incidence as an unknown the scan flies at the starting incidence, the start among its points:
    a failed run there is left out too, and the trim balances the moment at the bracketed equilibrium."""
    f = TailModel()
    s = TrimSettings(unknowns=("velocity", "tail_incidence"), tail=False, velocity_bounds=(1.0, 9.0), scan_points=5,
                     force_tolerance=1e-9, moment_tolerance=1e-9)
    r = trim(f, 4.0, np.radians(4.0), s,
             batch=lambda points: [FailedRun("stopped") if p[0] > 8.0 else f(*p) for p in points])
    assert r.converged and abs(r.residual["M"]) <= 1e-9 and [e["velocity"] for e in r.failed_scan] == [9.0]
    assert r.failed_scan[0]["tail_incidence_deg"] == pytest.approx(0.0)


def test_two_unknowns_without_solution_says_so():
    # weight 0.196 N exceeds the largest lift the model gives with thrust = drag (~0.13 N)
    s = TrimSettings(unknowns=("velocity", "angle_of_attack"), mass=0.02, force_tolerance=1e-9,
                     velocity_bounds=(0.5, 30.0), alpha_bounds=(np.radians(-5), np.radians(30)))
    with pytest.raises(TrimError, match="no equilibrium"):
        trim(Model(), 4.0, np.radians(10.0), s)


def test_newton_evaluates_the_two_jacobian_columns_in_one_batch():
    """The two forward differences of a Newton step are independent runs: they go to the
    batch function together, so a parallel executor runs them at once."""
    f = Model()
    sizes = []

    def batch(points):
        sizes.append(len(points))
        return [f(U, a) for U, a in points]

    s = TrimSettings(unknowns=("velocity", "angle_of_attack"), mass=0.01, force_tolerance=1e-9,
                     velocity_bounds=(0.5, 30.0), alpha_bounds=(np.radians(-5), np.radians(30)))
    r = trim(f, 4.0, np.radians(10.0), s, batch=batch)
    assert r.converged and sizes and all(n == 2 for n in sizes)
    assert f.calls == len(r.evaluations)


class TailModel(Model):
    """The model with a tail whose incidence i_t adds lift and a nose-down moment: M = m0 - m1 alpha - m2 U^2 i_t,
    L += l_t U^2 i_t (the tail's lift at its arm)."""

    def __call__(self, U, a, it):
        self.calls += 1
        Xw, Zw = self.wind(U, a)
        Zw -= 0.004 * U * U * it
        Xb, Zb = stability_to_body(Xw, Zw, a)
        return Xb, Zb, 1e-3 - 1e-2 * a - 2e-3 * U * U * it


@pytest.mark.parametrize("unknowns, mass", [(("velocity", "tail_incidence"), None),
                                            (("velocity", "angle_of_attack", "tail_incidence"), 0.01)])
def test_tail_incidence_trims_the_moment(unknowns, mass):
    """With the tail incidence an unknown, M = 0 is solved with X = 0 (and Z = -m g): Newton on the residuals
    scaled by their tolerances; the result against scipy's fsolve of the same equations."""
    f = TailModel()
    s = TrimSettings(unknowns=unknowns, mass=mass, tail=False, force_tolerance=1e-9, moment_tolerance=1e-10,
                     velocity_bounds=(0.5, 30.0), alpha_bounds=(np.radians(-5), np.radians(30)))
    r = trim(f, 4.0, np.radians(4.0), s)
    assert r.converged and r.solved == (["X", "M"] if mass is None else ["X", "Z", "M"])
    assert abs(r.residual["X"]) <= 1e-9 and abs(r.residual["M"]) <= 1e-10 and r.tail_moment == 0.0

    def eqs(x):
        U, a, it = (x[0], np.radians(4.0), x[1]) if mass is None else x
        Xb, Zb, M = TailModel()(U, a, it)
        Xw, Zw = f.wind(U, a)
        out = [Xw, M]
        return out if mass is None else out + [Zw - 0.004 * U * U * it + mass * G]
    ref = fsolve(eqs, [4.0, 0.0] if mass is None else [4.0, np.radians(4.0), 0.0], xtol=1e-13)
    assert r.velocity == pytest.approx(ref[0], rel=1e-6)
    assert r.tail_incidence == pytest.approx(ref[-1], rel=1e-5)
    assert all("tail_incidence_deg" in e for e in r.evaluations)


def test_tail_incidence_needs_a_flight_unknown_and_no_tunable_tail():
    with pytest.raises(ValueError, match="velocity or the angle of attack"):
        trim(TailModel(), 4.0, 0.1, TrimSettings(unknowns=("tail_incidence",), tail=False))
    with pytest.raises(ValueError, match="tunable tail moment"):
        trim(TailModel(), 4.0, 0.1, TrimSettings(unknowns=("velocity", "tail_incidence"), tail=True))


def test_tail_incidence_trim_from_a_distant_start():
    """The tail's moment slope grows with U^2, so the incidence that balances M depends on the speed: the trim
    balances M in i_t at every speed it visits and finds the same equilibrium from either end of the bounds,
    in fewer runs than a Newton step in (U, i_t) took (it mispredicted M 5 m/s away; issue 14)."""
    s = TrimSettings(unknowns=("velocity", "tail_incidence"), tail=False, force_tolerance=1e-9,
                     moment_tolerance=1e-10, velocity_bounds=(0.5, 30.0), max_evaluations=40)
    results = [trim(TailModel(), U0, np.radians(4.0), s) for U0 in (0.6, 4.0, 29.0)]
    for r in results:
        assert r.converged and abs(r.residual["M"]) <= 1e-10
        assert r.velocity == pytest.approx(results[1].velocity, rel=1e-7)
        assert len(r.evaluations) <= 25


def test_a_moment_noisier_than_its_tolerance_is_reported_as_such():
    """Cycle means that scatter by more than the moment tolerance (a free wake) leave M unbalanced: the trim says
    so and names the keys, instead of spending its budget on the noise."""
    rng = np.random.default_rng(1)

    class Noisy(TailModel):
        def __call__(self, U, a, it):
            X, Z, M = super().__call__(U, a, it)
            return X, Z, M + 1e-6 * rng.standard_normal()

    s = TrimSettings(unknowns=("velocity", "tail_incidence"), tail=False, force_tolerance=1e-6,
                     moment_tolerance=1e-9, velocity_bounds=(0.5, 30.0), max_evaluations=60)
    with pytest.raises(TrimError, match="scatter by more than the tolerance; loosen"):
        trim(Noisy(), 4.0, np.radians(4.0), s)


def test_newton_pinned_on_a_bound_stops_early():
    """A Newton step held at a bound that gains under 1 % with a fresh Jacobian ends the trim with a message,
    instead of creeping along the bound until the budget is spent (review of issue 14)."""
    s = TrimSettings(unknowns=("velocity", "angle_of_attack"), mass=0.01, force_tolerance=1e-9,
                     velocity_bounds=(0.5, 30.0), alpha_bounds=(np.radians(-5), np.radians(30)), max_evaluations=200)
    f = Model()
    try:
        trim(f, 0.6, np.radians(25.0), s)
    except TrimError as error:
        assert "no equilibrium" in str(error) or "stalled" in str(error)
    assert f.calls < 60


def test_tail_balance_refuses_nan_and_a_tail_without_effect():
    """A run whose moment is not finite, or a moment that does not change with the tail incidence, ends the trim
    with what happened; the force function is never asked for a NaN incidence."""
    seen = []

    class NaNMoment(TailModel):
        def __call__(self, U, a, it):
            seen.append(it)
            X, Z, M = super().__call__(U, a, it)
            return X, Z, float("nan") if U > 5.0 else M

    s = TrimSettings(unknowns=("velocity", "tail_incidence"), tail=False, velocity_bounds=(0.5, 30.0))
    with pytest.raises(TrimError, match="non-finite pitching moment"):
        trim(NaNMoment(), 4.0, np.radians(4.0), s)
    assert all(np.isfinite(seen))

    class Deaf(TailModel):
        def __call__(self, U, a, it):
            X, Z, M = super().__call__(U, a, 0.0)
            return X, Z, M

    with pytest.raises(TrimError, match="does not change with the tail incidence"):
        trim(Deaf(), 4.0, np.radians(4.0), s)


def test_a_force_error_inside_brent_is_not_taken_for_a_bracket():
    """An exception of the force function itself propagates (it is not reported as a bracket without a root)."""
    class Broken(Model):
        def __call__(self, U, a):
            if 4.5 < U < 7.0:
                raise ValueError("the solver broke")
            return super().__call__(U, a)

    with pytest.raises(ValueError, match="the solver broke"):
        trim(Broken(), 4.0, np.radians(4.0), TrimSettings(scan_points=5, velocity_bounds=(0.5, 30.0)))


def test_a_tail_that_moves_the_root_to_another_scan_interval():
    """X depends on the tail incidence too (the tail's drag and lift): the scan at the starting incidence brackets
    the root in one interval, the balanced residuals in another, and the trim finds it there."""
    class Dragging(TailModel):
        def __call__(self, U, a, it):
            X, Z, M = super().__call__(U, a, it)
            return X + 0.1 * U * U * it, Z, M

    s = TrimSettings(unknowns=("velocity", "tail_incidence"), tail=False, force_tolerance=1e-9,
                     moment_tolerance=1e-10, velocity_bounds=(0.5, 30.0), scan_points=6, max_evaluations=60)
    r = trim(Dragging(), 4.0, np.radians(4.0), s)
    assert r.converged and abs(r.residual["X"]) <= 1e-9 and abs(r.residual["M"]) <= 1e-10


def test_newton_from_a_distant_start_begins_again_from_the_thrust_equals_drag_speed():
    """Where Newton's first step from the start reaches beyond its trust region, a velocity scan at the starting
    incidence gives it a start at the speed where thrust = drag (a user's trial: from 6 m/s the search walked to slow,
    steep flight and spent its runs, the trim lying at 18 m/s). On this model from 1 m/s and 5 deg: 20 runs against
    32 without the scan (measured), so a budget of 25 now suffices; from a start near the equilibrium no scan is
    flown (11 runs either way)."""
    s = TrimSettings(unknowns=("velocity", "angle_of_attack"), mass=0.01, force_tolerance=1e-9,
                     velocity_bounds=(0.5, 30.0), alpha_bounds=(np.radians(-5), np.radians(30)), max_evaluations=25)
    far, near = Model(), Model()
    r = trim(far, 1.0, np.radians(5.0), s)
    assert r.converged and abs(r.residual["X"]) <= 1e-9 and abs(r.residual["Z"]) <= 1e-9
    speeds = sorted(e["velocity"] for e in r.evaluations)
    assert np.all(np.isin(np.linspace(0.5, 30.0, s.scan_points), speeds))  # the scan across the bounds
    r_near = trim(near, 4.0, np.radians(10.0), s)
    assert r_near.velocity == pytest.approx(r.velocity, rel=1e-6) and len(r_near.evaluations) <= 12
    assert 30.0 not in [e["velocity"] for e in r_near.evaluations]  # no scan


class NoisyTailModel(TailModel):
    """The tail model with its moment scattering by 1e-4 N m from run to run, as a free wake's cycle means do (a
    trial's wing with a tail: 1e-3 N m), a deterministic function of the point that is not monotonic in i_t."""

    def __call__(self, U, a, it):
        Xb, Zb, M = super().__call__(U, a, it)
        return Xb, Zb, M + 1e-4 * math.sin(1e5 * it + 1e3 * U)


def test_a_budget_spent_at_the_moments_scatter_says_so():
    """A trial's trim by the tail incidence spent its 20 runs with its last ones at X 1.1e-4 N (tolerance 1e-3) and
    M 1.5e-5 N m (tolerance 1e-5), the moment not monotonic in the incidence at that level, and was told only to
    raise the budget or loosen the tolerances: the message now names the nearest run, each equation's residual over
    its tolerance, and that the forces are met and M is at the runs' own scatter."""
    s = TrimSettings(unknowns=("velocity", "tail_incidence"), tail=False, force_tolerance=1e-6, moment_tolerance=1e-7,
                     velocity_bounds=(0.5, 30.0), max_evaluations=20)
    with pytest.raises(TrimError) as error:
        trim(NoisyTailModel(), 4.0, np.radians(4.0), s)
    head = str(error.value).partition("\n")[0]
    assert "evaluation budget of 20 exhausted" in head and "; the nearest run, U = " in head
    assert "|X| " in head and "|M| " in head and "of its tolerance" in head
    # the trial's last runs: the forces met, M 1.5 times its tolerance
    from stability.trim import _Cached

    runs = _Cached(NoisyTailModel(), None, 20)
    for point, X, M in (((8.0, np.radians(3.6), np.radians(-0.8289)), 1.1e-4, -1.9e-5),
                        ((8.0, np.radians(3.6), np.radians(-0.8295)), 1.2e-4, 1.5e-5),
                        ((8.0, np.radians(3.6), np.radians(-0.8308)), 1.1e-4, 4.1e-5)):  # the trial's last runs
        Xb, Zb = stability_to_body(X, -0.6, point[1])
        runs._store(runs.key(point), (Xb, Zb, M))
    trial = TrimSettings(unknowns=("angle_of_attack", "tail_incidence"), tail=False, force_tolerance=1e-3,
                         moment_tolerance=1e-5)  # the case defaults
    hint = runs.nearest_hint(trial)
    assert "i_t = -0.8295 deg" in hint and "|M| 1.5e-05 (1.5 of its tolerance)" in hint
    assert "the forces are met and M is within 1.5 times moment_tolerance = 1e-05 N m" in hint
    assert "where the runs' own scatter can hold the balance" in hint
    assert runs.nearest_hint(TrimSettings(unknowns=("velocity",))) == ""  # no moment solved: no such hint
    # a given mass, the angle of attack and the incidence: X is not solved, nor reported (a review)
    given = TrimSettings(unknowns=("angle_of_attack", "tail_incidence"), tail=False, mass=0.6 / G,
                         force_tolerance=1e-3, moment_tolerance=1e-5)
    runs.weight = 0.6
    assert "|X|" not in runs.nearest_hint(given) and "|Z| " in runs.nearest_hint(given)
    # M far beyond its tolerance: not the scatter, more runs
    far = _Cached(NoisyTailModel(), None, 20)
    for i_deg, M in ((-0.80, 4e-4), (-0.82, 2e-4)):
        point = (8.0, np.radians(3.6), np.radians(i_deg))
        far._store(far.key(point), (*stability_to_body(1e-4, -0.6, point[1]), M))
    assert far.nearest_hint(trial).endswith("the forces are met, M not yet: raise [trim] max_evaluations")
