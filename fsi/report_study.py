"""The study report of one case or of several side by side (`fsi report`): what every stage found, in
tables with units and the stages' figures, in the order of the reference study (case, cycle loads, wing
deformation, modes, trim, derivatives, eigen-analysis, CG sweep).

Everything is read from the results folder (fsi/report.py ``load_results``); nothing is recomputed. A stage
that is stale (its case keys changed since it ran) or not computed is said so where its section would be.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

from . import __version__
from .errors import UserError
from .report import CaseResults
from .report_document import Document, Figure, Heading, Paragraph, Table

DERIVATIVES = (("Xu", "N s/m"), ("Xw", "N s/m"), ("Zu", "N s/m"), ("Zw", "N s/m"), ("Mu", "N s"), ("Mw", "N s"),
               ("Xq", "N s"), ("Zq", "N s"), ("Mq", "N m s"))
DASH = "–"


def num(value, digits: int = 4, scale: float = 1.0) -> str:
    """``value`` x ``scale`` (a unit change) to ``digits`` significant digits; a dash for a missing or non-finite
    value."""
    if value is None or isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return DASH
    return f"{value * scale + 0.0:.{digits}g}"  # + 0.0: no "-0"


def _get(summary, *keys):
    """summary[k1][k2]... through mappings (str keys) and lists (int keys); None where a level is missing."""
    for key in keys:
        if isinstance(key, int) and isinstance(summary, list) and -len(summary) <= key < len(summary):
            summary = summary[key]
        elif isinstance(key, str) and isinstance(summary, dict) and key in summary:
            summary = summary[key]
        else:
            return None
    return summary


def _names(found: list[CaseResults]) -> list[str]:
    return [f.case.case.name for f in found]


def _state_note(found: list[CaseResults], stage: str) -> Paragraph | None:
    """A line naming the cases whose ``stage`` is stale or missing (None when all are up to date)."""
    notes = []
    for f in found:
        if stage in f.failed:
            notes.append(f"{f.case.case.name}: FAILED in its last run: {f.failed[stage]}")
        elif stage in f.missing:
            notes.append(f"{f.case.case.name}: not computed (fsi run computes it)")
        elif stage in f.not_run:
            notes.append(f"{f.case.case.name}: not among the stages fsi run runs for this case ([run] stages)")
        elif stage in f.results and not f.fresh.get(stage, False):
            notes.append(f"{f.case.case.name}: STALE, its case keys changed since it ran (rerun fsi run)")
    return Paragraph(f"{stage} stage: " + "; ".join(notes) + ".") if notes else None


def _with(found: list[CaseResults], stage: str) -> list[CaseResults]:
    return [f for f in found if stage in f.results]


def _shown(found: list[CaseResults], stage: str) -> bool:
    """Whether the report has a section for ``stage``: a case has its result, or fsi run would compute it."""
    return any(stage in f.results or stage in f.missing for f in found)


def _warnings(found: list[CaseResults], stage: str) -> list[Paragraph]:
    """A paragraph for each warning the stage's summaries keep, naming the case and the stage."""
    return [Paragraph(f"{f.case.case.name}, {stage} stage: {warning}") for f in _with(found, stage)
            for warning in f.results[stage].summary.get("warnings", [])]


def _figures(found: list[CaseResults], stage: str, filename: str, caption: str) -> list[Figure]:
    return [Figure(f.results[stage].path(filename), f"{f.case.case.name}: {caption}")
            for f in _with(found, stage) if f.results[stage].path(filename).is_file()]


UVLM_STAGES = ("aero", "fsi", "trim", "derivatives")
"""The stages that fly the UVLM: the case table shows its settings for a case that runs one of them."""


def _planned_span(case) -> float:
    """The wing pair's span [m] from the case (the geometry stage's: tip to tip through the hinges)."""
    return 2.0 * (case.wing.semi_span + abs(case.wing.root_position[1]))


def _planned_area(case) -> float:
    """The wing pair's planform area [m^2] from the case (the planform's exact area, cfd.geometry)."""
    from cfd.geometry import exact_planform_area

    w = case.wing
    return 2.0 * exact_planform_area(w.mesh_outline if w.planform == "mesh" else w.planform, w.semi_span, w.root_chord)


