"""Stage `sweep`: eigenvalues against the CG position (stability/sweep.py).

The derivatives of the `derivatives` stage (about the case's CG) are moved to
each CG of [stability] cg_sweep (M' = M - dz X + dx Z in the trim stability
axes; pitch inertia held or by the parallel-axis theorem), the eigenvalues
computed for every value, and the critical CG positions, where the largest real
part crosses zero, refined by bisection to 1e-6 of the range. Needs `trim` and
`derivatives` (the trim angle rotates the body-axis CG shift into stability
axes). At each CG the vehicle is trimmed again by its trim device ([stability]
cg_sweep retrim, stability/sweep.py): the mean pitching moment the shift leaves,
M0' = dx Z0 - dz X0 (about -m g dx), is taken up by a tail incidence among the
trim's unknowns as a load that scales with the dynamic pressure (Mu less 2 M0' /
U: a trial found the moved derivatives alone calling the rigid dove's phugoid
divergent at 0.2 MAC, +0.141 1/s, where the vehicle trimmed there by its tail
was stable, -0.132 +- 1.008i), or by the tunable tail's constant moment, which
changes no derivative (the reference study's procedure, the derivatives moved
alone: retrim = "none").

[stability] cg_sweep measure gives the values as the CG coordinate, the distance behind the
wing-root leading edge [m], or that distance in mean aerodynamic chords (the reference study's
l = 0.05..0.3 read as chord fractions; the chord is the trim stage's reference, the geometry's
mean aerodynamic chord). Writes summary.json (parameter, unit, reference_chord, values,
eigenvalues per value, critical, critical_direction, neutral_point: the stick-fixed neutral point in the values'
measure, where Mw vanishes, the static boundary beside the dynamic one; null on a z sweep; retrim: the trim device's
model used, untrimmed_moment: the moment the shift leaves at the range's ends [N m]), sweep.npz and
root_locus.png (coloured by CG position; the roots at the neutral point marked where it is in the range).
"""

from __future__ import annotations

import math

import numpy as np

from stability.longitudinal import stable_beyond_round_off
from stability.sweep import CGModel, neutral_point_shift, sweep_cg

from ..errors import UserError
from ..store import pyplot, save_figure, write_npz
from .base import Stage, StageContext
from .derivatives import derivatives_of, flight_condition_of


