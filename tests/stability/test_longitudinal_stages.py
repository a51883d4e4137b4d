"""The stages trim, derivatives, stability and sweep through the pipeline.

1. Hovering insect from non-dimensional derivatives (Sun & Xiong 2005 forms):
   the stability stage's lambda t_ref must equal the roots of the hovering
   quartic computed here independently (test_nondim._hover_roots), 1e-9.
2. The given-derivatives case file: DESIGN.md §6 keys, the plots, and the
   critical CG of the sweep stage equal to an independent brentq on the
   hand-expanded quartic to the 1e-6-of-range bisection tolerance.
3. The full chain with real UVLM runs (small mesh): trim -> derivatives
   (8 perturbed runs) -> stability -> sweep; trim residuals below tolerance, fits linear.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from fsi.case import load_case, parse_case
from fsi.pipeline import run_pipeline
from stability.longitudinal import Derivatives, FlightCondition
from stability.sweep import shift_in_stability_axes, transfer_derivatives
from test_longitudinal import _char_poly  # same folder (rootdir import)
from test_nondim import IY_PLUS, M_PLUS, ND, G_PLUS, _hover_roots, _sorted
from test_trim_real import tiny_case_dict

pytestmark = pytest.mark.usefixtures("one_numba_thread")

ROOT = Path(__file__).resolve().parents[2]


def _summary(out, case, stage):
    return json.loads((Path(out) / case / stage / "summary.json").read_text())


def test_hovering_insect_from_nondimensional_derivatives(tmp_path):
    case = parse_case({
        "case": {"name": "hover"},
        "flight": {"velocity": 0.0, "air_density": 1.225},
        "vehicle": {"mass": 1.75e-4, "pitch_inertia": 1e-9},
        "wing": {"planform": "rectangle", "semi_span": 0.013, "root_chord": 0.004,
                 "chordwise_panels": 2, "spanwise_panels": 4},
        "kinematics": {"frequency_hz": 155.0, "flap_amplitude_deg": 58.0},
        "trim": {"given": True},
        "derivatives": {"given_form": "nondimensional", **ND, "mass_nondim": M_PLUS,
                        "pitch_inertia_nondim": IY_PLUS, "gravity_nondim": G_PLUS,
                        "reference_speed": 4.0, "reference_chord": 3.2e-3, "reference_area": 1.06e-4},
    })
    run_pipeline(case, tmp_path, stages=["stability"], quiet=True)
    s = _summary(tmp_path, "hover", "stability")
    lam = np.array([complex(*z) for z in s["eigenvalues_nondim"]])
    np.testing.assert_allclose(_sorted(lam), _sorted(_hover_roots(ND, M_PLUS, IY_PLUS, G_PLUS)), rtol=1e-9, atol=1e-12)
    d = _summary(tmp_path, "hover", "derivatives")
    assert d["condition"]["speed_ratio"] == 0.0 and d["runs"] == 0
    assert d["nondimensional"]["Xu"] == pytest.approx(ND["Xu"], rel=1e-12)
    assert sorted(m["kind"] for m in s["modes"]) == ["oscillatory", "subsidence", "subsidence"]
    # a hovering insect's modes (Sun & Xiong 2005: fast subsidence, slow subsidence, unstable oscillation) are not
    # the airplane's phugoid and short period (stability.longitudinal.mode_names): no names
    assert [m["name"] for m in s["modes"]] == [None] * 3


def test_given_derivatives_case(tmp_path):
    case = load_case(ROOT / "cases" / "given-derivatives.toml")
    run_pipeline(case, tmp_path, stages=["stability", "sweep"], quiet=True)
    folder = tmp_path / "given-derivatives"
    s = _summary(tmp_path, "given-derivatives", "stability")
    for key in ("eigenvalues", "modes", "stable", "system_matrix", "eigenvector_table"):
        assert key in s
    # the slow pair moves mainly in speed and the fast one in incidence, 25 times faster: named
    by_speed = sorted(s["modes"], key=lambda m: np.hypot(*m["eigenvalue"]))
    assert [m["name"] for m in by_speed] == ["phugoid", "short period"]
    for m in s["modes"]:
        assert m["kind"] in ("oscillatory", "subsidence", "divergence")
        assert ("time_to_half_s" in m) != ("time_to_double_s" in m)
        assert set(m["eigenvector"]) == {"u", "w", "q", "theta"} and m["eigenvector"]["theta"][0] == pytest.approx(1.0)
        # the eigenvector is in SI (DESIGN.md §3): an eigenvector of the SI system matrix, A v = lambda v (to round-off)
        v = np.array([mag * np.exp(1j * np.radians(ph)) for mag, ph in (m["eigenvector"][k] for k in "u w q theta".split())])
        lam = complex(*m["eigenvalue"])
        A = np.array(s["system_matrix"])
        assert np.linalg.norm(A @ v - lam * v) < 1e-9 * abs(lam) * np.linalg.norm(v)
    assert (folder / "stability" / "eigenvalues.png").stat().st_size > 1000
    assert (folder / "sweep" / "root_locus.png").stat().st_size > 1000
    w = _summary(tmp_path, "given-derivatives", "sweep")
    assert w["parameter"] == "cg_distance_behind_leading_edge" and len(w["values"]) == 1000
    assert len(w["eigenvalues"]) == 1000 and len(w["eigenvalues"][0]) == 4
    assert len(w["critical"]) == 1
    # a given trim has no trim device: the derivatives moved alone, and the moment the shift leaves at the ends, dx Z0
    # (Z0 = -m g; l = 0.3 behind: nose-up)
    assert w["retrim"] == "none"
    ends = [shift_in_stability_axes((-l - case.vehicle.cg[0], 0.0), case.flight.angle_of_attack)[0]
            for l in (w["values"][0], w["values"][-1])]
    assert w["untrimmed_moment"] == pytest.approx([-dx * case.vehicle.mass * 9.81 for dx in ends], rel=1e-12)
    assert w["untrimmed_moment"][-1] > 0.0
    # the neutral point in the sweep's measure (l behind the leading edge, x = -l): the stability stage's; the
    # transferred Mw vanishes there (checked below from the derivatives)
    assert w["neutral_point"] == pytest.approx(-s["neutral_point_x"], rel=1e-12)

    dcfg, fc = case.derivatives, FlightCondition(case.vehicle.mass, case.vehicle.pitch_inertia, case.flight.velocity)
    d0 = Derivatives(dcfg.Xu, dcfg.Xw, dcfg.Zu, dcfg.Zw, dcfg.Mu, dcfg.Mw)
    x0 = case.vehicle.cg[0]

    def max_real(l):  # l behind the leading edge: x = -l
        dd = transfer_derivatives(d0, shift_in_stability_axes((-l - x0, 0.0), case.flight.angle_of_attack))
        return np.max(np.roots(_char_poly(dd, fc, False)).real)

    vals = np.array(w["values"])
    i = np.searchsorted(vals, w["critical"][0])
    ref = brentq(max_real, vals[i - 1], vals[i], xtol=1e-12)
    assert abs(w["critical"][0] - ref) <= 1e-6 * (0.30 - 0.05)

    # the stick-fixed neutral point: the CG at which the transferred Mw vanishes, computed here from the derivatives;
    # the static margin (x_cg - x_np) / c, at zero incidence -Mw / (Zw c) = -Cm_alpha / CL_alpha (Etkin & Reid sec. 2.3)
    x_np = s["neutral_point_x"]
    at_np = transfer_derivatives(d0, shift_in_stability_axes((x_np - x0, 0.0), case.flight.angle_of_attack))
    assert abs(at_np.Mw) < 1e-12 * abs(d0.Mw)
    assert s["static_margin"] == pytest.approx((x0 - x_np) / s["static_margin_reference_chord"], rel=1e-12)
    level = transfer_derivatives(d0, shift_in_stability_axes((0.0, 0.0), 0.0))
    from stability.sweep import neutral_point_shift

    assert neutral_point_shift(level, 0.0) == pytest.approx(-d0.Mw / d0.Zw, rel=1e-12)
    # at an incidence: the body x axis is (cos a, -sin a) in the stability axes
    from stability.sweep import neutral_point_slope

    assert neutral_point_slope(d0, 0.3) == pytest.approx(np.cos(0.3) * d0.Zw + np.sin(0.3) * d0.Xw, rel=1e-12)
    assert (s["static_margin"] > 0.0) == (d0.Mw < 0.0)  # Zw < 0: a CG ahead of the neutral point has Mw < 0
    # the modes against the flapping (10 Hz): the averaged equations' premise, reported
    ratios = s["averaging"]["mode_to_flapping"]
    assert s["averaging"]["flapping_rad_s"] == pytest.approx(2.0 * np.pi * 10.0)
    assert ratios == pytest.approx([np.hypot(*m["eigenvalue"]) / (20.0 * np.pi) for m in s["modes"]], rel=1e-12)
    fast = [r for r in ratios if r > 1.0 / 3.0]
    assert len([w for w in s.get("warnings", []) if "cycle-averaged equations" in w]) == len(fast)


def test_real_chain_trim_derivatives_stability_sweep(tmp_path):
    d = tiny_case_dict()
    d["derivatives"] = {"velocity_steps": [-0.4, -0.2, 0.2, 0.4], "alpha_steps_deg": [-1.0, -0.5, 0.5, 1.0]}
    case = parse_case(d)
    run_pipeline(case, tmp_path, stages=["sweep", "stability"], quiet=True, workers=1)
    t = _summary(tmp_path, "tiny-trim", "trim")
    assert abs(t["residual"]["X"]) <= 1e-5 and abs(t["residual"]["M"]) <= 1e-8 and t["converged"]
    assert t["mass"] == pytest.approx(t["lift"] / 9.81)
    der = _summary(tmp_path, "tiny-trim", "derivatives")
    assert der["runs"] == 8 and len(der["samples"]) == 9
    # Z and M are linear over these small steps; X against w is dominated by the (even) induced-drag
    # curvature because Xw itself is small, so its R^2 may fall below r2_min: then a warning must say so
    assert min(v for k, v in der["fit_r2"].items() if k != "Xw") > 0.99
    assert (der["fit_r2"]["Xw"] < 0.99) == any(w.startswith("Xw:") for w in der.get("warnings", []))
    # physics signs of a flapping wing in forward flight: drag grows with speed, lift with incidence
    assert der["Xu"] < 0 and der["Zw"] < 0 and der["Zu"] < 0
    s = _summary(tmp_path, "tiny-trim", "stability")
    A = np.array(s["system_matrix"])
    assert A[0, 0] == pytest.approx(der["Xu"] / t["mass"]) and A[1, 2] == pytest.approx(t["velocity"])
    with np.load(tmp_path / "tiny-trim" / "stability" / "eigen.npz") as eigen:  # complex, real roots or not
        assert all(eigen[k].dtype == complex for k in ("eigenvalues", "eigenvectors", "eigenvectors_nondim"))
        np.testing.assert_array_equal(eigen["eigenvalues"], [complex(*pair) for pair in s["eigenvalues"]])
    w = _summary(tmp_path, "tiny-trim", "sweep")
    assert len(w["values"]) == 200


def test_a_sweep_in_chord_fractions_is_the_sweep_in_metres_scaled_by_the_mean_aerodynamic_chord(tmp_path):
    """[stability] cg_sweep measure = 'chord-fraction-behind-leading-edge' (issue 14: the study's l = 0.05..0.3 read
    as fractions of the mean aerodynamic chord c): the same eigenvalues as measure = 'distance-behind-leading-edge'
    over [start c, stop c], and critical positions that are those in metres divided by c."""
    from fsi.pipeline import run_pipeline
    from test_trim_real import tiny_case_dict

    def sweep(measure, stop):
        d = dict(tiny_case_dict(), case={"name": measure})
        d["stability"] = {"cg_sweep": {"start": 0.0, "stop": stop, "count": 200, "measure": measure}}
        run_pipeline(parse_case(d), tmp_path, stages=["sweep"], quiet=True)
        return json.loads((tmp_path / measure / "sweep" / "summary.json").read_text())

    runs = {"distance-behind-leading-edge": sweep("distance-behind-leading-edge", 0.08)}
    chord = runs["distance-behind-leading-edge"]["reference_chord"]
    runs["chord-fraction-behind-leading-edge"] = sweep("chord-fraction-behind-leading-edge", 0.08 / chord)
    metres, fractions = runs["distance-behind-leading-edge"], runs["chord-fraction-behind-leading-edge"]
    assert fractions["unit"] == "mean aerodynamic chord" and metres["unit"] == "m" and chord > 0.0
    np.testing.assert_allclose(np.array(fractions["values"]) * chord, metres["values"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(fractions["eigenvalues"], metres["eigenvalues"], rtol=1e-9, atol=1e-12)
    assert len(metres["critical"]) >= 1
    np.testing.assert_allclose(np.array(fractions["critical"]) * chord, metres["critical"], rtol=1e-6)
    assert fractions["neutral_point"] * chord == pytest.approx(metres["neutral_point"], rel=1e-12)


def test_a_verdict_resting_on_a_derivative_that_is_not_a_line_is_warned_of():
    """A trial's rigid dove: unstable (a divergence) by Mu = -0.00181 N s, whose u-series is not a line (R^2 0.952):
    the runs below the trim give -0.00251 and those above -0.00111, and with the latter the divergence is gone. The
    stability stage reports both verdicts (verdict_sensitivity) and warns that the verdict rests on Mu; a derivative
    that is a line, or a verdict its slopes do not change, gives no warning."""
    from types import SimpleNamespace

    from fsi.stages.stability import verdict_sensitivity
    from stability.longitudinal import analyse, system_matrix

    U, m, iy = 9.537, 0.11385, 4.0985e-4
    d = Derivatives(Xu=-0.0381858, Xw=-0.0831815, Zu=-0.194186, Zw=-1.761296, Mu=-0.00180795, Mw=-0.0156302)
    fc = FlightCondition(m, iy, U)
    assert not analyse(system_matrix(d, fc), U, 0.1).stable  # the divergence
    M0, low, high = 5.7e-5, -0.00251, -0.00111

    def sample(series, value, X, Z, M):
        return {"series": series, "value": value, "X_stability": X, "Z_stability": Z, "M": M}

    samples = [sample("trim", 0.0, 0.0, -1.117, M0)]
    samples += [sample("u", v, d.Xu * v, -1.117 + d.Zu * v, M0 + (low if v < 0 else high) * v) for v in (-1.0, 1.0)]
    samples += [sample("w", v, d.Xw * v, -1.117 + d.Zw * v, M0 + d.Mw * v) for v in (-0.333, 0.333)]
    dsum = {"samples": samples, "fit_r2": {"Xu": 1.0, "Zu": 1.0, "Mu": 0.952, "Xw": 1.0, "Zw": 1.0, "Mw": 1.0},
            "condition": {"reference_speed": U, "reference_chord": 0.1}}
    case = SimpleNamespace(derivatives=SimpleNamespace(r2_min=0.99))
    out = verdict_sensitivity(case, dsum, d, fc, False)
    assert list(out) == ["Mu"]
    assert out["Mu"]["one_sided_slopes"] == pytest.approx([low, high], rel=1e-12)
    assert out["Mu"]["stable"] == [False, True]
    assert verdict_sensitivity(case, dict(dsum, given=["Mu"]), d, fc, False) == {}  # a given Mu: its fit unused
    dsum["fit_r2"]["Mu"] = 0.999  # a line by the case's measure: not examined
    assert verdict_sensitivity(case, dsum, d, fc, False) == {}
    assert verdict_sensitivity(SimpleNamespace(derivatives=None), dsum, d, fc, False) == {}  # given derivatives
    # four values symmetric about the trim on a parabola: curved, the slope at the trim unbiased: not examined
    curved = [sample("trim", 0.0, 0.0, -1.117, M0)] + [
        sample("u", v, d.Xu * v, -1.117 + d.Zu * v, M0 + d.Mu * v + 0.0007 * v * v) for v in (-1.0, -0.5, 0.5, 1.0)]
    dsum.update(samples=curved + samples[3:], fit_r2=dict(dsum["fit_r2"], Mu=0.9))
    assert verdict_sensitivity(case, dsum, d, fc, False) == {}


def test_a_tails_pitch_damping_left_out_is_warned_of(tmp_path, capsys):
    """A vehicle with a [tail] whose eigen-analysis leaves out Xq, Zq, Mq (the reference study's choice, the default)
    is told that the tail's pitch damping is missing from its short period (a trial: the rigid dove's -7.8 +- 17.4i
    became -30.7 +- 9.5i with its Mq); without a tail, or with the pitch-rate derivatives in, no such warning."""
    import tomllib

    def warnings(tail: bool, include_q: bool) -> list[str]:
        data = tomllib.loads((ROOT / "cases" / "given-derivatives.toml").read_text())
        data["case"]["name"] = f"tail-{tail}-{include_q}"
        if tail:
            data["tail"] = tomllib.loads((ROOT / "cases" / "dove-rigid.toml").read_text())["tail"]
            data["trim"]["tail"] = False
        data["stability"]["include_pitch_rate_derivatives"] = include_q
        if include_q:
            data["derivatives"].update(Xq=0.0, Zq=-0.1, Mq=-0.02)
        run_pipeline(parse_case(data, ROOT / "cases" / "given-derivatives.toml"), tmp_path, stages=["stability"],
                     quiet=True)
        return _summary(tmp_path, data["case"]["name"], "stability").get("warnings", [])

    assert any("the [tail]'s pitch damping is left out" in w for w in warnings(True, False))
    assert not any("pitch damping is left out" in w for w in warnings(False, False))
    assert not any("pitch damping is left out" in w for w in warnings(True, True))
