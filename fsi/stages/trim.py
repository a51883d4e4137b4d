"""Stage `trim`: steady level flight of the averaged model (stability/trim.py).

Runs the aerodynamics itself through ``fsi.aero_runs.run_aero`` (rigid wing or
coupled, as the case says) at each (velocity, alpha) the search asks for, the
scan in parallel through ``ctx.executor``, every run kept in the job store as it
finishes (``ctx.map_jobs``, fsi.jobstore); needs only `geometry`: its lattice
(the runs' wing and the reference chord and area, computed from it as the geometry
stage's summary does: the file the stage's hash covers). With ``[trim] given = true`` the [flight] velocity and
angle of attack and the [vehicle] mass are taken as the trim state, no runs.

Writes summary.json (DESIGN.md §6 keys velocity, angle_of_attack_deg, mass,
tail_moment, residual {X, Z, M}; plus evaluations, converged, moment_trimmed (false where the pitching moment is
left untrimmed: no tail moment and no tail incidence among the unknowns; the message says so), forces, reference, the
pitch inertia and its origin, and tail_incidence_deg: the [tail]'s, or the trimmed one
when it is an unknown; the derivatives' runs fly at it; failed_scan: the scan's points whose runs failed and were
left out, each with its message, with a warning: stability.trim)
and scan.png (thrust - drag and lift against the unknown, as in the study's
figs. 5 and 6).
"""

from __future__ import annotations

import math

import numpy as np

from cfd.geometry import planform_properties
from stability.derivatives import body_to_stability
from stability.trim import FailedRun, TrimError, TrimSettings, trim

from ..builders import load_skeleton
from ..errors import StageError, UserError
from ..jobs import FLEXIBLE_SECTIONS, FlightJob, mean_forces
from ..jobstore import JobsFailed
from ..store import figure, save_figure
from .base import Stage, StageContext

# What the trim and derivatives stages read besides their own section: the vehicle, the flight point they start
# from, and what their runs read; a flexible wing's runs are coupled and read FLEXIBLE_SECTIONS too
# (Stage.flexible_reads).
AERO_SECTIONS = ("flight", "vehicle", "wing", "tail", "kinematics", "aero", "drag", "structure.model")
GEOMETRY_FILES = {"geometry": ("lattice.npz",)}
FLEXIBLE_FILES = {"geometry": ("lattice.npz", "skeleton.npz")}


def flight_job(ctx: StageContext, velocity: float, alpha: float, pitch_rate: float = 0.0,
               tail_incidence_deg: float | None = None, periodic_tolerance: float | None = None,
               attitude: float | None = None) -> FlightJob:
    """The job of one run at a flight point, with the geometry stage's lattice (and skeleton) — the files the
    stage's hash covers; ``tail_incidence_deg`` replaces the [tail] incidence (a trim unknown),
    ``periodic_tolerance`` the [aero] one (with twice the cycles allowed: the derivatives' tighter runs), and
    ``attitude`` [rad] the body's pitch attitude (gravity on a flexible wing; default alpha: level flight)."""
    geometry = ctx.inputs["geometry"]
    lattice = np.load(geometry.path("lattice.npz"))["vertices"]
    skeleton = load_skeleton(geometry.path("skeleton.npz")) if ctx.case.structure.model == "beam" else None
    case = with_tail_incidence(ctx.case, tail_incidence_deg)
    if periodic_tolerance is not None and periodic_tolerance != case.aero.periodic_tolerance:
        aero = case.aero.model_copy(update={"periodic_tolerance": float(periodic_tolerance),
                                            "max_cycles": min(200, 2 * case.aero.max_cycles)})
        case = case.model_copy(update={"aero": aero})
    return FlightJob(case, velocity, alpha, pitch_rate, lattice, skeleton, attitude=attitude)


def with_tail_incidence(case, incidence_deg: float | None):
    """The case with its [tail] at ``incidence_deg`` (None: the case itself). In degrees, as the case and the trim
    summary hold it, so that the derivatives' runs fly the trimmed tail bit for bit."""
    if incidence_deg is None:
        return case
    if case.tail is None:
        raise ValueError("a tail incidence needs a [tail]")
    tail = case.tail.model_copy(update={"incidence_deg": float(incidence_deg)})
    return case.model_copy(update={"tail": tail})