def _none_given(get):
    """A wing mass of exactly 0 (no rods, no skin density: a given-derivatives case's) read as none given, not as a
    massless wing (a trial)."""
    return lambda f: "none given" if get(f) == num(0.0, scale=1e3) else get(f)


def case_table(found: list[CaseResults]) -> Table:
    """The vehicle, its motion and the models, one column per case."""
    def row(label, get):
        return (label, *(get(f) for f in found))

    def geo(key, scale=1.0, planned=None):
        """The geometry stage's value; without that stage the case's own where it gives it (``planned``)."""
        def get(f):
            if "geometry" in f.results:
                return num(_get(f.results["geometry"].summary, key), scale=scale)
            return num(planned(f.case), scale=scale) if planned else DASH
        return get

    def flown(get):  # the UVLM's settings, for a case whose stages fly it (a dynamics-only case listed them unused)
        return lambda f: get(f) if any(s in f.results or s in f.missing for s in UVLM_STAGES) else DASH

    rows = [
        row("description", lambda f: f.case.case.description or DASH),
        row("planform", lambda f: f.case.wing.planform),
        row("span [m]", geo("span", planned=_planned_span)),
        row("root chord [m]", lambda f: num(f.case.wing.root_chord)),
        row("wing pair area [m^2]", geo("wing_area", planned=_planned_area)),
        row("aspect ratio", geo("aspect_ratio", planned=lambda c: _planned_span(c) ** 2 / _planned_area(c))),
        row("mean aerodynamic chord [m]", geo("mean_aerodynamic_chord")),
        row("wing pair mass [g]", _none_given(geo("wing_mass", 1e3, planned=lambda c: 2.0 * c.dynamics.wing_mass
                                                  if c.dynamics else None))),
        row("flapping frequency [Hz]", lambda f: num(f.case.kinematics.frequency_hz)),
        row("stroke, peak to peak [deg]", lambda f: num(2.0 * f.case.kinematics.flap_amplitude_deg)),
        row("incidence of the aero/fsi runs [deg]", flown(lambda f: num(f.case.flight.angle_of_attack_deg))),
        row("speed of the aero/fsi runs [m/s]", flown(lambda f: num(f.case.flight.velocity))),
        row("wing structure", lambda f: "rigid" if f.case.structure.model == "rigid"
            else f"{len(f.case.structure.rods)} Timoshenko rods ({f.case.coupling.scheme} coupling)"),
        row("leading edge", flown(lambda f: {"attached": "attached (full suction)",
                                             "lesp": f"shedding above LESP {num(f.case.aero.critical_lesp)}"}.get(
            f.case.aero.leading_edge, f"suction efficiency eta_s = {num(f.case.aero.kept_suction)}"))),
        row("lattice panels per wing",
            flown(lambda f: f"{f.case.wing.chordwise_panels} x {f.case.wing.spanwise_panels}")),
        row("steps per cycle", flown(lambda f: str(f.case.aero.steps_per_cycle))),
        row("wake", flown(lambda f: f.case.aero.wake)),
        row("tail", _tail_model),
        row("results folder", lambda f: str(f.folder)),
    ]
    return Table(("", *_names(found)), tuple(rows), "the vehicle, its motion and the models (SI units)")


def cycle_table(found: list[CaseResults]) -> Table:
    """Cycle means of the aero (rigid) and fsi (flexible) runs."""
    columns, cols = ["quantity"], []
    for f in found:
        for stage, kind in (("aero", "rigid"), ("fsi", "flexible")):
            if stage in f.results:
                columns.append(f"{f.case.case.name} ({kind})")
                cols.append(f.results[stage].summary)
    rows = [
        ("lift [N]", *(num(_get(s, "lift")) for s in cols)),
        ("net thrust (thrust - drag) [N]", *(num(_get(s, "thrust")) for s in cols)),
        ("X (body) [N]", *(num(_get(s, "mean", "X")) for s in cols)),
        ("Z (body) [N]", *(num(_get(s, "mean", "Z")) for s in cols)),
        ("M (about the CG) [N m]", *(num(_get(s, "mean", "M")) for s in cols)),
        ("periodic", *("yes" if _get(s, "periodic") else "no" for s in cols)),
        ("cycles", *(num(_get(s, "cycles")) for s in cols)),
        ("change of the last cycle's means", *(num(_get(s, "cycle_change"), 3) for s in cols)),
        ("tip deflection amplitude [mm]", *(num(_get(s, "tip_deflection_amplitude"), scale=1e3) for s in cols)),
        ("tip twist amplitude [deg]", *(num(_get(s, "tip_twist_amplitude_deg")) for s in cols)),
        ("coupling iterations per step (per cycle: periodic scheme)",
         *(f"{num(_get(s, 'mean_iterations'), 3)} per {s.get('iterations_per', 'step')}"
           if _get(s, "mean_iterations") is not None else DASH for s in cols)),
    ]
    return Table(tuple(columns), tuple(rows), "cycle means of the last flapping cycle at the speed and incidence of "
                 "the case's [flight] (whole vehicle, parasite drag included; lift and thrust in wind axes)")


