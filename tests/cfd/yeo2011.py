"""The rigid flapping wing of Yeo, Atkins & Shyy (2011), case C, by the UVLM (see tests/data/yeo2011/README.md)."""

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from casedata import DATA as TEST_DATA
from cfd.kinematics import FourierMotion, WingKinematics, freestream
from cfd.outline import outline_lattice, yeo2011_outline
from cfd.uvlm import UVLMOptions, UVLMSolver

DATA = TEST_DATA / "yeo2011"
INCH_WATER = 248.84  # Pa per inch of water
FREQUENCY = 3.3  # Hz
SPEED = 2.9  # m/s
DENSITY = 1.225  # kg/m^3, sea level
# flap angle (rad) = a0 + sum a_n cos(n w t) + b_n sin(n w t)  (Yeo et al. 2012)
A0 = 0.0354
A_N = (4.10e-5, -0.0322, -8.90e-7, 0.00046)
B_N = (0.3793, -1.95e-6, -0.0035, -3.60e-6)
# tap: (chordwise from the leading edge, spanwise from the root) [m], represented area [m^2]
TAPS = {
    "blue_leading": ((0.012, 0.036), 0.072 * 0.024),
    "blue_middle": ((0.036, 0.036), 0.072 * 0.024),
    "blue_trailing": ((0.060, 0.036), 0.072 * 0.024),
    "orange_leading": ((0.01308, 0.107), 0.07 * 0.02112),
    "orange_middle": ((0.0342, 0.107), 0.07 * 0.02112),
    "orange_trailing": ((0.05532, 0.107), 0.07 * 0.02112),
    "green_leading": ((0.01569, 0.1775), 0.071 * 0.015),
    "green_middle": ((0.03069, 0.176), 0.06565 * 0.015),
    "green_trailing": ((0.04569, 0.162825), 0.04165 * 0.015),
}


def motion() -> WingKinematics:
    return WingKinematics(FourierMotion(FREQUENCY, A0, A_N, B_N))


def measured():
    """Tap pressures [Pa] at the measured normalised times, and their lift estimate [N] (README)."""
    tau = None
    pressures = {}
    for name in TAPS:
        d = np.loadtxt(DATA / f"{name}_point_experimental_pressures.csv", delimiter=",")
        tau = np.clip(d[:, 0], 0.0, 1.0) if tau is None else tau
        pressures[name] = np.interp(tau, np.clip(d[:, 0], 0.0, 1.0), d[:, 1]) * INCH_WATER
    phi = motion().flap.evaluate(tau / FREQUENCY)[0]
    lift = sum(pressures[n] * TAPS[n][1] for n in TAPS) * np.cos(phi)
    return tau, pressures, lift


def run(nc=5, ns=18, steps_per_cycle=40, cycles=3, wake="prescribed", core_radius=1e-4):
    """UVLM of the half wing and its mirror image; the last cycle's tap pressures and loads.

    Returns (tau, tap pressures {name: (n,)}, tap lift estimate (n,), half-wing lift (n,)),
    tau the normalised cycle time; lift = -Z of one wing, as the taps' estimate (alpha = 0).
    """
    wing = outline_lattice(yeo2011_outline(DATA / "extracted_planform_coordinates.csv"), nc, ns, spacing="cosine")
    m = motion()
    dt = m.period / steps_per_cycle
    solver = UVLMSolver([(nc, ns)], UVLMOptions(freestream=freestream(SPEED, 0.0), density=DENSITY,
                                                core_radius=core_radius, wake=wake, symmetry=True,
                                                shed_fraction=0.25, far_field_theta=0.0))
    # tap coordinates in (chord fraction, y) of the flat wing
    x_le, x_te, y_edge = wing[0, :, 0], wing[-1, :, 0], wing[0, :, 1]
    xi_c = (np.arange(nc) + 0.5) / nc
    y_c = 0.5 * (y_edge[1:] + y_edge[:-1])
    tap_xi, tap_y = [], []
    for (chordwise, span), _ in TAPS.values():
        chord = np.interp(span, y_edge, x_le - x_te)
        tap_xi.append(chordwise / chord)
        tap_y.append(span)
    query = np.column_stack([tap_xi, tap_y])
    taps, wing_lift, tau = [], [], []
    n_total = steps_per_cycle * cycles
    for k in range(n_total):
        t = k * dt
        x, v = m.right_wing_state(wing, t)
        res = solver.step([x], [v], dt)
        if k >= n_total - steps_per_cycle:
            interp = RegularGridInterpolator((xi_c, y_c), res.delta_p[0], bounds_error=False, fill_value=None)
            taps.append(interp(query))
            wing_lift.append(-res.panel_forces[0].sum(axis=(0, 1))[2])
            tau.append((t / m.period) % 1.0)
    taps = np.array(taps)
    tau = np.array(tau)
    phi = m.flap.evaluate(tau / FREQUENCY)[0]
    areas = np.array([a for _, a in TAPS.values()])
    estimate = (taps * areas).sum(axis=1) * np.cos(phi)
    return tau, {n: taps[:, i] for i, n in enumerate(TAPS)}, estimate, np.array(wing_lift)


def compare(**kwargs):
    """Mean absolute error of the tap lift estimate [N], RMS of the measured one [N], and tap RMS errors [Pa]."""
    tau_m, p_m, lift_m = measured()
    tau, p, lift, wing_lift = run(**kwargs)
    # periodic interpolation of the computed cycle at the measured times
    order = np.argsort(tau)
    ext_t = np.concatenate([tau[order] - 1.0, tau[order], tau[order] + 1.0])

    def at(values):
        v = values[order]
        return np.interp(tau_m, ext_t, np.concatenate([v, v, v]))

    lift_c = at(lift)
    tap_rms = {n: float(np.sqrt(np.mean((at(p[n]) - p_m[n]) ** 2))) for n in TAPS}
    return {
        "mean_abs_lift_error": float(np.mean(np.abs(lift_c - lift_m))),
        # the error of the best trivial prediction, a constant at the median (it minimises the mean absolute error; a
        # zero's is never smaller): the bound's measure (an audit found the 0.03 N above its 0.0303 N)
        "constant_prediction_error": float(np.mean(np.abs(lift_m - np.median(lift_m)))),
        "measured_rms_lift": float(np.sqrt(np.mean(lift_m**2))),
        "computed_mean_tap_lift": float(np.mean(lift_c)),
        "measured_mean_tap_lift": float(np.mean(lift_m)),
        "computed_mean_wing_lift": float(np.mean(wing_lift)),
        "tap_rms_error_pa": tap_rms,
        "tap_rms_measured_pa": {n: float(np.sqrt(np.mean(p_m[n] ** 2))) for n in TAPS},
        # a constant's error at each tap (its mean: the RMS deviation, the best constant's)
        "tap_std_measured_pa": {n: float(np.std(p_m[n])) for n in TAPS},
    }
