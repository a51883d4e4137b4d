"""What a run that does not become periodic reports (coupling.periodic.cycle_scatter): a transient still dying out
is told from cycle means that scatter about a mean (and from a run that moves away), and the average of scattering
means comes with its standard error."""

import numpy as np
import pytest

from coupling.periodic import PeriodicityTest, cycle_scatter, run_cycles

STEPS = 20
TEST = PeriodicityTest(1e-6, groups=((0,),))


def _wave(k):
    return np.sin(2.0 * np.pi * k / STEPS)


@pytest.mark.parametrize("factor, cycles", [(0.3, 6), (0.7, 10)])
def test_a_falling_transient_is_told_and_its_remaining_cycles_are_counted(factor, cycles):
    """A signal whose offset falls by a constant factor per cycle: every cycle change is that factor times the one
    before, so the fitted decay is the factor (to round-off), the trend is falling, also for a slow 0.7, and the
    cycles it says are still needed are those a longer run takes."""
    step = lambda k: (_wave(k) + factor ** (k // STEPS),)  # noqa: E731
    short = run_cycles(step, STEPS, cycles, TEST)
    scatter = short.scatter
    assert not short.periodic and scatter.trend == "falling" and abs(scatter.decay - factor) < 1e-9
    assert (scatter.first_cycle, scatter.last_cycle) == (cycles - max(3, (cycles - 1) // 2) + 1, cycles)
    more = scatter.cycles_to(1e-6)
    assert run_cycles(step, STEPS, 200, TEST).cycles == cycles + more
    assert "transient" in scatter.describe(1e-6, ["X"], "aero.cycles") and "raise aero.cycles" in \
        scatter.describe(1e-6, ["X"], "aero.cycles")
    assert scatter.summary(["X"])["mean"] is None  # a trend has no average to give


def test_growing_changes_are_told():
    """An offset that doubles every cycle: the changes grow, and the run is said to move away."""
    scatter = run_cycles(lambda k: (_wave(k) + 1e-3 * 2.0 ** (k // STEPS),), STEPS, 8, TEST).scatter
    assert scatter.trend == "growing" and abs(scatter.decay - 2.0) < 1e-9
    assert "grow" in scatter.describe(1e-6, ["X"])


def test_scattering_cycle_means_are_averaged_with_their_standard_error():
    """Cycle means that scatter independently (offsets drawn from N(0, 0.01^2) per cycle, about a wave of
    amplitude 1 and mean 0.2) show no trend; the window's average and standard error are those of its cycles'
    offsets (written out here), and that standard error is the average's uncertainty: over many such runs the
    true mean lies within two standard errors of the average as often as Student's t with 13 degrees of freedom
    says (93.4 %; 400 runs: +- 3 %)."""
    offsets = 0.01 * np.random.default_rng(7).standard_normal(30)
    out = run_cycles(lambda k: (0.2 + _wave(k) + offsets[k // STEPS],), STEPS, 30, TEST)
    scatter = out.scatter
    assert not out.periodic and scatter.trend == "none"
    assert (scatter.first_cycle, scatter.last_cycle) == (17, 30)
    window = 0.2 + offsets[16:]
    np.testing.assert_allclose(scatter.means[0], window.mean(), rtol=0, atol=1e-12)
    se = window.std(ddof=1) / np.sqrt(window.size)
    np.testing.assert_allclose(scatter.standard_errors[0], se, rtol=1e-9)
    np.testing.assert_allclose(scatter.relative_error, se / 1.0, rtol=1e-6)  # the wave's half range is 1
    text = scatter.describe(1e-6, ["X"])
    assert "neither fall nor grow" in text and "X = " in text and "averaged over cycles 17-30" in text
    # a prescribed wake does not scatter: no trend there is a slow transient, not a chaotic wake (a user's trial)
    text = scatter.describe(1e-6, ["X"], free_wake=False)
    assert "chaotic" not in text and "transient too slow" in text and "raise aero.max_cycles" in text
    assert scatter.summary(["X"])["mean"]["X"] == scatter.means[0]
    inside = 0
    for seed in range(400):
        draws = 0.01 * np.random.default_rng(seed).standard_normal(30)
        other = cycle_scatter([(0.2 + _wave(np.arange(STEPS)) + d)[:, None] for d in draws], TEST)
        inside += abs(other.means[0] - 0.2) < 2.0 * other.standard_errors[0]
    assert 0.90 < inside / 400 < 0.965


@pytest.mark.parametrize("cycles", [5, 6, 10])
def test_short_scattering_runs_are_seldom_called_a_trend(cycles):
    """Independent scatter over few cycles (a window of 3 to 4): each trend is called only as often as its
    95 % test allows (5 % each; 600 runs: under 8 %), not whenever the few changes happen to fall (measured over
    2000 runs: 4.1-5.9 % each at 4 to 8 cycles; about 7 % from 12 cycles on, where correlated changes make the
    line's standard error small: docs/fidelity.md)."""
    calls = {"falling": 0, "growing": 0, "drifting": 0, "none": 0}
    for seed in range(600):
        draws = 0.01 * np.random.default_rng(seed).standard_normal(cycles)
        calls[cycle_scatter([(_wave(np.arange(STEPS)) + d)[:, None] for d in draws], TEST).trend] += 1
    for trend in ("falling", "growing", "drifting"):
        assert calls[trend] / 600 < 0.08, calls


def test_a_drifting_or_slowly_falling_mean_is_not_called_scatter():
    """Cycle means that move one way are a trend, not scatter to average: a steady drift (equal cycle changes, noise
    free: no falling or growing changes) is "drifting"; a slow transient (factor 0.85 per cycle over 10 cycles) under
    noise of 1/500 of its start is falling or drifting, "none" in under 5 % of 300 runs (measured: never in
    10,000); and a noise-free constant is "none", its round-off no trend."""
    assert cycle_scatter([(_wave(np.arange(STEPS)) + 1e-3 * c)[:, None] for c in range(10)], TEST).trend == "drifting"
    called_none = 0
    for seed in range(300):
        offsets = 0.05 * 0.85 ** np.arange(10) + 1e-4 * np.random.default_rng(seed).standard_normal(10)
        trend = cycle_scatter([(_wave(np.arange(STEPS)) + o)[:, None] for o in offsets], TEST).trend
        assert trend != "growing"
        called_none += trend == "none"
    assert called_none / 300 < 0.05
    assert cycle_scatter([(_wave(np.arange(STEPS)) + 0.0)[:, None]] * 10, TEST).trend == "none"


def test_periodic_and_short_runs_have_no_scatter():
    assert run_cycles(lambda k: (_wave(k),), STEPS, 10, PeriodicityTest(1e-3, groups=((0,),))).scatter is None
    assert cycle_scatter([np.zeros((STEPS, 1))] * 3, TEST) is None  # no window of 3 after the first


def test_a_steady_run_is_measured_against_its_mean():
    """A run that does not flap has no swing to measure a change by: its cycle means' change is measured against a
    tenth of the largest cycle mean of the group (PeriodicityTest.scales, STEADY_SHARE), so a steady load settling
    by 1e-5 of itself changes by 1e-4; a flapping run, whose swing exceeds a tenth of its mean, is measured against
    its swing as before."""
    steady = [np.full((STEPS, 1), 0.27 * (1.0 + 1e-5 * k)) for k in range(2)]
    assert TEST.change(steady[0], steady[1]) == pytest.approx(1e-4, rel=1e-3)
    flapping = [(0.2 + _wave(np.arange(STEPS)) + 1e-4 * k)[:, None] for k in range(2)]
    assert TEST.change(flapping[0], flapping[1]) == pytest.approx(1e-4, rel=1e-6)  # the wave's half range is 1


def test_a_moment_near_zero_is_measured_against_the_forces_at_a_lever():
    """The body loads (X, Z, M) of a steady wing whose CG lies near its aerodynamic centre: M's swing and mean are
    both near 0, so its change was measured against nothing (a trial: a cycle change of 0.032 for a moment that
    moved by 4e-7 N m beside a lift of 0.34 N, never periodic). With ``moment_lever`` (a chord) the moment's scale is
    at least a tenth of the largest mean force times the lever; a flapping moment's own swing, larger, stays its
    scale."""
    chord = 0.08
    test = PeriodicityTest(1e-3, moment_lever=chord)

    def cycle(k, moment_swing):
        t = np.arange(STEPS)
        return np.stack([np.full(STEPS, -0.05), np.full(STEPS, -0.34), 1.3e-4 + moment_swing * _wave(t)
                         + 4e-7 * k], axis=1)

    steady = [cycle(k, 0.0) for k in range(2)]
    assert test.change(steady[0], steady[1]) == pytest.approx(4e-7 / (0.1 * 0.34 * chord), rel=1e-6)
    assert PeriodicityTest(1e-3).change(steady[0], steady[1]) > 1e-2  # without the lever: the old verdict
    flapping = [cycle(k, 0.01) for k in range(2)]  # M swings by 0.01 N m, above 0.034 N x 0.08 m
    assert test.change(flapping[0], flapping[1]) == pytest.approx(4e-7 / 0.01, rel=1e-6)
    assert test.scales(np.stack(flapping))[2] == pytest.approx(0.01)