def modes_table(found: list[CaseResults]) -> Table | None:
    with_modes = _with(found, "modes")
    if not with_modes:
        return None
    freqs = [f.results["modes"].summary.get("frequencies_hz", []) for f in with_modes]
    count = max(len(x) for x in freqs)
    rows = tuple((str(i + 1), *(num(x[i]) if i < len(x) else DASH for x in freqs)) for i in range(count))
    return Table(("mode", *(f"{f.case.case.name} [Hz]" for f in with_modes)), rows,
                 "natural frequencies of the wing skeleton (clamped at the hinge, not flapping)")


def trim_table(found: list[CaseResults]) -> Table | None:
    with_trim = _with(found, "trim")
    if not with_trim:
        return None
    sums = [f.results["trim"].summary for f in with_trim]
    wing = [_get(f.results["geometry"].summary, "wing_mass") if "geometry" in f.results else None
            for f in with_trim]

    def ratio(s, w):
        return num(100.0 * w / s["mass"], 3) if w and _get(s, "mass") else DASH

    def how(f, s):
        t = f.case.trim
        if s.get("given"):
            return "given in the case (no runs)"
        flight = [u.replace("_", " ") for u in t.unknowns if u != "tail_incidence"]
        solved = s.get("solved", ["X", "Z"] if len(flight) == 2 else ["X"])
        if t.mass == "from-lift":
            forces = f"thrust = drag by the {flight[0]}; weight = mean lift"
        elif len(flight) == 2:
            forces = "thrust = drag and lift = weight by the velocity and angle of attack; mass given"
        else:  # one force equation for the one unknown, the other left out of balance (the summary's residual)
            done, left = ("thrust = drag", "lift = weight") if "X" in solved else ("lift = weight", "thrust = drag")
            forces = f"{done} by the {flight[0]}; mass given, {left} not solved"
        if t.tail:
            moment = "M = 0 by the tunable tail moment"
        elif "tail_incidence" in t.unknowns:
            moment = "M = 0 by the tail incidence"
        else:
            moment = "M not trimmed"
        return f"{forces}; {moment}"

    rows = (
        ("trimmed", *(how(f, s) for f, s in zip(with_trim, sums))),
        ("flight speed U [m/s]", *(num(_get(s, "velocity")) for s in sums)),
        ("incidence [deg]", *(num(_get(s, "angle_of_attack_deg")) for s in sums)),
        ("mass [g]", *(num(_get(s, "mass"), scale=1e3) for s in sums)),
        ("mean lift [N]", *(num(_get(s, "lift")) for s in sums)),
        ("wing pair mass / vehicle mass [%]", *(ratio(s, w) for s, w in zip(sums, wing))),
        ("tunable tail moment [N m]", *(num(_get(s, "tail_moment")) for s in sums)),
        ("tail incidence [deg]", *(num(_get(s, "tail_incidence_deg")) for s in sums)),
        ("residual X_w (wind axes) [N]", *(num(_get(s, "residual", "X"), 3) for s in sums)),
        ("residual Z_w + m g (wind axes) [N]", *(num(_get(s, "residual", "Z"), 3) for s in sums)),
        ("residual M [N m]", *(num(_get(s, "residual", "M"), 3) for s in sums)),
        ("pitch inertia [kg m^2]", *(num(_get(s, "pitch_inertia")) for s in sums)),
        ("runs", *(str(len(s.get("evaluations", []))) for s in sums)),
        ("state", *(str(s.get("message", DASH)) for s in sums)),
    )
    return Table(("", *(f.case.case.name for f in with_trim)), rows,
                 "trim: cycle means in equilibrium (moments about the CG)")