def run(ctx: StageContext) -> dict:
    cfg = ctx.case.stability
    sw = cfg.cg_sweep
    dsum = ctx.inputs["derivatives"].summary
    cond = dsum["condition"]
    include_q = bool(cfg.include_pitch_rate_derivatives)
    cg = cond["cg"]
    model = CGModel(
        derivatives=derivatives_of(dsum, include_q),
        condition=flight_condition_of(cond),
        cg_ref=(float(cg[0]), float(cg[2])),
        alpha0=math.radians(float(ctx.inputs["trim"].summary["angle_of_attack_deg"])),
        inertia=sw.inertia,
        include_pitch_rate=include_q,
        retrim=retrim_mode(ctx.case, float(cond["velocity"])),
    )
    chord = float(ctx.inputs["trim"].summary.get("reference", {}).get("chord", 0.0))  # the wing's mean aerodynamic chord
    unit = "m"
    if sw.measure in ("distance-behind-leading-edge", "chord-fraction-behind-leading-edge"):
        # l behind the leading edge is x = -l (metres) or x = -l c (fractions of the mean aerodynamic chord c): sweep x
        # from -stop to -start, report in l
        scale = 1.0 if sw.measure == "distance-behind-leading-edge" else chord
        res = sweep_cg(model, "x", -sw.stop * scale, -sw.start * scale, sw.count)
        order = slice(None, None, -1)
        values = -res.values[order] / scale
        eig = res.eigenvalues[order]
        critical = sorted(-c / scale for c in res.critical)
        direction = [{"destabilising": "stabilising", "stabilising": "destabilising"}[d] for d in res.critical_direction][::-1]
        if sw.measure == "distance-behind-leading-edge":
            parameter = "cg_distance_behind_leading_edge"
        else:
            parameter, unit = "cg_chord_fraction_behind_leading_edge", "mean aerodynamic chord"
    else:
        res = sweep_cg(model, sw.axis, sw.start, sw.stop, sw.count)
        order = slice(None)
        values, eig, critical, direction = res.values, res.eigenvalues, res.critical, res.critical_direction
        parameter = f"cg_{sw.axis}"
    max_real = eig[:, 0].real
    stable = np.array([stable_beyond_round_off(row) for row in eig], dtype=bool)  # as the stability stage's verdict
    ctx.log(f"{sw.count} CG values, {int(np.sum(stable))} stable; critical {parameter} = {critical}")
    write_npz(ctx.dir / "sweep.npz", values=values, eigenvalues=eig, max_real=max_real)
    # the stick-fixed neutral point in the sweep's measure (the stability stage's neutral_point_x): the static boundary
    # beside the dynamic one (critical); none on a z sweep, which does not move the CG along x
    shift = neutral_point_shift(model.derivatives, model.alpha0)
    neutral = neutral_roots = None
    if shift is not None and sw.axis == "x":
        x_np = float(cg[0]) + shift
        neutral = (x_np if sw.measure == "coordinate" else
                   -x_np if sw.measure == "distance-behind-leading-edge" else -x_np / chord)
        neutral_roots = np.linalg.eigvals(model.matrix_at("x", x_np))
    _plot(ctx, parameter, values, eig, critical, unit, neutral, neutral_roots)
    return {
        "parameter": parameter,
        "unit": unit,
        "reference_chord": chord,
        "axis": sw.axis,
        "inertia": sw.inertia,
        "values": values.tolist(),
        "eigenvalues": [[[float(z.real), float(z.imag)] for z in row] for row in eig],
        "max_real": max_real.tolist(),
        "critical": [float(c) for c in critical],
        "critical_direction": direction,
        "critical_tolerance": 1e-6 * (sw.stop - sw.start),  # in the values' unit
        "neutral_point": neutral,
        "stable_fraction": float(np.mean(stable)),
        "reference_cg": cg,
        "include_pitch_rate_derivatives": include_q,
        "retrim": model.retrim,
        # the mean pitching moment [N m] the shift leaves at the range's ends (taken up by the retrim where it is not
        # "none"), in the order of values
        "untrimmed_moment": [model.untrimmed_moment_at(sw.axis, float(x)) for x in res.values[order][[0, -1]]],
    }


def retrim_mode(case, velocity: float | None = None) -> str:
    """The sweep's stability.sweep retrim mode: [stability] cg_sweep retrim, its "trim-device" resolved from the trim's
    unknowns (a tail incidence: "dynamic-pressure"; the tunable tail's constant moment or a given trim: "none"; in
    hover, at the trim's ``velocity`` 0 (default [flight]'s), "none": a tail's load follows no flight speed there)."""
    chosen = case.stability.cg_sweep.retrim
    hover = (case.flight.velocity if velocity is None else velocity) == 0.0
    if chosen == "dynamic-pressure" and hover:
        raise UserError("[stability.cg_sweep] retrim = 'dynamic-pressure' needs a flight speed: in hover "
                        "(flight.velocity = 0) give retrim = 'none'")
    if chosen != "trim-device":
        return chosen
    t = case.trim
    tail = t is not None and not t.given and "tail_incidence" in t.unknowns
    return "dynamic-pressure" if tail and not hover else "none"


PARAMETER_LABELS = {"cg_distance_behind_leading_edge": "CG distance behind the wing-root leading edge [m]",
                    "cg_chord_fraction_behind_leading_edge": "CG behind the wing-root leading edge [mean aerodynamic "
                                                             "chords]",
                    "cg_x": "CG x, body axes from the wing-root leading edge (forward +) [m]",
                    "cg_z": "CG z, body axes from the wing-root leading edge (down +) [m]"}