def settings_from_case(case) -> TrimSettings:
    t = case.trim
    return TrimSettings(
        unknowns=tuple(t.unknowns),
        mass=None if t.mass == "from-lift" else case.vehicle.mass,
        gravity=case.flight.gravity,
        tail=t.tail,
        velocity_bounds=tuple(t.velocity_bounds),
        alpha_bounds=tuple(math.radians(v) for v in t.angle_of_attack_bounds_deg),
        tail_incidence_bounds=tuple(math.radians(v) for v in t.tail_incidence_bounds_deg),
        tail_incidence=case.tail.incidence if case.tail is not None else 0.0,
        fd_incidence_step=math.radians(t.fd_incidence_step_deg),
        force_tolerance=t.force_tolerance,
        moment_tolerance=t.moment_tolerance,
        max_evaluations=t.max_evaluations,
        scan_points=t.scan_points,
        fd_velocity_step=t.fd_velocity_step,
        fd_alpha_step=math.radians(t.fd_alpha_step_deg),
    )


RESIDUAL_AXES = ("wind axes (x along the flight path, z down): X = X_w (thrust less drag), Z = Z_w + m g; M = M + the "
                 "tail moment, about the CG [N, N m]; 'forces' are body axes (stability.trim.TrimResult)")
"""What the summary's ``residual`` is (found in a user's trial: its X beside the body-axis ``forces`` X read as the
same force)."""


def run(ctx: StageContext) -> dict:
    case = ctx.case
    planform = planform_properties(np.load(ctx.inputs["geometry"].path("lattice.npz"))["vertices"])
    reference = {"chord": float(planform["mean_aerodynamic_chord"]), "area": float(planform["wing_area"]),
                 "density": float(case.flight.air_density)}
    common = {"reference": reference, "cg": list(case.vehicle.cg), "gravity": float(case.flight.gravity),
              "pitch_inertia_from": case.vehicle.pitch_inertia_source, "residual_axes": RESIDUAL_AXES,
              "tail_incidence_deg": case.tail.incidence_deg if case.tail is not None else None}
    if case.trim.given:
        return {
            "pitch_inertia": case.vehicle.pitch_inertia_at(case.vehicle.mass),
            "velocity": float(case.flight.velocity),
            "angle_of_attack_deg": float(case.flight.angle_of_attack_deg),
            "mass": float(case.vehicle.mass),
            "tail_moment": 0.0,
            "residual": {"X": None, "Z": None, "M": None},
            "given": True,
            "converged": True,
            "evaluations": [],
            **common,
        }
    settings = settings_from_case(case)
    bar = ctx.progress(total=settings.max_evaluations, desc="trim runs")

    def job(point):
        U, a, *incidence = point
        return flight_job(ctx, U, a, tail_incidence_deg=math.degrees(incidence[0]) if incidence else None)

    def one(*point):  # a search step: kept in the job store like the scan's runs (a rerun resumes the search)
        return ctx.map_jobs(mean_forces, [job(point)], progress=bar.update, single=True)[0]

    def batch(points):  # a run the case stopped is the trim's to judge (a scan leaves it out: stability.trim)
        try:
            return ctx.map_jobs(mean_forces, [job(p) for p in points], progress=bar.update)
        except JobsFailed as error:
            if error.results is None or set(error.errors) - error.stopped:  # an internal error, a lost worker
                raise
            return [FailedRun(error.errors[k]) if r is None else r for k, r in enumerate(error.results)]

    try:
        result = trim(one, case.flight.velocity, case.flight.angle_of_attack, settings, batch=batch)
    except TrimError as error:
        _plot_scan(ctx, error.evaluations, settings, None)
        raise StageError(f"stage 'trim': {error}") from None
    except ValueError as error:
        raise UserError(f"{case.source or 'case'}: trim: {error}") from None
    finally:
        bar.close()
    if not result.converged:
        ctx.warn(f"trim not converged: residual {result.residual} ({result.message})")
    moment_trimmed = not (abs(result.residual["M"]) > settings.moment_tolerance and "M" not in result.solved)
    unbalanced = unbalanced_forces(result, settings)
    message = result.message
    if unbalanced:  # a given mass with one flight unknown solves one force equation (a user's trial: "converged")
        message += "; " + "; ".join(f"{FORCE_BALANCE[k]} is not ({k}: {v:.3g} N)" for k, v in unbalanced.items())
        for k, v in unbalanced.items():
            ctx.warn(f"{FORCE_BALANCE[k]} not trimmed: residual {k} = {v:.3g} N (with a given mass one flight unknown "
                     "solves one force equation: give both 'velocity' and 'angle_of_attack' as [trim] unknowns, or "
                     "mass = 'from-lift')")
    if not moment_trimmed:  # "trimmed" read as the whole equilibrium, and the stages after it went on (a user's trial)
        message += (f"{'' if unbalanced else ' in X and Z'}; the pitching moment is not "
                    f"(M = {result.residual['M']:.3g} N m)")
        ctx.warn(f"mean pitching moment not trimmed: M = {result.residual['M']:.3g} N m ([trim] tail = false"
                 + (", and the tail incidence is not a trim unknown)" if case.tail is not None else ")"))
    for point in result.failed_scan:
        ctx.warn(f"the scan's run at U = {point['velocity']:.4g} m/s, alpha = {point['angle_of_attack_deg']:.4g} deg "
                 f"failed and was left out, the equilibrium bracketed by the others: {point['message']}")
    if result.tail_incidence is not None:
        ctx.log(f"tail incidence {math.degrees(result.tail_incidence):.4f} deg")
    pitch_inertia = case.vehicle.pitch_inertia_at(result.mass)
    held = held_inertia_note(case.vehicle, result.mass) if case.trim.mass == "from-lift" else None
    if held:
        ctx.warn(held)
    ctx.log(f"U = {result.velocity:.4f} m/s, alpha = {math.degrees(result.angle_of_attack):.3f} deg, "
            f"mass = {result.mass * 1e3:.2f} g, tail moment = {result.tail_moment:.3e} N m "
            f"({len(result.evaluations)} runs); pitch inertia {pitch_inertia:.4g} kg m^2 "
            f"({_inertia_origin(case.vehicle)})")
    _plot_scan(ctx, result.evaluations, settings, result)
    lift = -float(body_to_stability(result.forces["X"], result.forces["Z"], result.angle_of_attack)[1])
    return {
        "velocity": result.velocity,
        "angle_of_attack_deg": math.degrees(result.angle_of_attack),
        "mass": result.mass,
        "tail_moment": result.tail_moment,
        "residual": result.residual,
        "converged": result.converged,
        "given": False,
        "unknowns": list(settings.unknowns),
        "solved": result.solved,
        "message": message,
        "moment_trimmed": moment_trimmed,
        "force_trimmed": not unbalanced,
        "unbalanced_forces": unbalanced,
        "forces": result.forces,
        "lift": lift,
        "evaluations": result.evaluations,
        "runs": len(result.evaluations),
        "failed_scan": result.failed_scan,
        "pitch_inertia": pitch_inertia,
        **common,
        **({"tail_incidence_deg": math.degrees(result.tail_incidence)} if result.tail_incidence is not None else {}),
    }