def derivative_verdict(summary: dict, name: str, r2_min: float = 0.99) -> str:
    """What a reader should make of one fitted derivative, by the derivatives stage's own tests: given in the case;
    or its fit's linearity (R^2 against the case's [derivatives] r2_min: "curved" where the stage found a parabola
    fitting the symmetric steps, whose slope is still the derivative at trim, else not linear) and whether the
    runs' cycle-to-cycle scatter exceeds 1 / RESPONSE_TO_SCATTER of its response (fsi/stages/derivatives.py: the
    stage warns that the slope is that uncertain)."""
    from .stages.derivatives import RESPONSE_TO_SCATTER

    if name in summary.get("given", []):
        return "given in the case"
    r2 = _get(summary, "fit_r2", name)
    scatter = _get(summary, "scatter_to_response", name)
    words = []
    if r2 is not None and r2 < r2_min:
        mine = [w for w in summary.get("warnings", []) if w.startswith(f"{name}: ")]
        if any("is curved" in w for w in mine):
            words.append("curved, the symmetric steps keep the slope")
        elif any("with three points" in w for w in mine):
            words.append("not linear: three runs cannot tell a curvature from scatter (give more steps)")
        else:
            words.append("NOT linear: check the runs")
    else:
        words.append("linear")
    if scatter is not None and scatter * RESPONSE_TO_SCATTER > 1.0:
        words.append(f"uncertain by {scatter:.2g} of its response (run scatter)")
    return "; ".join(words)


def derivatives_table(found: list[CaseResults]) -> Table | None:
    with_d = _with(found, "derivatives")
    if not with_d:
        return None
    sums = [f.results["derivatives"].summary for f in with_d]
    columns = ["derivative", "unit"]
    for f in with_d:
        columns += [f.case.case.name, "R^2", "verdict"]
    rows = []
    for name, unit in DERIVATIVES:
        if not any(name in s for s in sums):
            continue
        row = [name, unit]
        for f, s in zip(with_d, sums):
            r2_min = f.case.derivatives.r2_min if f.case.derivatives is not None else 0.99
            row += [num(_get(s, name)), num(_get(s, "fit_r2", name), 5),
                    derivative_verdict(s, name, r2_min) if name in s else DASH]
        rows.append(tuple(row))
    return Table(tuple(columns), tuple(rows), "cycle-averaged stability derivatives at trim (trim stability axes, "
                 "moments about the CG, SI), least-squares slopes of the perturbed runs' cycle means, or the values the "
                 "case gives ([derivatives]; no fit then)")


def _tail_model(found) -> str:
    """The cases table's tail: the trim's tunable moment, a UVLM surface ([tail]), or none (a given trim balances no
    moment: its tail moment is 0; found in a user's trial, the given-derivatives case read "tunable moment")."""
    trim = found.case.trim
    if trim is not None and trim.tail and not trim.given:
        return "tunable moment (trim)"
    return "UVLM surface" if found.case.tail is not None else "none"


def _phase(degrees) -> str:
    """A phase to 0.1 degree (a round-off phase of -1e-14 degrees reads 0)."""
    return num(round(degrees, 1) if isinstance(degrees, float) else degrees, 4)


def _mode_time(mode: dict) -> str:
    if mode.get("neutral"):
        return "neutral"
    if "time_to_half_s" in mode:
        return f"half in {num(mode['time_to_half_s'])}"
    if "time_to_double_s" in mode:
        return f"double in {num(mode['time_to_double_s'])}"
    return DASH


def _pitch_rate_use(summary: dict) -> str:
    """Whether Xq, Zq, Mq entered the eigen-analysis (a stability or sweep summary's include_pitch_rate_derivatives)."""
    return "with Xq, Zq, Mq" if summary.get("include_pitch_rate_derivatives") else "Xq, Zq, Mq taken as 0"


