"""Stage `stability`: longitudinal eigen-analysis at trim (stability/longitudinal.py).

System matrix of DESIGN.md §7 from the `derivatives` stage's derivatives and
flight condition (pitch-rate derivatives only with [stability]
include_pitch_rate_derivatives), eigenvalues, modes (oscillatory / subsidence
/ divergence, ``name`` "phugoid" / "short period" where the roots show them:
stability.longitudinal.mode_names; time to half or double, period, damping ratio) and eigenvectors
normalised to theta: each mode's ``eigenvector`` in SI (magnitude and phase of u and w in
m/s, q in rad/s, theta in rad, per rad of theta; DESIGN.md §3 and §6) and
``eigenvector_nondim`` the same vector in the reference study's u/U, w/U, q c/U, theta;
a mode without pitch is normalised to its largest nondimensional component instead,
``eigenvector_normalised_to``.

Also the stick-fixed neutral point of the cycle-averaged vehicle (``neutral_point_x``, body x of the CG at which
Mw = 0, the datum of [vehicle] cg; stability.sweep.neutral_point_shift) and the static margin -Mw / (|k| c), k =
dMw/dx_cg: (x_cg - x_np) / c where Mw falls as the CG moves forward (k < 0, the usual case), its negative where it
rises (warned of); positive is statically stable in pitch (Mw < 0) either way. And how fast the fastest mode is against
the flapping (``averaging``: max |lambda| / (2 pi f)). The derivatives are cycle averages, and the averaged equations
hold for body motions slow against the wingbeat (Taha, Hajj & Nayfeh, Nonlinear Dyn. 70 (2012) 907, the averaging
theorem's premise); a mode faster than AVERAGING_RATIO of the flapping's angular frequency is warned of (a threshold of
judgement: the ratio is reported for the user's own; a user's trial had a flexible wing's short period at 1.28 times
the flapping, reported stable without a word).

Writes summary.json (eigenvalues, modes, stable, system_matrix, eigenvector_table of the
nondimensional vectors, eigenvalues_nondim = lambda c/U, neutral_point_x, static_margin, averaging,
verdict_sensitivity: the verdict at the one-sided slopes of a derivative whose series is not a line), eigen.npz
(eigenvectors in SI, eigenvectors_nondim) and eigenvalues.png.
"""

from __future__ import annotations

import numpy as np

from stability.longitudinal import analyse, phase_deg, system_matrix
from stability.nondim import CONVENTION
from stability.sweep import neutral_point_shift, neutral_point_slope

from ..store import pyplot, save_figure, write_npz
from .base import Stage, StageContext
from .derivatives import derivatives_of, flight_condition_of


AVERAGING_RATIO = 1.0 / 3.0
"""A mode whose |lambda| exceeds this share of the flapping's angular frequency 2 pi f is warned of (module
docstring)."""


def _include_q(case) -> bool:
    return bool(case.stability and case.stability.include_pitch_rate_derivatives)


def eigenvector_table(modes) -> dict:
    """Rows: one per mode; columns magnitude and phase [deg] of u/U, w/U, q c/U, theta."""
    columns = ["mode", "kind", "eigenvalue_re", "eigenvalue_im"] + [
        f"{n}_{p}" for n in ("u/U", "w/U", "qc/U", "theta") for p in ("mag", "phase_deg")]
    rows = []
    for i, m in enumerate(modes, 1):
        row = [i, m.kind, float(m.eigenvalue.real), float(m.eigenvalue.imag)]
        for c in m.eigenvector_nondim:
            row += [float(abs(c)), phase_deg(c)]
        rows.append(row)
    return {"columns": columns, "rows": rows}


