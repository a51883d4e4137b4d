"""Stage `derivatives`: cycle-averaged stability derivatives around trim.

The perturbed runs of stability/derivatives.py (u-series: U0 + du at the trim
attitude; w-series: w = U0 tan(d_alpha) at fixed u; optional q-series from
[derivatives] pitch_rate_steps: a steady pitch rate q about the CG at the trim
speed and attitude, fsi.aero_runs.run_aero's pitch_rate) are
independent jobs submitted through one executor (``ctx.executor``: local
processes with ``--workers N``, or Dask) and kept one by one in the results
folder's job store as they finish (``ctx.map_jobs``, fsi.jobstore: an interrupted
stage computes only the missing runs when it runs again). The trim point's forces come from the
trim stage (no rerun). Forces are resolved in the trim stability axes and
fitted by least squares. Given values in [derivatives] replace the fitted ones;
with all six given no run is made (dimensional SI, or Sun-group
non-dimensional with m+, Iy+, g+: stability/nondim.py).

Writes summary.json (Xu, Xw, Zu, Zw, Mu, Mw [SI] (+ Xq, Zq, Mq), samples,
fit_r2, residuals, nondimensional, condition: the flight condition the
stability and sweep stages use) and samples.npz.
"""

from __future__ import annotations

import math

import numpy as np

from stability.derivatives import Perturbation, Sample, body_to_stability, fit_derivatives, perturbation_plan
from stability.longitudinal import Derivatives, FlightCondition
from stability.nondim import (
    CONVENTION,
    Reference,
    derivatives_from_nondim,
    derivatives_to_nondim,
    gravity_from_nondim,
    gravity_to_nondim,
    inertia_from_nondim,
    inertia_to_nondim,
    mass_from_nondim,
    mass_to_nondim,
)

from ..case.stability import DERIVATIVE_NAMES, PITCH_RATE_NAMES
from ..errors import UserError
from ..store import write_npz
from ..jobs import FLEXIBLE_SECTIONS, mean_forces_and_scatter
from .base import Stage, StageContext
from .trim import AERO_SECTIONS, FLEXIBLE_FILES, GEOMETRY_FILES, flight_job, unbalanced_trim


SAMPLES_UNITS = ("X, Z [N]: the runs' cycle-mean forces in body axes (x forward, z down), M [N m] about the CG; "
                 "X_stability, Z_stability [N]: the same forces in the trim's stability axes, which the derivatives "
                 "are fitted in (summary.json); velocity [m/s]; angle_of_attack [rad]; pitch_rate [rad/s]; value: the "
                 "perturbation of its series (u, w [m/s]; q [rad/s])")
"""What samples.npz's arrays are (its ``units`` entry): a reader refitting the derivatives from the file must take
the stability-axis forces (found in a user's trial: the body-axis X gave Xw of the opposite sign)."""


def hover_reference_error(case) -> UserError:
    """The error of a trim speed of 0 (hover) without [derivatives] reference_speed: the non-dimensional forms and
    the eigenvectors' scales need a speed."""
    return UserError(f"{case.source or 'case'}: derivatives.reference_speed: needed when the trim speed is 0 (hover): "
                     "give the mean wing speed [m/s]")


def condition(ctx: StageContext) -> dict:
    """The flight condition at trim (SI), with the reference quantities of the non-dimensional forms."""
    case, t = ctx.case, ctx.inputs["trim"].summary
    dcfg = case.derivatives
    U0 = float(t["velocity"])
    ref_speed = dcfg.reference_speed or U0
    if ref_speed <= 0.0:
        raise hover_reference_error(case)
    ref = Reference(speed=ref_speed, chord=dcfg.reference_chord or t["reference"]["chord"],
                    area=dcfg.reference_area or t["reference"]["area"], density=t["reference"]["density"])
    mass = float(t["mass"])
    iy = float(t["pitch_inertia"])
    g = float(t["gravity"])
    if dcfg.given_form == "nondimensional":
        mass = mass_from_nondim(dcfg.mass_nondim, ref) if dcfg.mass_nondim else mass
        iy = inertia_from_nondim(dcfg.pitch_inertia_nondim, ref) if dcfg.pitch_inertia_nondim else iy
        g = gravity_from_nondim(dcfg.gravity_nondim, ref) if dcfg.gravity_nondim else g
    return {
        "mass": mass, "pitch_inertia": iy, "velocity": U0, "gravity": g,
        "angle_of_attack_deg": float(t["angle_of_attack_deg"]), "cg": list(t["cg"]),
        "reference_speed": ref.speed, "reference_chord": ref.chord, "reference_area": ref.area,
        "density": ref.density, "reference_time": ref.time,
        "mass_nondim": mass_to_nondim(mass, ref), "pitch_inertia_nondim": inertia_to_nondim(iy, ref),
        "gravity_nondim": gravity_to_nondim(g, ref), "speed_ratio": U0 / ref.speed,
        "trim_unbalanced": unbalanced_trim(t),
    }