def _mode_kind(mode: dict) -> str:
    """A mode's kind with its classic name where the eigen-analysis gives one (stability.longitudinal.mode_names)."""
    kind, name = mode.get("kind", DASH), mode.get("name")
    if not name:
        return kind
    return f"{kind} ({name.replace(' (', ', ').rstrip(')')})" if "(" in name else f"{kind} ({name})"  # no (a (b))


def _static_margin(summary: dict) -> str:
    """'; neutral point x = ..., static margin ...' of a stability summary that has them, else ''."""
    if summary.get("neutral_point_x") is None or summary.get("static_margin") is None:
        return ""
    return (f"; neutral point x = {num(summary['neutral_point_x'])} m, static margin {num(summary['static_margin'], 3)}"
            f" of the {num(summary.get('static_margin_reference_chord'))} m chord")


def _condition_used(f: CaseResults) -> str:
    """The flight condition the eigen-analysis took (the derivatives stage's: the trim's, or the non-dimensional
    derivatives' m+, Iy+ and g+ where given, which the trim table does not show; a user's trial found the analysis's
    0.174 g nowhere but in a summary file)."""
    cond = _get(f.results["derivatives"].summary, "condition") if "derivatives" in f.results else None
    if not cond:
        return ""
    return (f", U0 = {num(_get(cond, 'velocity'))} m/s, m = {num(_get(cond, 'mass'), scale=1e3)} g, "
            f"Iy = {num(_get(cond, 'pitch_inertia'))} kg m^2, g = {num(_get(cond, 'gravity'))} m/s^2")


def eigen_tables(f: CaseResults) -> list:
    s = f.results["stability"].summary
    modes = s.get("modes", [])
    name = f.case.case.name
    values = Table(("mode", "kind", "Re lambda [1/s]", "Im lambda [1/s]", "time to half / double [s]", "period [s]",
                    "damping ratio", "natural frequency [rad/s]"),
                   tuple((str(m.get("mode", i + 1)), _mode_kind(m), num(_get(m, "eigenvalue", 0)),
                          num(_get(m, "eigenvalue", 1)), _mode_time(m), num(m.get("period_s")),
                          num(m.get("damping_ratio"), 3), num(m.get("natural_frequency_rad_s")))
                         for i, m in enumerate(modes)),
                   f"{name}: eigenvalues of the longitudinal equations at trim{_condition_used(f)} "
                   f"({'stable' if s.get('stable') else 'UNSTABLE'}; "
                   f"{_pitch_rate_use(s)}{_static_margin(s)})")
    parts = ("u", "w", "q", "theta")
    vectors = Table(("mode", "kind", "|u/U|", "u phase [deg]", "|w/U|", "w phase [deg]", "|q c/U|", "q phase [deg]",
                     "|theta|", "theta phase [deg]"),
                    tuple((str(m.get("mode", i + 1)), _mode_kind(m),
                           *(x for p in parts for x in (num(_get(m, "eigenvector_nondim", p, 0)),
                                                        _phase(_get(m, "eigenvector_nondim", p, 1)))))
                          for i, m in enumerate(modes)),
                    f"{name}: eigenvectors, magnitude and phase of u/U, w/U, q c/U and theta (normalised to theta, "
                    f"or to the largest component of a mode without pitch)")
    return [values, vectors]


def sweep_table(found: list[CaseResults]) -> Table | None:
    with_s = _with(found, "sweep")
    if not with_s:
        return None
    sums = [f.results["sweep"].summary for f in with_s]

    def span(s):
        v = s.get("values") or []
        return f"{num(v[0])} to {num(v[-1])} ({len(v)} values)" if v else DASH

    rows = (
        ("parameter", *(s.get("parameter", DASH) for s in sums)),
        ("unit", *(s.get("unit", DASH) for s in sums)),
        ("range", *(span(s) for s in sums)),
        ("neutral point (Mw = 0, in the sweep's measure)", *(num(s.get("neutral_point"), 4) for s in sums)),
        ("stable share of the range", *(num(s.get("stable_fraction"), 3) for s in sums)),
        ("critical values (stability changes)", *(", ".join(num(c, 5) for c in s.get("critical", [])) or "none"
                                                  for s in sums)),
        ("direction at the critical values (from the sweep's start to its stop)",
         *(", ".join(str(d) for d in s.get("critical_direction") or []) or DASH for s in sums)),
        ("pitch-rate derivatives", *(_pitch_rate_use(s) for s in sums)),
        ("trimmed again at each CG", *(RETRIM_LABELS.get(s.get("retrim"), DASH) for s in sums)),
        ("mean pitching moment the shift leaves at the range's ends [N m]",
         *(", ".join(num(m, 3) for m in s.get("untrimmed_moment") or []) or DASH for s in sums)),
    )
    return Table(("", *(f.case.case.name for f in with_s)), rows, "root locus of the CG position")