FORCE_BALANCE = {"X": "thrust = drag", "Z": "lift = weight"}
"""The force equations of the trim, by the residual that measures each (wind axes: stability.trim)."""


def unbalanced_forces(result, settings: TrimSettings) -> dict:
    """{residual name: value [N]} of the force equations the trim did not solve and that its state leaves out of
    balance by more than the force tolerance: with a given mass and one flight unknown, Z (velocity) or X (angle of
    attack); with the weight from the lift Z is balanced by construction."""
    return {k: float(result.residual[k]) for k in ("X", "Z") if k not in result.solved
            and not (k == "Z" and settings.mass is None) and abs(result.residual[k]) > settings.force_tolerance}


def unbalanced_trim(summary: dict) -> list[str]:
    """What the trim stage's state leaves out of equilibrium (its summary's unbalanced_forces and moment_trimmed), in
    words for the stages that linearise about it; [] for an equilibrium, or a trim given in the case (none computed)."""
    out = [f"{FORCE_BALANCE[k]} is not ({k} = {v:.3g} N)" for k, v in (summary.get("unbalanced_forces") or {}).items()]
    if summary.get("moment_trimmed") is False:
        out.append(f"the pitching moment is not trimmed (M = {summary['residual']['M']:.3g} N m)")
    return out


HELD_INERTIA_MASS_RATIO = 2.0
"""A trimmed mass from the lift this many times the case's (or its inverse) is warned of where the pitch inertia is
held: the inertia then belongs to another vehicle (a user's trial: 131.9 g trimmed against 20 g, the inertia of
the 20 g vehicle kept, a radius of gyration of 12 mm instead of 32 mm)."""