MAX_REFINEMENTS = 2
"""Reruns of the perturbed runs at a tighter periodicity tolerance when their means are too uncertain."""
MIN_TOLERANCE = 1e-6
"""The tightest periodicity tolerance the derivatives ask for."""
MAX_TIGHTENING = 30.0
"""The most a refinement divides the periodicity tolerance by: a tolerance far below the free wake's own
cycle-to-cycle scatter is never met, and its runs fly twice [aero] max_cycles. Measured on the flexible dove
(cases/dove-flexible.toml, one run each, 2026-12-24), whose first round at 2e-3 asked for a factor 28: with at most
10 per round the stage flew 2e-4 and 6.6e-5 (201 s; the worst scatter ratio 0.076, then 0.27), with 30 it flew
7.1e-5 (120 s; 0.044, within the 1/20 asked)."""
RESPONSE_TO_SCATTER = 20.0
"""A derivative's response over its series, |slope| x largest step, must be this many times the uncertainty of
its runs' means (the last cycle's change of the mean): the slope is then within 5 % of scatter with one step on
either side of trim, about 6 % with two (at most 1.21 times the ratio). The uncertainty is the last change: a
slow transient left in the means (a factor q per cycle) is q / (1 - q) times larger, and where it differs from
run to run of a series it does not cancel in the slope (coupling.periodic)."""


def needed_tolerance(tolerance: float, fit, samples, scatter: dict) -> tuple[float | None, dict]:
    """(a tighter periodicity tolerance, or None when the runs' means are certain enough; the ratio of scatter to
    response of every derivative). A run's cycle means move by about the tolerance times the amplitude from cycle
    to cycle (coupling.periodic), so the tolerance is scaled by the worst response-to-scatter shortfall, with a
    factor 2 of margin."""
    ratios = {}
    for name, fitted in fit.fits.items():
        runs = [s for s in samples if s.run.series == name[1]]  # Xu -> the u-series
        response = abs(fitted.slope) * max(abs(s.run.value) for s in runs)
        noise = [scatter.get(s.run) for s in runs]
        noise = [n[2] if name.startswith("M") else float(np.hypot(n[0], n[1])) for n in noise if n is not None]
        if not noise or not all(np.isfinite(noise)) or response == 0.0:
            continue
        ratios[name] = max(noise) / response
    worst = worst_ratio(ratios)
    if worst * RESPONSE_TO_SCATTER <= 1.0:
        return None, ratios
    tighter = max(tolerance / min(MAX_TIGHTENING, 2.0 * worst * RESPONSE_TO_SCATTER), MIN_TOLERANCE)
    return (tighter if tighter < tolerance else None), ratios


def follows_tolerance(before: float, after: float, loose: float, tight: float) -> bool:
    """Whether the runs' scatter (the worst ratio to response, ``before`` at tolerance ``loose``, ``after`` at
    ``tight``) came down with the tolerance: by at least the square root of the tolerance's factor. Scatter that
    the tolerance sets falls in proportion (a factor 7 for a tolerance 7 times tighter); the free wake's own does
    not fall at all; between the two, a run flown again at a still tighter tolerance would buy less than half of
    what it costs in cycles (measured on the flexible dove: 0.18 to 0.09 for a tolerance 7.4 times tighter, then
    0.09 to 0.068 for 3.6 times, a third round of 117 s)."""
    return before / max(after, 1e-300) >= np.sqrt(loose / tight)