RETRIM_LABELS = {"dynamic-pressure": "by a load scaling with the dynamic pressure (the tail's incidence): Mu - 2 M0'/U",
                 "none": "no (the derivatives moved alone: a constant trim moment's vehicle, or the study's procedure)"}


def _loads(found: list[CaseResults], where: Path) -> list:
    """The coefficient figure of every case's aero (rigid) and fsi (flexible) runs and the table of their cycle
    means. A run two cases share (a flexible case's rigid reference is the rigid case's own run: the same stored
    inputs) is drawn once, named after both; a history that cannot be read is said so, not fatal."""
    import dataclasses

    from .report_figures import cycle_coefficients, plot_coefficients

    blocks, runs, drawn = [], [], {}
    for f in found:
        geo = f.results.get("geometry")
        for stage, kind in (("aero", "rigid"), ("fsi", "flexible")):
            r = f.results.get(stage)
            if r is None or geo is None or not r.path("history.h5").is_file():
                continue
            key = (stage, r.summary.get("inputs_hash"), r.summary.get("version"))
            if key in drawn:
                i = drawn[key]
                runs[i] = dataclasses.replace(runs[i], label=f"{runs[i].label} = {f.case.case.name} ({kind})")
                continue
            label = f"{f.case.case.name} ({kind})" if len(found) > 1 or "fsi" in f.results else f.case.case.name
            try:
                runs.append(cycle_coefficients(
                    r.path("history.h5"), label, stage == "fsi", float(r.summary.get("velocity", f.case.flight.velocity)),
                    float(r.summary.get("angle_of_attack_deg", f.case.flight.angle_of_attack_deg)),
                    f.case.flight.air_density, float(geo.summary["wing_area"]),
                    float(geo.summary["mean_aerodynamic_chord"])))
            except (OSError, KeyError, ValueError) as error:  # a torn file, results of an older version
                blocks.append(Paragraph(f"{label}: the last cycle could not be read from {r.path('history.h5')} "
                                        f"({type(error).__name__}: {error}); fsi run --force recomputes it"))
                continue
            drawn[key] = len(runs) - 1
    if runs:
        plot_coefficients(runs, where / "coefficients.png",
                          "force coefficients over the last cycle (q S, q S c with the wing pair's area and mean "
                          "aerodynamic chord); downstroke shaded")
        kinds = sorted({r.flexible for r in runs})
        styles = {False: "rigid (dashed)", True: "flexible (solid)"}
        which = " and ".join(styles[k] for k in kinds) + (" runs" if len(runs) > 1 else " run")
        blocks.insert(0, Figure(where / "coefficients.png", "lift, net thrust (thrust - drag) and pitching-moment "
                                f"coefficients over the last cycle, {which}, the flap angle on top, the downstroke "
                                "shaded"))
    table = cycle_table(found)
    if len(table.columns) > 1:
        blocks.append(table)
    return blocks