def _plot(ctx: StageContext, parameter: str, values: np.ndarray, eig: np.ndarray, critical: list[float],
          unit: str = "m", neutral: float | None = None, neutral_roots: np.ndarray | None = None) -> None:
    """The root locus over the CG positions (colour), and beside it the region near the imaginary axis where the
    least stable roots cross, zoomed to their range (on the full plot the fast roots squash it); the roots at the
    neutral point marked where it lies in the range."""
    plt = pyplot()

    fig, (ax, zoom) = plt.subplots(1, 2, figsize=(11, 5), gridspec_kw={"width_ratios": [3, 2]})
    colour = np.repeat(values, eig.shape[1])
    label = PARAMETER_LABELS.get(parameter, f"{parameter} [m]")
    for a in (ax, zoom):
        sc = a.scatter(eig.real.ravel(), eig.imag.ravel(), c=colour, s=4, cmap="viridis",
                       vmin=float(values.min()), vmax=float(values.max()))
        a.axvline(0.0, color="0.3", lw=0.8)
        a.set_xlabel("Re(lambda) [1/s]")
        a.grid(alpha=0.3)
    ax.set_ylabel("Im(lambda) [1/s]")
    short_unit = "m" if unit == "m" else "MAC"
    at_critical = [eig[int(np.argmin(np.abs(values - c)))] for c in critical]  # the CG samples nearest them
    for k, (c, at) in enumerate(zip(critical, at_critical)):
        for a in (ax, zoom):
            a.plot(at.real, at.imag, "x", color="red", ms=8, mew=1.8,
                   label=f"roots at the critical CG {c:.4g} {short_unit}" if k == 0 else None)
    in_range = neutral is not None and float(values.min()) <= neutral <= float(values.max())
    if in_range:
        for a in (ax, zoom):
            a.plot(neutral_roots.real, neutral_roots.imag, "+", color="black", ms=9, mew=1.5,
                   label=f"roots at the neutral point {neutral:.4g} {short_unit}")
    if critical or in_range:
        ax.legend(fontsize=7, loc="upper left")
    # the two slowest roots (smallest |lambda|) at every CG, where the crossings near the origin happen: the box of
    # 95 % of them, symmetric about the origin, 30 % margin
    slowest = np.take_along_axis(eig, np.argsort(np.abs(eig), axis=1)[:, :2], axis=1)
    # and the roots that cross at a critical CG (marked): a crossing pair need not be the slowest
    crossing = np.array([z for at in at_critical for z in at if abs(z.real) < 0.05 * max(abs(z), 1e-12)] or [0j])
    half_width = 1.3 * max(float(np.percentile(np.abs(slowest.real), 95)), float(np.max(np.abs(crossing.real))), 1e-9)
    height = 1.3 * max(float(np.percentile(np.abs(slowest.imag), 95)), float(np.max(np.abs(crossing.imag))),
                       half_width)
    zoom.set_xlim(-half_width, half_width)
    zoom.set_ylim(-height, height)
    # two lines: on one the title ran into the colour bar's label (a user's trial)
    zoom.set_title("near the origin\n(the two slowest roots at every CG, and those crossing at a critical CG)",
                   fontsize=8)
    fig.colorbar(sc, ax=zoom, label=label)
    crit = ", ".join(f"{c:.5f}" for c in critical) or "none"
    np_text = "" if neutral is None else f"; neutral point {neutral:.5f} {short_unit}"
    ax.set_title(f"{ctx.case.case.name}: root locus over the CG\n(critical: {crit} {short_unit}{np_text})",
                 fontsize=9)  # two lines: one ran into the zoom's title
    fig.tight_layout()
    save_figure(fig, ctx.dir / "root_locus.png")


STAGE = Stage(
    name="sweep",
    reads=("stability",),
    needs=("trim", "derivatives"),
    version="8",  # 2: unit and reference_chord in the summary, chord-fraction measure; 3: critical roots marked;
    # 4: a grid point exactly on the boundary is one crossing; 5: include_pitch_rate_derivatives in the summary; 6: a
    # neutral root is not stable (stable_fraction); 7: the neutral point (neutral_point), its roots marked; 8: retrimmed
    # by the trim device (retrim, untrimmed_moment)
    func=run,
    applies=lambda case: case.stability is not None and case.stability.cg_sweep is not None
    and case.trim is not None and case.derivatives is not None,
    requirement="[trim], [derivatives] and [stability] cg_sweep",
)