def worst_ratio(ratios: dict) -> float:
    return max(ratios.values(), default=0.0)


def reference_of(cond: dict) -> Reference:
    return Reference(cond["reference_speed"], cond["reference_chord"], cond["reference_area"], cond["density"])


def flight_condition_of(cond: dict) -> FlightCondition:
    """FlightCondition in the trim stability axes of level flight (W0 = 0, Theta0 = 0)."""
    return FlightCondition(mass=cond["mass"], pitch_inertia=cond["pitch_inertia"], U0=cond["velocity"], gravity=cond["gravity"])


def derivatives_of(summary: dict, pitch_rate: bool) -> Derivatives:
    """The Derivatives of a derivatives-stage summary (pitch-rate terms 0 unless asked and present)."""
    vals = {k: float(summary[k]) for k in DERIVATIVE_NAMES}
    if pitch_rate:
        vals.update({k: float(summary.get(k, 0.0)) for k in PITCH_RATE_NAMES})
    return Derivatives(**vals)


def run(ctx: StageContext) -> dict:
    case, dcfg = ctx.case, ctx.case.derivatives
    t = ctx.inputs["trim"].summary
    cond = condition(ctx)
    ref = reference_of(cond)
    alpha0 = math.radians(cond["angle_of_attack_deg"])
    given = dcfg.given_values()
    samples: list[Sample] = []
    fit = None
    refinements: list[dict] = []
    tolerance = None
    scatter_ratio: dict = {}
    if dcfg.all_given():
        values = dict(given)
        ctx.log("all six derivatives given: no perturbed runs")
        if dcfg.pitch_rate_steps:
            ctx.warn("derivatives.pitch_rate_steps ignored: with all six of Xu..Mw given no runs are made "
                     "(give Xq, Zq, Mq, or remove a given value to run the series)")
    else:
        if t.get("given"):
            raise UserError(f"{case.source or 'case'}: derivatives: perturbed runs need a computed trim "
                            "([trim] given = false) or all six derivatives given")
        q_steps = [float(s) for s in dcfg.pitch_rate_steps]
        speed = float(cond["velocity"])
        too_large = [s for s in dcfg.velocity_steps if speed > 0.0 and abs(s) >= speed]
        if too_large:  # a step to standstill or backwards is no perturbation of forward flight (hover's are)
            raise UserError(f"{case.source or 'case'}: derivatives.velocity_steps {too_large}: a perturbation of the "
                            f"trimmed {speed:.4g} m/s must be smaller than it (|step| < {speed:.4g} m/s)")
        plan = perturbation_plan(cond["velocity"], alpha0, dcfg.velocity_steps,
                                 [math.radians(a) for a in dcfg.alpha_steps_deg], q_steps, include_trim=False)
        if not t.get("forces"):
            raise UserError("derivatives: the trim summary has no trim forces")
        trim_point = Perturbation("trim", 0.0, cond["velocity"], alpha0)
        trim_sample = Sample(trim_point, t["forces"]["X"], t["forces"]["Z"], t["forces"]["M"])
        # the trimmed tail incidence when the trim solved for it (else the case's own [tail])
        incidence = t.get("tail_incidence_deg") if "tail_incidence" in t.get("unknowns", ()) else None
        tolerance = dcfg.periodic_tolerance or case.aero.periodic_tolerance
        kept, rounds = None, []  # (fit, samples, its record in rounds) of the least scattered round
        for attempt in range(MAX_REFINEMENTS + 1):
            # after a refinement the trim point is flown again too, at the same tolerance: its mean enters every fit
            points = plan if attempt == 0 and tolerance == case.aero.periodic_tolerance else [trim_point] + plan
            # every run at the trim attitude (gravity on a flexible wing): the w-series changes alpha, not theta
            items = [flight_job(ctx, p.velocity, p.angle_of_attack, p.pitch_rate, tail_incidence_deg=incidence,
                                periodic_tolerance=tolerance, attitude=alpha0) for p in points]
            again = " and the trim point again" if len(points) > len(plan) else ""  # (its mean enters every fit)
            ctx.log(f"{len(plan)} perturbed runs{again} on {ctx.workers} worker(s), periodicity tolerance "
                    f"{tolerance:.3g}")
            with ctx.progress(total=len(items), desc="perturbed runs") as bar:
                results = ctx.map_jobs(mean_forces_and_scatter, items, progress=bar.update)
            fresh = [Sample(p, *r[:3]) for p, r in zip(points, results)]
            scatter = {p: r[3:] for p, r in zip(points, results)}  # per run: how far its means moved
            samples = fresh if points[0] is trim_point else [trim_sample] + fresh
            try:
                fit = fit_derivatives(samples, alpha0, r2_min=dcfg.r2_min)
            except ValueError as error:
                raise UserError(f"{case.source or 'case'}: derivatives: {error}") from None
            previous = worst_ratio(scatter_ratio) if attempt else float("inf")
            tighter, scatter_ratio = needed_tolerance(tolerance, fit, samples, scatter)
            rounds.append({"periodic_tolerance": tolerance, "scatter_to_response": scatter_ratio})
            if kept is None or worst_ratio(scatter_ratio) < worst_ratio(kept[2]["scatter_to_response"]):
                kept = (fit, samples, rounds[-1])
            if tighter is not None and attempt and not follows_tolerance(previous, worst_ratio(scatter_ratio),
                                                                         rounds[-2]["periodic_tolerance"],
                                                                         tolerance):
                # still too uncertain, and not much less than at the looser tolerance: the wake's own scatter, or
                # runs that end at their cycle limit before they meet the tolerance (a prescribed wake does not
                # scatter: there it can only be the limit; a user's trial was told of a free wake it did not have)
                limit = f"[aero] max_cycles = {case.aero.max_cycles}"
                ctx.warn("the runs' cycle means scatter nearly as much at the tighter periodicity tolerance: " + (
                    f"they end at {limit} before they meet it (a prescribed wake does not scatter); raise it, or take "
                    "larger [derivatives] steps" if case.aero.wake == "prescribed" else
                    f"the free wake's own cycle-to-cycle scatter, or runs that end at {limit} before they meet it; "
                    "take larger [derivatives] steps"))
                break
            # a fixed cycle count ([aero] cycles) does not depend on the tolerance: nothing to refine
            if case.aero.cycles or tighter is None or attempt == MAX_REFINEMENTS:
                break
            noisy = ", ".join(f"{v:.2g} of the {k} response" for k, v in scatter_ratio.items()
                              if v * RESPONSE_TO_SCATTER > 1.0)
            ctx.warn(f"the runs' cycle means move by {noisy} at the periodicity tolerance "
                     f"{tolerance:.3g}: flying them again at the periodicity tolerance {tighter:.3g}")
            tolerance = tighter
        fit, samples, record = kept
        if record is not rounds[-1]:
            # a tighter tolerance buys nothing below the free wake's own scatter, where a round's means are as
            # likely to scatter more as less (measured on the flexible dove: the worst ratio 0.076 at 2e-4, then
            # 0.27 at 6.6e-5): the derivatives are the least scattered round's
            ctx.log(f"the runs at the periodicity tolerance {record['periodic_tolerance']:.3g} scattered least "
                    f"(their worst ratio to a derivative's response {worst_ratio(record['scatter_to_response']):.3g}, "
                    f"against {worst_ratio(scatter_ratio):.3g} at {tolerance:.3g}): their derivatives are kept")
        tolerance, scatter_ratio = record["periodic_tolerance"], record["scatter_to_response"]
        refinements = [r for r in rounds if r is not record]  # the rounds flown and not kept, in order
        for w in fit.warnings:
            ctx.warn(w)
        for name, ratio in scatter_ratio.items():
            if ratio * RESPONSE_TO_SCATTER > 1.0:
                ctx.warn(f"{name}: the runs' cycle means are uncertain by {ratio:.2g} of its response over the steps "
                         f"(periodicity tolerance {tolerance:.3g}): the slope is that uncertain; larger steps help")
        values = fit.derivatives.as_dict(pitch_rate=fit.pitch_rate)
        for k, v in given.items():
            if k in values:
                ctx.log(f"{k}: given value {v} replaces the fitted {values[k]:.6g}")
        values.update(given)
    if dcfg.given_form == "nondimensional":
        nd = dict(values)
        values = derivatives_from_nondim(nd, ref).as_dict(pitch_rate=any(k in nd for k in PITCH_RATE_NAMES))
        values = {k: v for k, v in values.items() if k in nd}
    d = Derivatives(**{k: values.get(k, 0.0) for k in DERIVATIVE_NAMES + PITCH_RATE_NAMES})
    nondim = {k: v for k, v in derivatives_to_nondim(d, ref).items() if k in values}
    summary = {k: float(v) for k, v in values.items()}
    summary.update({
        "given": sorted(given),
        "runs": len(samples) - 1 if samples else 0,
        "samples": [_sample_dict(s, alpha0) for s in samples],
        "fit_r2": fit.r2 if fit else {},
        "periodic_tolerance": tolerance,  # of the perturbed runs (None without runs)
        "scatter_to_response": scatter_ratio,  # uncertainty of the runs' means over each derivative's response
        "refinements": refinements,
        "residuals": fit.residuals if fit else {},
        "nondimensional": nondim,
        "nondimensional_convention": CONVENTION,
        "alpha_derivatives": {f"{k[0]}_alpha": float(values[k]) * cond["velocity"] for k in ("Xw", "Zw", "Mw")},
        "condition": cond,
        "axes": "trim stability axes (x along the trim flight path, z down), moments about the CG",
    })
    if samples:
        X, Z = np.array([s.X for s in samples]), np.array([s.Z for s in samples])
        X_stability, Z_stability = body_to_stability(X, Z, alpha0)
        write_npz(ctx.dir / "samples.npz",
                  series=np.array([s.run.series for s in samples]),
                  value=np.array([s.run.value for s in samples]),
                  velocity=np.array([s.run.velocity for s in samples]),
                  angle_of_attack=np.array([s.run.angle_of_attack for s in samples]),
                  pitch_rate=np.array([s.run.pitch_rate for s in samples]),
                  X=X, Z=Z, M=np.array([s.M for s in samples]), X_stability=X_stability, Z_stability=Z_stability,
                  units=np.array(SAMPLES_UNITS))
    return summary


