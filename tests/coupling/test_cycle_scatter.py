"""What a run that does not become periodic reports (coupling.periodic.cycle_scatter): a transient still dying out
is told from cycle means that scatter about a mean, and the average of the scattering means comes with its standard
error."""

import numpy as np

from coupling.periodic import DECAYING, PeriodicityTest, cycle_scatter, run_cycles

STEPS = 20


def _wave(k):
    return np.sin(2.0 * np.pi * k / STEPS)


def test_a_decaying_transient_is_told_and_its_remaining_cycles_are_counted():
    """A signal whose offset falls by 0.3 per cycle: every cycle change is 0.3 times the one before, so the fitted
    decay is 0.3 (to round-off), and the cycles it says are still needed are those a longer run takes."""
    test = PeriodicityTest(1e-6, groups=((0,),))
    step = lambda k: (_wave(k) + 0.3 ** (k // STEPS),)  # noqa: E731
    short = run_cycles(step, STEPS, 6, test)
    assert not short.periodic and short.scatter is not None
    assert abs(short.scatter.decay - 0.3) < 1e-9 and short.scatter.decaying
    assert (short.scatter.first_cycle, short.scatter.last_cycle) == (4, 6)  # the last half after the first, at least 3
    more = short.scatter.cycles_to(1e-6)
    long = run_cycles(step, STEPS, 50, test)
    assert long.periodic and long.cycles == 6 + more
    assert "transient" in short.scatter.describe(1e-6, ["X"])


def test_scattering_cycle_means_are_averaged_with_their_standard_error():
    """Cycle means that scatter independently (offsets drawn from N(0, 0.01^2) per cycle, about a wave of
    amplitude 1 and mean 0.2) do not decay; the window's average and standard error are those of its cycles'
    offsets (written out here), and that standard error is the average's uncertainty."""
    rng = np.random.default_rng(7)
    offsets = 0.01 * rng.standard_normal(30)
    test = PeriodicityTest(1e-6, groups=((0,),))
    out = run_cycles(lambda k: (0.2 + _wave(k) + offsets[k // STEPS],), STEPS, 30, test)
    scatter = out.scatter
    assert not out.periodic and not scatter.decaying and scatter.decay > DECAYING
    assert (scatter.first_cycle, scatter.last_cycle) == (17, 30)
    window = 0.2 + offsets[16:]
    np.testing.assert_allclose(scatter.means[0], window.mean(), rtol=0, atol=1e-12)
    se = window.std(ddof=1) / np.sqrt(window.size)
    np.testing.assert_allclose(scatter.standard_errors[0], se, rtol=1e-9)
    np.testing.assert_allclose(scatter.relative_error, se / 1.0, rtol=1e-6)  # the wave's half range is 1
    # the standard error is calibrated: over many such runs the true mean lies within two standard errors of the
    # window's average as often as Student's t with 13 degrees of freedom says (93.4 %; 400 runs: +- 3 %)
    inside = 0
    for seed in range(400):
        draws = 0.01 * np.random.default_rng(seed).standard_normal(30)
        runs = [(0.2 + _wave(np.arange(STEPS)) + d)[:, None] for d in draws]
        other = cycle_scatter(runs, test)
        inside += abs(other.means[0] - 0.2) < 2.0 * other.standard_errors[0]
    assert 0.90 < inside / 400 < 0.965
    text = scatter.describe(1e-6, ["X"])
    assert "do not die out" in text and "X = " in text
    summary = scatter.summary(["X"])
    assert summary["mean"]["X"] == scatter.means[0] and summary["decaying"] is False


def test_periodic_and_short_runs_have_no_scatter():
    test = PeriodicityTest(1e-3, groups=((0,),))
    assert run_cycles(lambda k: (_wave(k),), STEPS, 10, test).scatter is None  # periodic
    assert cycle_scatter([np.zeros((STEPS, 1))] * 3, test) is None  # no window of 3 after the first
