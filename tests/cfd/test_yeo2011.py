"""Experiment: rigid flapping wing of Yeo, Atkins & Shyy (2011), case C (forward flight).

Set-up from tests/data/yeo2011/README.md: half-span 0.213 m rounded-tip wing (outline
lattice, cfd/outline.py), 2.9 m/s, alpha = 0, 3.3 Hz Fourier flap law, rigid. As in the
published inviscid reproduction: 5 x 18 panels, prescribed wake, 3 cycles, the last one
compared. The tap pressures of the UVLM are interpolated from the panel centres; the
lift estimate is sum(p A cos phi) over the nine taps for both the computation and the
measurement. Reference figure: the published UVLM reports a mean absolute lift error of
0.029 N; the issue asks for <= 0.03 N. The flow separates on the upstroke, which an
inviscid method cannot reproduce, hence no tighter bound.
"""

import pytest

import yeo2011


@pytest.fixture(scope="module")
def comparison():
    return yeo2011.compare(nc=5, ns=18, steps_per_cycle=40, cycles=3, wake="prescribed")


def test_mean_absolute_lift_error(comparison):
    """The issue's bound, 0.03 N, and half the error of the best trivial prediction: an audit found the bound above
    the measured lift's own mean magnitude's error for a constant (0.0303 N for the median, 0.0314 N for zero), so it
    alone could not fail a method that predicts nothing; the UVLM's is 0.0116 N, 0.38 of the constant's."""
    print(f"Yeo 2011: mean |lift error| {comparison['mean_abs_lift_error']:.4f} N, "
          f"measured RMS {comparison['measured_rms_lift']:.4f} N, a constant's error "
          f"{comparison['constant_prediction_error']:.4f} N")
    assert comparison["mean_abs_lift_error"] <= 0.03
    assert comparison["mean_abs_lift_error"] <= 0.5 * comparison["constant_prediction_error"]


def test_tap_pressures_follow_the_measurements(comparison):
    """At the six taps with the largest signal (leading and middle rows) the RMS error is below the best constant's,
    the measured pressure's standard deviation (measured 0.22-0.93 of it: the outer leading and the trailing taps,
    where the flow separates on the upstroke, the largest; below the measured RMS, as until an audit, a constant at
    each tap's mean passed at two of them)."""
    err = comparison["tap_rms_error_pa"]
    ref = comparison["tap_rms_measured_pa"]
    constant = comparison["tap_std_measured_pa"]
    strongest = sorted(ref, key=ref.get)[-6:]
    for name in strongest:
        assert err[name] < constant[name], (name, err[name], constant[name])