def dynamics_table(found: list[CaseResults]) -> Table:
    """The flight simulations' end states and last-cycle means, one column per case and model (multi-body, single
    body), and the largest differences between the two."""
    columns, cols = ["quantity"], []
    for f in _with(found, "dynamics"):
        s = f.results["dynamics"].summary
        for model in s.get("models", []):
            label = {"multibody": "multi-body", "single": "one body"}.get(model, model)
            columns.append(f"{f.case.case.name} ({label})")
            cols.append((s, model))

    def end(*keys, scale=1.0):
        return tuple(num(_get(s, "final_state", model, *keys), scale=scale) for s, model in cols)

    def mean(*keys):
        return tuple(num(_get(s, "cycle_means", model, *keys)) for s, model in cols)

    def difference(key):
        return tuple(num(_get(s, "differences", key)) if model == "multibody" else DASH for s, model in cols)

    rows = [
        ("duration [s]", *end("t")),
        ("final x (inertial) [m]", *end("position", 0)),
        ("final altitude [m]", *end("altitude")),
        ("final pitch angle [deg]", *end("euler_deg", 1)),
        ("final u, body [m/s]", *end("velocity", 0)),
        ("final w, body [m/s]", *end("velocity", 2)),
        ("final q [deg/s]", *end("rates_deg", 1)),
        ("last cycle's mean u [m/s]", *mean("velocity", 0)),
        ("last cycle's mean w [m/s]", *mean("velocity", 2)),
        ("last cycle's mean q [deg/s]", *mean("rates_deg", 1)),
        ("last cycle's q amplitude [deg/s]", *mean("rates_amplitude_deg", 1)),
        ("multi-body - one body: largest |position| difference [m]", *difference("max_position")),
        ("multi-body - one body: largest |rate| difference [deg/s]", *difference("max_rates_deg")),
    ]
    return Table(tuple(columns), tuple(rows), "the flight simulation: the end state and the last complete flap "
                                              "cycle's means, each model from the same start")


def study_document(found: list[CaseResults], where: Path) -> Document:
    """The report of ``found`` (one or several cases); ``where`` is the folder the report is written to (its own
    figure goes there)."""
    names = _names(found)
    doc = Document(f"Flapping-wing study: {' vs '.join(names)}")
    doc.add(Paragraph(f"fsi {__version__}. Results read from {', '.join(str(f.folder) for f in found)}. SI units; "
                      "body axes x forward, z down; M nose up; angles in degrees."))
    stale = [f"{f.case.case.name}/{n}" for f in found for n in f.results if not f.fresh.get(n, False)]
    if stale:
        doc.add(Paragraph("STALE (their case keys changed since they ran; rerun fsi run): " + ", ".join(stale) + "."))

    doc.add(Heading("Cases"), _state_note(found, "geometry"), case_table(found))
    doc.add(*_figures(found, "geometry", "plan.png", "plan view of the lattice and the skeleton"))

    if _shown(found, "aero") or _shown(found, "fsi"):
        doc.add(Heading("Loads over the last flapping cycle"), _state_note(found, "aero"), _state_note(found, "fsi"))
        doc.add(*_loads(found, where))
    if _shown(found, "fsi"):
        doc.add(Heading("Wing deformation"))
        doc.add(*_figures(found, "fsi", "snapshots.png", "the deformed wing over a downstroke (blue) on the rigid "
                                                         "wing at the same flap angle (grey)"))
        doc.add(*_figures(found, "fsi", "deflection.png", "tip deflection and twist over the last cycle"))
        doc.add(*_warnings(found, "fsi"))

    if _shown(found, "modes"):
        doc.add(Heading("Natural modes of the skeleton"), _state_note(found, "modes"), modes_table(found))
        doc.add(*_figures(found, "modes", "modes.png", "the first mode shapes"))

    if _shown(found, "trim"):
        doc.add(Heading("Trim"), _state_note(found, "trim"), trim_table(found))
        doc.add(*_figures(found, "trim", "scan.png", "thrust - drag and lift of the trim's runs, against the flight "
                                                    "speed (or the incidence, where it is a trim unknown)"))
        doc.add(*_warnings(found, "trim"))

    if _shown(found, "derivatives"):
        doc.add(Heading("Stability derivatives"), _state_note(found, "derivatives"), derivatives_table(found))
        doc.add(*_warnings(found, "derivatives"))

    if _shown(found, "stability"):
        doc.add(Heading("Longitudinal eigen-analysis"), _state_note(found, "stability"))
        for f in _with(found, "stability"):
            doc.add(*eigen_tables(f))
        doc.add(*_figures(found, "stability", "eigenvalues.png", "eigenvalues in the complex plane"))
        doc.add(*_warnings(found, "stability"))

    if _shown(found, "sweep"):
        doc.add(Heading("CG sweep (root locus)"), _state_note(found, "sweep"), sweep_table(found))
        for f in _with(found, "sweep"):
            critical = f.results["sweep"].summary.get("critical") or []
            marked = ("the roots at the critical CG marked (red)" if critical else
                      "no critical CG in the swept range: the stability does not change over it")
            doc.add(*_figures([f], "sweep", "root_locus.png", f"root locus over the CG position, {marked}; the "
                                                              "region near the imaginary axis zoomed"))

    if _with(found, "dynamics"):
        doc.add(Heading("Multi-body flight simulation"), dynamics_table(found))
        doc.add(*_warnings(found, "dynamics"))
        for name, caption in (("velocity.png", "body velocities"), ("rates.png", "body angular rates"),
                              ("attitude.png", "attitude"), ("position.png", "trajectory")):
            doc.add(*_figures(found, "dynamics", name, caption))
    return doc