def _sample_dict(s: Sample, alpha0: float) -> dict:
    Xs, Zs = body_to_stability(s.X, s.Z, alpha0)
    return {"run": s.run.label(), "series": s.run.series, "value": s.run.value, "velocity": s.run.velocity,
            "angle_of_attack_deg": math.degrees(s.run.angle_of_attack), "pitch_rate": s.run.pitch_rate,
            "X": s.X, "Z": s.Z, "M": s.M, "X_stability": float(Xs), "Z_stability": float(Zs)}


STAGE = Stage(
    name="derivatives",
    reads=AERO_SECTIONS + ("derivatives",),
    needs=("geometry", "trim"),
    uses=GEOMETRY_FILES,
    flexible_reads=FLEXIBLE_SECTIONS,
    flexible_uses=FLEXIBLE_FILES,
    parallel=True,
    writes_outputs=False,  # its runs write no ParaView series
    # 2: [vehicle] cg measured from the wing-root leading edge (DESIGN.md §4), not the frame origin;
    # 3: the perturbed runs fly the geometry stage's lattice (before: one rebuilt from [wing])
    # 4: a refinement that did not bring the scatter down with the tolerance is the last; 5: as aero 4;
    # 6: a flexible wing's runs take gravity at the trim attitude (the w-series' alpha turned it)
    # 7: the flexible wing's skin moved with the lattice (structure.skin_mass), the sections' rotary inertia in the
    # flapping frame, the q-series' pull-up on the skeleton
    # 8: the strong scheme's steps take the air's apparent mass (coupling.added_mass)
    # 9: as aero 5
    # 10: the least scattered round kept; a refinement tightens up to 30 times (MAX_TIGHTENING)
    version="17",  # 11: as aero 6 and fsi 9; 12: as fsi 10; 13: as aero 7 and fsi 11; 14: samples.npz's units and
    # stability-axis forces; as aero 8 and fsi 13; 15: as aero 9 and fsi 14; 16: the condition's trim_unbalanced;
    # 17: as aero 10 and fsi 17, nondimensional_convention
    func=run,
    applies=lambda case: case.derivatives is not None and case.trim is not None,
    requirement="[trim] and [derivatives] sections",
)
