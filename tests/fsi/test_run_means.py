"""The cycle means a trim or derivatives run contributes (fsi.jobs.run_means): the last cycle's, uncertain by its
change from the cycle before, unless the run's cycle means scatter without a trend, when their average over the
last cycles (coupling.periodic.CycleScatter) with its standard error."""

from types import SimpleNamespace

import numpy as np

from coupling.periodic import LOAD_GROUPS, PeriodicityTest, run_cycles
from fsi.jobs import run_means

STEPS = 10


def _run(offsets, tolerance=1e-9, cycles=None):
    """A run record of body loads X = 1 + o_c + 0.5 sin, Z = -2 + o_c / 2 + cos, M = 0.1 o_c + 0.2 sin per cycle c,
    with the periodicity outcome of coupling.periodic.run_cycles on it."""
    phase = 2.0 * np.pi * np.arange(STEPS) / STEPS
    rows = []
    for o in offsets:
        rows += [(1.0 + o + 0.5 * np.sin(p), -2.0 + 0.5 * o + np.cos(p), 0.1 * o + 0.2 * np.sin(p)) for p in phase]
    rows = np.array(rows)
    outcome = run_cycles(lambda k: rows[k], STEPS, len(offsets), PeriodicityTest(tolerance, groups=LOAD_GROUPS))
    used = rows[:outcome.cycles * STEPS]
    last = used[-STEPS:].mean(axis=0)
    forces = np.column_stack([used[:, 0], np.zeros(len(used)), used[:, 1]])
    moments = np.column_stack([np.zeros(len(used)), used[:, 2], np.zeros(len(used))])
    return SimpleNamespace(mean={"X": last[0], "Z": last[1], "M": last[2]}, steps_per_cycle=STEPS,
                           all_t=np.arange(len(used), dtype=float), all_forces=forces, all_moments=moments,
                           scatter=outcome.scatter, periodic=outcome.periodic)


def test_a_periodic_run_gives_its_last_cycle_and_its_change():
    run = _run([0.3, 0.01, 1e-3, 1e-3 + 1e-9], tolerance=1e-6)
    assert run.periodic and run.scatter is None
    means, uncertainty = run_means(run)
    o = 1e-3 + 1e-9
    np.testing.assert_allclose(means, [1.0 + o, -2.0 + 0.5 * o, 0.1 * o], atol=1e-14)
    np.testing.assert_allclose(uncertainty, [1e-9, 0.5e-9, 0.1e-9], rtol=1e-5)


def test_scattering_means_are_averaged_and_a_trend_is_not():
    """Offsets that scatter (no trend): the average of the last half of the cycles after the first and its
    standard error, not the last cycle; offsets that still fall: the last cycle, as a periodic run."""
    offsets = 0.01 * np.random.default_rng(2).standard_normal(12)
    run = _run(offsets)
    assert run.scatter.trend == "none" and (run.scatter.first_cycle, run.scatter.last_cycle) == (8, 12)
    means, uncertainty = run_means(run)
    window = offsets[7:]
    np.testing.assert_allclose(means, [1.0 + window.mean(), -2.0 + 0.5 * window.mean(), 0.1 * window.mean()],
                               atol=1e-13)
    se = window.std(ddof=1) / np.sqrt(window.size)
    np.testing.assert_allclose(uncertainty, [se, 0.5 * se, 0.1 * se], rtol=1e-9)
    falling = _run([0.5 ** c for c in range(8)])
    assert falling.scatter.trend == "falling"
    means, uncertainty = run_means(falling)
    np.testing.assert_allclose(means, [1.0 + 0.5 ** 7, -2.0 + 0.5 ** 8, 0.1 * 0.5 ** 7], atol=1e-13)
    np.testing.assert_allclose(uncertainty[0], 0.5 ** 7, rtol=1e-9)  # its change from cycle 7 to 8