def held_inertia_note(vehicle, mass: float) -> str | None:
    """The warning for a trimmed ``mass`` [kg] far from [vehicle] mass with a held pitch inertia, or None."""
    ratio = mass / vehicle.mass
    near = 1.0 / HELD_INERTIA_MASS_RATIO <= ratio <= HELD_INERTIA_MASS_RATIO
    if vehicle.pitch_inertia_source != "pitch_inertia" or near:
        return None
    trimmed, given = (math.sqrt(vehicle.pitch_inertia / m) * 1e3 for m in (mass, vehicle.mass))  # radii [mm]
    return (f"the trimmed mass ({mass * 1e3:.4g} g, from the lift) is {ratio:.3g} times [vehicle] mass "
            f"({vehicle.mass * 1e3:.4g} g), and the pitch inertia is held at {vehicle.pitch_inertia:.4g} kg m^2: a "
            f"radius of gyration of {trimmed:.3g} mm against {given:.3g} mm at the case's mass; "
            "[vehicle] pitch_radius_of_gyration scales the inertia with the trimmed mass")


def _inertia_origin(vehicle) -> str:
    """Where the pitch inertia comes from (Vehicle.pitch_inertia_source), in words for the log."""
    if vehicle.pitch_inertia_source == "pitch_inertia":
        return "[vehicle] pitch_inertia, held"
    return f"m k^2, k = [vehicle] pitch_radius_of_gyration = {vehicle.pitch_radius_of_gyration:g} m"


def _plot_scan(ctx: StageContext, evaluations: list[dict], settings: TrimSettings, result) -> None:
    if not evaluations:
        return
    key = "angle_of_attack_deg" if "angle_of_attack" in settings.unknowns else "velocity"
    ev = sorted(evaluations, key=lambda e: (e[key], e["velocity"]))
    x = np.array([e[key] for e in ev])
    fig = figure(figsize=(6, 4))  # drawn in this process, maybe beside other cases' trims (fsi batch)
    ax = fig.subplots()
    ax.plot(x, [e["X_wind"] for e in ev], "o-", label="thrust - drag, X_w [N]")
    ax.plot(x, [-e["Z_wind"] for e in ev], "s--", label="lift, -Z_w [N]")
    ax.axhline(0.0, color="0.5", lw=0.8)
    if result is not None:
        xr = result.velocity if key == "velocity" else math.degrees(result.angle_of_attack)
        ax.axvline(xr, color="C3", lw=0.8, label="trim")
    ax.set_xlabel("U [m/s]" if key == "velocity" else "alpha [deg]")
    ax.set_ylabel("cycle-mean force [N]")
    ax.set_title(f"{ctx.case.case.name}: trim search")
    ax.legend()
    save_figure(fig, ctx.dir / "scan.png")


STAGE = Stage(
    name="trim",
    reads=AERO_SECTIONS + ("trim",),
    needs=("geometry",),
    uses=GEOMETRY_FILES,
    flexible_reads=FLEXIBLE_SECTIONS,
    flexible_uses=FLEXIBLE_FILES,
    parallel=True,
    writes_outputs=False,  # its runs write no ParaView series
    # 2: [vehicle] cg measured from the wing-root leading edge (DESIGN.md §4), not the frame origin; 3: the tail
    # incidence balances M at every flight point (stability/trim.py _TailBalance); 4: as aero 4; 5: as fsi 4
    # 6: the flexible wing's skin moved with the lattice (structure.skin_mass), the sections' rotary inertia in the
    # flapping frame
    # 7: the strong scheme's steps take the air's apparent mass (coupling.added_mass)
    # 8: as aero 5
    version="18",  # 9: as aero 6 and fsi 9; 10: as fsi 10; 11: as aero 7 and fsi 11; 12: as aero 8, fsi 13; 13:
    # moment_trimmed; 14: as aero 9 and fsi 14; 15: a scan's failed runs left out (failed_scan); 16: force_trimmed and
    # unbalanced_forces (a force equation left unsolved); 17: a trimmed mass far from the case's with its inertia held
    # warned of; 18: as aero 10 and fsi 17
    func=run,
    applies=lambda case: case.trim is not None,
    requirement="a [trim] section",
)