def run(ctx: StageContext) -> dict:
    dsum = ctx.inputs["derivatives"].summary
    cond = dsum["condition"]
    include_q = _include_q(ctx.case)
    if include_q and not any(k in dsum for k in ("Xq", "Zq", "Mq")):
        ctx.warn("include_pitch_rate_derivatives = true but no Xq, Zq, Mq were computed or given: taken as 0")
    if ctx.case.tail is not None and not include_q:
        # the reference study leaves them out; a tail's pitch damping is most of a tailed vehicle's Mq (a trial: the
        # rigid dove's q-series gave Mq = -0.0188 N m s, and with it the short period -30.7 +- 9.5i for -7.8 +- 17.4i)
        ctx.warn("the [tail]'s pitch damping is left out (Xq, Zq, Mq taken as 0: [stability] "
                 "include_pitch_rate_derivatives = false, the reference study's choice); with [derivatives] "
                 "pitch_rate_steps and include_pitch_rate_derivatives = true it enters the short period, which it "
                 "damps the most (the rigid dove's: -30.7 +- 9.5i with it, -7.8 +- 17.4i without)")
    unbalanced = cond.get("trim_unbalanced") or []
    if unbalanced:  # the trim's own warning stays in its stage; the verdict here was read without it (a user's trial)
        ctx.warn("the trim state is not an equilibrium: " + "; ".join(unbalanced) + ". The eigenvalues describe small "
                 "motions about a state that itself accelerates: trim it fully ([trim] unknowns) before reading them")
    d = derivatives_of(dsum, include_q)
    fc = flight_condition_of(cond)
    A = system_matrix(d, fc, include_pitch_rate=include_q)
    res = analyse(A, cond["reference_speed"], cond["reference_chord"])
    modes = [m.summary() for m in res.modes]
    for i, (m, s) in enumerate(zip(res.modes, modes), 1):
        s["mode"] = i
        s["eigenvalue_nondim"] = [float(m.eigenvalue.real * cond["reference_time"]),
                                  float(m.eigenvalue.imag * cond["reference_time"])]
    chord = float(cond["reference_chord"])
    alpha0 = np.radians(float(cond["angle_of_attack_deg"]))
    shift = neutral_point_shift(d, alpha0)
    x_cg = float(cond["cg"][0])
    neutral = None if shift is None else x_cg + shift
    # -Mw / (|k| c): positive where Mw < 0 whichever way Mw moves with the CG (module docstring)
    slope = neutral_point_slope(d, alpha0)
    margin = None if shift is None else float(-d.Mw / (abs(slope) * chord))
    if shift is not None and slope > 0.0:
        ctx.warn(f"Mw grows as the CG moves forward here (dMw/dx = {slope:.3g} N s/m: Xw sin(alpha) outweighs Zw): "
                 "statically stable CGs lie behind the neutral point, and the static margin is (x_np - x_cg) / c")
    flapping = 2.0 * np.pi * float(ctx.case.kinematics.frequency_hz)
    ratios = [float(abs(m.eigenvalue)) / flapping for m in res.modes]
    for i, ratio in enumerate(ratios, 1):
        if ratio > AVERAGING_RATIO:
            ctx.warn(f"mode {i} ({res.modes[i - 1].kind}, |lambda| = {ratio * flapping:.3g} 1/s) is {ratio:.2g} times "
                     f"the flapping's 2 pi f = {flapping:.3g} rad/s: the cycle-averaged equations assume body motions "
                     "slow against the wingbeat, which this mode is not; a time-resolved flight simulation whose "
                     "loads follow the body's motion would check it ([dynamics] loads = \"quasi-steady\" is one, with "
                     "strip aerodynamics cruder than the UVLM's; a load table repeats the flapping loads whatever the "
                     "body does, and no UVLM-coupled flight simulation is part of this version)")
    sensitivity = verdict_sensitivity(ctx.case, dsum, d, fc, include_q)
    for name, entry in sensitivity.items():
        if any(v != bool(res.stable) for v in entry["stable"]):
            low, high = entry["one_sided_slopes"]
            ctx.warn(f"the verdict ({'stable' if res.stable else 'unstable'}) rests on {name}, whose series is not a "
                     f"line (R^2 = {entry['fit_r2']:.4f}): with its one-sided slopes {low:.4g} and {high:.4g} (the "
                     f"runs below and above the trim) the vehicle is "
                     f"{' and '.join('stable' if v else 'unstable' for v in entry['stable'])}; the slow roots are "
                     "uncertain: smaller steps, or more of them, would tell ([derivatives])")
    verdict = "stable" if res.stable else "unstable"
    ctx.log(f"{verdict}: " + ", ".join(f"{m.kind}{f': {m.name}' if m.name else ''} "
                                       f"{m.eigenvalue.real:+.4g}{m.eigenvalue.imag:+.4g}j" for m in res.modes))
    # complex whatever the roots (numpy's eig gives real arrays where every root is real: a user's script met float64
    # in one case and complex128 in the next)
    write_npz(ctx.dir / "eigen.npz", system_matrix=A, eigenvalues=np.asarray(res.eigenvalues, dtype=complex),
              eigenvectors=np.asarray(res.eigenvectors, dtype=complex),
              eigenvectors_nondim=np.asarray(res.eigenvectors_nondim, dtype=complex))
    _plot(ctx, res)
    return {
        "eigenvalues": [[float(l.real), float(l.imag)] for l in res.eigenvalues],
        "eigenvalues_nondim": [[float(l.real * cond["reference_time"]), float(l.imag * cond["reference_time"])]
                               for l in res.eigenvalues],
        "nondimensional_convention": CONVENTION,
        "modes": modes,
        "stable": bool(res.stable),
        "system_matrix": A.tolist(),
        "include_pitch_rate_derivatives": include_q,
        "state": ["u [m/s]", "w [m/s]", "q [rad/s]", "theta [rad]"],
        "eigenvector_components": ["u [m/s]", "w [m/s]", "q [rad/s]", "theta [rad]"],
        "eigenvector_nondim_components": ["u/U", "w/U", "q c/U", "theta"],
        "eigenvector_table": eigenvector_table(res.modes),
        "neutral_point_x": neutral,
        "static_margin": margin,
        "static_margin_reference_chord": chord,
        "averaging": {"flapping_rad_s": flapping, "mode_to_flapping": ratios,
                      "fastest_mode_to_flapping": max(ratios) if ratios else None},
        "verdict_sensitivity": sensitivity,
    }