REPORT_VERSION = "3"  # 2: report.md escapes a case's markup; the three-run fits' verdict; 3: the flight
# simulation's table and warnings, the case's span and area without the geometry stage, the UVLM's settings only where
# a stage flies it
"""Bumped when the report's content changes: a report written by another version is written again."""


REPORT_NAME_MAX = 128
"""The longest folder name of a comparison report; a longer one takes the first names cut short and a digest of all."""


def report_folder(found: list[CaseResults], out: Path) -> Path:
    """Where the report goes: ``<out>/<case>/report`` for one case, ``<out>/report--<a>--<b>...`` for several."""
    if len(found) == 1:
        return found[0].folder / "report"
    names = _names(found)
    name = "--".join(["report", *names])
    if len(name) > REPORT_NAME_MAX:  # three names of 100 characters exceeded a file name (a hostile-file trial)
        digest = hashlib.sha256("\n".join(names).encode()).hexdigest()[:12]
        name = "--".join(["report", *(n[:24] for n in names[:3]), f"{len(names)}-cases-{digest}"])
    return Path(out).expanduser() / name


def report_key(found: list[CaseResults]) -> str:
    """A digest of what the report shows: the version and, per case, the case as resolved (its table shows keys no
    stage reads, such as the description) and each stored stage's inputs hash, run time and freshness (a stage
    recomputed, or a case edited, changes it)."""
    import hashlib
    import json

    from .case import case_to_toml

    state = {"version": f"{__version__}/{REPORT_VERSION}", "cases": [
        {"name": f.case.case.name, "folder": str(f.folder), "missing": f.missing, "case": case_to_toml(f.case),
         "stages": {n: [r.summary.get("inputs_hash"), r.summary.get("wall_time_s"), f.fresh.get(n)]
                    for n, r in f.results.items()}} for f in found]}
    return hashlib.sha256(json.dumps(state, sort_keys=True).encode()).hexdigest()


def write_study_report(found: list[CaseResults], out: Path, only_if_changed: bool = False) -> tuple[Path, bool]:
    """Write report.html (self-contained) and report.md into :func:`report_folder`; (the HTML's path, whether it
    was written). With ``only_if_changed`` an existing report of the same :func:`report_key` is kept as it is
    (an up-to-date ``fsi run`` writes nothing)."""
    from .report_document import to_html, to_markdown
    from .store import RESULTS_MARKER, claim_results_folder, read_json, refuse_link, write_json, write_text

    for f in found:  # the report is written into fsi's own folders only, and reads results that exist
        if not (f.folder / RESULTS_MARKER).is_file():
            state = "was not made by fsi" if f.folder.exists() else "does not exist"
            raise UserError(f"no results of case {f.case.case.name!r}: {f.folder} {state} (fsi run "
                            f"{f.case.source or 'CASE.toml'} --out {Path(out)} computes them)")
    where = report_folder(found, out)
    refuse_link(where)
    if len(found) > 1:
        claim_results_folder(where)
    key = report_key(found)
    marker = where / "report.json"
    if only_if_changed and (where / "report.html").is_file() and marker.is_file():
        try:
            if read_json(marker).get("key") == key:
                return where / "report.html", False
        except (OSError, ValueError):
            pass
    where.mkdir(parents=True, exist_ok=True)
    doc = study_document(found, where)
    write_text(where / "report.md", to_markdown(doc, where))
    write_text(where / "report.html", to_html(doc))
    write_json(marker, {"key": key, "cases": _names(found)})
    return where / "report.html", True