def verdict_sensitivity(case, dsum: dict, d, fc, include_q: bool) -> dict:
    """{derivative: {fit_r2, one_sided_slopes, stable}} for each fitted derivative whose series is not a line (R^2
    below [derivatives] r2_min): the verdict with the derivative at the slope of the runs below the trim and at that
    of the runs above it (stability.derivatives.one_sided_slopes). A trial found the rigid dove's "unstable" resting
    on Mu (R^2 0.952), whose one-sided slopes -0.00251 and -0.00111 N s give a divergence and none. Left out: a given
    derivative (its fit is not used), and a series of four or more values symmetric about the trim that a parabola
    fits (curved: the symmetric steps leave the slope at the trim unbiased, stability.derivatives.fit_derivatives)."""
    from dataclasses import replace

    from stability.derivatives import one_sided_slopes, quadratic_r2

    config = case.derivatives
    samples = dsum.get("samples") or []
    if config is None or not samples:  # given derivatives: no runs
        return {}
    column = {"X": "X_stability", "Z": "Z_stability", "M": "M"}
    out = {}
    given = set(dsum.get("given") or [])
    for name, r2 in (dsum.get("fit_r2") or {}).items():
        if r2 is None or r2 >= config.r2_min or name in given or name not in d.__dataclass_fields__:
            continue
        group = [s for s in samples if s["series"] in ("trim", name[1])]
        x, y = np.array([s["value"] for s in group]), np.array([s[column[name[0]]] for s in group])
        if np.unique(x).size >= 4 and np.allclose(np.sort(x), np.sort(-x)) and quadratic_r2(x, y) >= config.r2_min:
            continue
        slopes = one_sided_slopes(x, y)
        if slopes is None:
            continue
        verdicts = [bool(analyse(system_matrix(replace(d, **{name: slope}), fc, include_pitch_rate=include_q),
                                 float(dsum["condition"]["reference_speed"]),
                                 float(dsum["condition"]["reference_chord"])).stable) for slope in slopes]
        out[name] = {"fit_r2": float(r2), "one_sided_slopes": list(slopes), "stable": verdicts}
    return out


def _plot(ctx: StageContext, res) -> None:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(6, 4.5))
    markers = {"oscillatory": "x", "subsidence": "o", "divergence": "^"}
    for i, m in enumerate(res.modes, 1):
        pts = [m.eigenvalue] + ([m.eigenvalue.conjugate()] if m.kind == "oscillatory" else [])
        ax.plot([p.real for p in pts], [p.imag for p in pts], markers[m.kind], ms=9, mew=2, color=f"C{i - 1}",
                mfc="none", label=f"mode {i}: {m.kind}" + (f", {m.name}" if m.name else ""))
        ax.annotate(f"{i}", (m.eigenvalue.real, m.eigenvalue.imag), textcoords="offset points", xytext=(6, 6))
    ax.axvline(0.0, color="0.4", lw=0.8)
    ax.axhline(0.0, color="0.8", lw=0.8)
    ax.set_xlabel("Re(lambda) [1/s]")
    ax.set_ylabel("Im(lambda) [1/s]")
    ax.set_title(f"{ctx.case.case.name}: longitudinal eigenvalues ({'stable' if res.stable else 'unstable'})")
    ax.legend(fontsize=8)
    save_figure(fig, ctx.dir / "eigenvalues.png")


STAGE = Stage(
    name="stability",
    reads=("stability.include_pitch_rate_derivatives", "kinematics.frequency_hz", "tail"),
    needs=("derivatives",),
    version="12",  # 2: eigenvector_si (SI components) added; 3: eigenvector in SI (DESIGN.md), eigenvector_nondim; 4: a
    # double real root is two real modes (stability.longitudinal._classify); 5: a mode's neutral flag (NEUTRAL_TOL);
    # 6: the neutral point, the static margin, the modes against the flapping (averaging); 7: the modes' classic names;
    # 8: an oscillation's cycles to half or double amplitude; 9: a trim state out of equilibrium warned of; 10:
    # eigen.npz complex whatever the roots, phases in (-180, 180]; 11: verdict_sensitivity; 12: a [tail]'s
    # pitch damping left out warned of
    func=run,
    applies=lambda case: case.derivatives is not None and case.trim is not None,
    requirement="[trim] and [derivatives] sections",
)
