"""Notes on case values that are valid but implausible, each naming its key: the slips of units a case file's ranges
cannot refuse (a modulus in GPa, a density in g/cm^3, a CG metres from a wing of centimetres, an amplitude in radians,
a vortex core of chords, a coarse time step) and inputs that the
case's other keys make the stages ignore, and a results folder that the case file places outside the working folder
(an absolute path, ``~`` or ``..``: a shared case file choosing where fsi writes). ``fsi check`` prints them,
``fsi run`` warns of them before its stages; none
stops a run (found in users' trials: E = 120 for 120 GPa gave a first mode of 0.0009 Hz and a coupling that
"diverged", and a CG 5 m behind a 0.12 m chord passed silently)."""

from __future__ import annotations

import math

MODULUS_RANGE = (1e8, 2e12)
"""Young's and shear moduli of rod materials [Pa]: from soft polymers (about 1e8-1e9) to carbon fibre (1-6e11) and
diamond (1.2e12); outside it a value is more likely in another unit (GPa, MPa) than a real material's."""
DENSITY_RANGE = (100.0, 25000.0)
"""Densities of rod materials [kg/m^3]: from foams and balsa (100-200) to tungsten (19,300) and osmium (22,600)."""
SECTION_CHORDS = 0.25
"""A rod section's diameter or thickness beyond this share of the root chord is noted: a flapping wing's spars are a
few per cent of its chord deep (the cases' 2-4 mm on chords of 0.1-0.3 m)."""
CG_SPANS = 1.0
"""A vehicle CG farther than this many wing spans from the wing-root leading edge is noted."""
CORE_CHORDS = 0.5
"""A wake vortex core larger than this share of the root chord is noted (the cases use a few mm on chords of about
0.1 m: a core of chords smears the wake's vorticity over the wing; a user's trial gave 0.2 m on a 0.08 m chord and
saw the thrust move by 15 % without a word)."""
CORE_CHORDS_ATTACHED = 0.15
"""In attached flow the share of the root chord above which the core is noted: a fifth of the chord gives +8 % lift
amplitude (README), and a trial's default 1 mm core on a 5 mm chord (a fifth) moved the thrust by 6 % against 0.1 mm;
with leading_edge = 'lesp' the model asks for a core of about a step's travel, so CORE_CHORDS holds there."""
LESP_CORE_TRAVEL = 0.5
"""With leading_edge = 'lesp' a core below this share of a step's travel at the flight speed is noted."""
TIP_MACH = 0.3
"""A wing tip faster than this Mach number is noted: the UVLM is incompressible (Prandtl-Glauert's 1 / sqrt(1 - M^2)
is 1.05 at 0.3, 1.25 at 0.6); 1000 Hz typed for 100 Hz put a trial's tip at Mach 1.45, its run giving 777 N of mean
lift on a 0.15 m wing without a word."""
SPEED_OF_SOUND = 343.0
"""m/s: air at 20 degrees C."""
SHORT_WAKE_CYCLES = 1.0
"""A flapping wake kept shorter than this many cycles is noted: the last cycle's wake still acts on the wing (0.1
cycle cut a trial's lift by 17 %)."""
SMALL_FLAP_DEG = 1.0
"""A flap amplitude between 0 and this [deg] is noted: a value in radians typed into a key in degrees (any amplitude
under 57 degrees given in radians is below it)."""
FEW_STEPS = 20
"""Fewer steps per cycle than this are noted: on the bird wing 20 steps moved the lift by 36 % from 40 (and the
run was not periodic in 10 cycles; a user's trial), 40 to 80 by 0.4 %."""

DOWNWARD_CAMBER = 0.005
"""A mesh surface whose lattice's mean camber (cfd.geometry.mean_camber) bulges toward +z, down in the wing frame, by
more than this share of its chord is noted: a cambered wing drawn with z up (as CAD tools and most airfoil files draw
it) lies upside down in the wing frame (z down), and its camber then lifts downward; no bird's or ornithopter's wing
is cambered so (0.005: a circular arc of about 0.75 % of the chord)."""

LOOSE_COUPLING_TOLERANCE = 0.01
"""coupling.tolerance beyond which it is noted (a relative interface residual)."""

ATTACHED_INCIDENCE_DEG = 20.0
"""Flight incidences beyond which attached flow is noted: a thin wing's leading edge separates near 10-15 degrees at
these Reynolds numbers, and the attached UVLM's lift grows on with the full suction."""

WING_LOADING_RANGE = (0.5, 2000.0)
"""Weights per wing area [N/m^2] beyond which [vehicle] mass is noted, where the stages use it: from butterflies
(about 1) to the heaviest flying birds (about 200, the mute swan's; a dove's is about 30) with a factor of 2 and 10 of
margin; 30 g typed as 30 (kilograms) on a bird-sized wing gives some 10,000 (a user's trial: it passed, and the trim
failed later)."""
PLANFORM_AREA = {"rectangle": 1.0, "ellipse": math.pi / 4.0, "quarter-ellipse": math.pi / 4.0}
"""One wing's area over semi_span x root_chord for the built-in planforms (cfd.geometry)."""


def case_notes(case, out=None) -> list[str]:
    """The notes on ``case`` (module docstring), in the order of the case's sections; [] when nothing is odd. ``out``:
    the results folder a run writes to, where the command line chose it: [run] output_directory is then not used,
    and not noted (a user's trial was told of it beside --out)."""
    where = case.source or "case"
    import os.path

    chosen = out is not None and os.path.abspath(os.path.expanduser(str(out))) != os.path.abspath(
        os.path.expanduser(case.run.output_directory))
    notes = (_mesh_notes(case) + _aero_notes(case) + _rod_notes(case) + _vehicle_notes(case) + _ignored(case)
             + ([] if chosen else _output_notes(case)))
    return [f"{where}: {note}" for note in notes]


def batch_notes(cases: dict, out=None) -> list[str]:
    """The notes on every case of a sweep (``cases``: name -> case; :func:`case_notes`): those all of them share once,
    the others naming the case (a trial's sweep of a modulus given in GPa and of an amplitude of 0.5 degrees ran
    without the notes the same values get in a case file)."""
    notes = {name: case_notes(case, out) for name, case in cases.items()}
    common = set.intersection(*(set(n) for n in notes.values())) if notes else set()
    shared = [note for note in next(iter(notes.values()), []) if note in common]
    return shared + [f"(case {name}) {note}" for name, own in notes.items() for note in own if note not in common]


def _output_notes(case) -> list[str]:
    """[run] output_directory outside the working folder (module docstring; a hostile-file trial wrote results to
    an absolute path, through '../..' and into the home folder without a word)."""
    import os.path

    text = case.run.output_directory
    normal = os.path.normpath(text)  # results/a/../b stays inside
    if not (os.path.isabs(text) or text.startswith("~") or normal == ".." or normal.startswith(".." + os.sep)):
        return []
    return [f"run.output_directory = {text!r} lies outside the working folder: this case file chooses where its "
            "results are written (unless --out is given)"]


def _mesh_notes(case) -> list[str]:
    """A [wing] mesh surface cambered downward in the wing frame (DOWNWARD_CAMBER; a surface drawn with z up)."""
    if case.wing.planform != "mesh":
        return []
    from cfd.geometry import mean_camber

    from .builders import wing_lattice
    from .errors import UserError

    try:
        camber = mean_camber(wing_lattice(case))
    except UserError:  # a surface the lattice cannot be projected on is the case check's to refuse
        return []
    if camber <= DOWNWARD_CAMBER:
        return []
    return [f"wing.mesh_file = {case.wing.mesh_file!r}: the surface is cambered toward +z, down in the wing frame "
            f"(x forward, y to the tip, z down), by a mean {100.0 * camber:.2g} % of the chord: a wing drawn with z "
            "up lies upside down here and its camber lifts downward; if so, give the surface with its z negated"]


def _aero_notes(case) -> list[str]:
    """[aero] and [kinematics] of a case whose stages fly the UVLM (not one with given derivatives alone, or the
    multibody case's quasi-steady loads)."""
    from .builders import wing_kinematics
    from .pipeline import default_stages, resolve_order  # (the pipeline imports this module)

    notes = []
    stages = resolve_order(default_stages(case))
    flies = ("aero" in stages or "fsi" in stages or ("trim" in stages and not case.trim.given)
             or ("derivatives" in stages and not case.derivatives.all_given()))
    if not flies:
        return notes
    aero, kinematics, chord = case.aero, case.kinematics, case.wing.root_chord
    share = CORE_CHORDS if aero.leading_edge == "lesp" else CORE_CHORDS_ATTACHED
    if aero.vortex_core_radius > share * chord:
        notes.append(f"aero.vortex_core_radius = {aero.vortex_core_radius:g} m is more than {share:g} of the "
                     f"root chord ({chord:g} m): the cores smear the wake over the wing (the cases take a few mm; "
                     "a fifth of the chord gives +8 % lift amplitude; with leading_edge = 'lesp' about a step's "
                     "travel)")
    travel = case.flight.velocity / (kinematics.frequency_hz * aero.steps_per_cycle)  # a step's flight [m]
    if aero.leading_edge == "lesp" and aero.vortex_core_radius < LESP_CORE_TRAVEL * travel:
        notes.append(f"aero.vortex_core_radius = {aero.vortex_core_radius:g} m with leading_edge = 'lesp': the shed "
                     f"sheet asks for a core of about a step's travel, {travel:.2g} m here (README; a trial's 2 mm "
                     "core on the bird wing at 4 m/s diverged at step 27, docs/fidelity.md)")
    rate = wing_kinematics(case).flap.rate_bound()  # [rad/s]: the amplitude's, or the Fourier terms'
    tip = math.hypot(case.flight.velocity, rate * case.wing.semi_span)  # a bound, exact for one harmonic
    if tip > TIP_MACH * SPEED_OF_SOUND:
        notes.append(f"the wing tip reaches {tip:.4g} m/s, Mach {tip / SPEED_OF_SOUND:.2g} (kinematics.frequency_hz = "
                     f"{kinematics.frequency_hz:g} and the flapping's amplitude, wing.semi_span, flight.velocity): the "
                     f"UVLM is incompressible, and beyond Mach {TIP_MACH:g} its loads are not the air's")
    if aero.wake_length_cycles is not None and aero.wake_length_cycles < SHORT_WAKE_CYCLES and rate > 0.0:
        notes.append(f"aero.wake_length_cycles = {aero.wake_length_cycles:g}: the wake shed in the last cycle still "
                     "acts on the wing (0.1 cycle cut a trial's lift by 17 %); keep a cycle or more")
    if 0.0 < kinematics.flap_amplitude_deg < SMALL_FLAP_DEG and not kinematics.flap_fourier_sin_deg \
            and not kinematics.flap_fourier_cos_deg:
        notes.append(f"kinematics.flap_amplitude_deg = {kinematics.flap_amplitude_deg:g} deg: given in radians? (the "
                     "key is in degrees)")
    if aero.steps_per_cycle < FEW_STEPS:
        notes.append(f"aero.steps_per_cycle = {aero.steps_per_cycle} is coarse: on the bird wing 20 steps moved the "
                     "lift by 36 % from 40, and 40 to 80 by 0.4 %")
    alpha = case.flight.angle_of_attack_deg
    if aero.leading_edge == "attached" and abs(alpha) > ATTACHED_INCIDENCE_DEG and case.flight.velocity > 0.0:
        # (in hover angle_of_attack_deg is the body's attitude, no incidence)
        notes.append(f"flight.angle_of_attack_deg = {alpha:g} with aero.leading_edge = 'attached': the flow stays "
                     "attached at any incidence, with the full leading-edge suction (a user's trial: C_L 2.3 at 30 "
                     "deg, 4.8 at 90 deg on a flat rectangle, where a separated plate has about none); "
                     "leading_edge = 'lesp' or a suction efficiency models the separation")
    return notes


def _rod_notes(case) -> list[str]:
    """The rods' materials and sections; with a rigid wing their sections and densities only (they give the geometry
    stage's wing mass: a newcomer's 2 m diameter on the rigid bird wing was noted there alone, as a 2513 kg wing)."""
    notes = []
    beam = case.structure.model == "beam"
    for k, rod in enumerate(case.structure.rods):
        material = rod.material
        if material is None:
            continue
        for name, unit in (("E", "Pa"), ("G", "Pa")) if beam else ():
            value = getattr(material, name)
            if not MODULUS_RANGE[0] <= value <= MODULUS_RANGE[1]:
                notes.append(f"structure.rods[{k}].material.{name} = {value:g} {unit} is outside the moduli of "
                             f"real rod materials ({MODULUS_RANGE[0]:g} to {MODULUS_RANGE[1]:g} Pa; carbon fibre "
                             "about 1e11): given in GPa or MPa? (SI units: Pa)")
        plausible = all(MODULUS_RANGE[0] <= getattr(material, name) <= MODULUS_RANGE[1] for name in ("E", "G"))
        # nu = E / (2 G) - 1 < 0: E and G swapped (a user's trial)
        if beam and plausible and material.G > 0.5 * material.E:
            notes.append(f"structure.rods[{k}].material.G = {material.G:g} Pa exceeds E / 2 = {0.5 * material.E:g} Pa: "
                         f"an isotropic material's Poisson ratio of {material.E / (2.0 * material.G) - 1.0:.3g}, which "
                         "no rod material has (carbon fibre: G about 5e9 against E 1.2e11); E and G swapped?"
                         + ("" if material.poisson is not None else " (the shear coefficient takes that ratio: "
                                                                    "material.poisson sets it)"))
        section = rod.section
        for name in ("diameter", "height"):  # a section thicker than the wing is deep: mm typed as m (a user's trial:
            value = getattr(section, name, None)  # a 2 m spar passed the check, and the geometry gave a 2011 kg wing)
            if value is not None and value > SECTION_CHORDS * case.wing.root_chord:
                notes.append(f"structure.rods[{k}].section.{name} = {value:g} m is more than "
                             f"{SECTION_CHORDS:g} of the wing's root chord ({case.wing.root_chord:g} m): given in mm? "
                             "(SI units: m)")
        if not DENSITY_RANGE[0] <= material.density <= DENSITY_RANGE[1]:
            notes.append(f"structure.rods[{k}].material.density = {material.density:g} kg/m^3 is outside the densities "
                         f"of rod materials ({DENSITY_RANGE[0]:g} to {DENSITY_RANGE[1]:g}; carbon fibre about 1600): "
                         "given in g/cm^3? (SI units: kg/m^3)")
    points = [point for rod in case.structure.rods for point in rod.points]
    for k, lumped in enumerate(case.structure.lumped_masses):
        if not points:
            break
        distance = min(math.dist(lumped.position, point) for point in points)
        if distance > case.wing.semi_span:  # a trial's 100 kg 1.7 km away failed the eigen-solution, "connected?"
            notes.append(f"structure.lumped_masses[{k}].position lies {distance:.3g} m from the nearest rod point, "
                         f"beyond the wing's semi-span ({case.wing.semi_span:g} m): mounted rigidly on the nearest "
                         "node, it gives it the inertia of a mass that far away (wing frame, metres)")
    return notes


def _vehicle_notes(case) -> list[str]:
    notes = []
    span = 2.0 * case.wing.semi_span
    distance = math.hypot(*case.vehicle.cg)  # from the wing-root leading edge (Vehicle.cg)
    if distance > CG_SPANS * span:
        notes.append(f"vehicle.cg = {list(case.vehicle.cg)} m lies {distance:.3g} m from the wing root's leading edge, "
                     f"more than the wing span ({span:g} m): body axes from the wing-root leading edge, in m")
    area = PLANFORM_AREA.get(case.wing.planform, 0.0) * 2.0 * case.wing.semi_span * case.wing.root_chord
    nondim = case.derivatives if case.derivatives is not None and case.derivatives.given_form == "nondimensional" \
        else None
    # not a weight from the lift, nor one the non-dimensional derivatives' m+ replaces (a user's trial was told of it)
    mass_used = (case.trim is None or case.trim.given or case.trim.mass == "given") and not (nondim and
                                                                                         nondim.mass_nondim)
    if area > 0.0 and mass_used and case.flight.gravity > 0.0:  # g = 0 (a vacuum or free-fall study) weighs nothing
        loading = case.vehicle.mass * case.flight.gravity / area
        low, high = WING_LOADING_RANGE
        if not low <= loading <= high:
            notes.append(f"vehicle.mass = {case.vehicle.mass:g} kg on {area:.3g} m^2 of wing is a wing loading of "
                         f"{loading:.3g} N/m^2, outside the {low:g}-{high:g} of flying animals and ornithopters: "
                         "the mass is in kg")
    inertia_used = mass_used and case.vehicle.pitch_inertia is not None and not (nondim and
                                                                                 nondim.pitch_inertia_nondim)
    if inertia_used and math.sqrt(case.vehicle.pitch_inertia / case.vehicle.mass) > span:
        notes.append(f"vehicle.pitch_inertia = {case.vehicle.pitch_inertia:g} kg m^2 is a radius of gyration of "
                     f"{math.sqrt(case.vehicle.pitch_inertia / case.vehicle.mass):.3g} m for {case.vehicle.mass:g} kg, "
                     f"more than the wing span ({span:g} m): kg m^2")
    tail = case.tail
    if tail is not None:  # the tail's root chord over the wing's root chord, near its plane (a user's trial)
        x, _, z = tail.position
        if -case.wing.root_chord < x and x - tail.chord < 0.0 and abs(z) < 0.25 * case.wing.root_chord:
            notes.append(f"tail.position = {list(tail.position)} m puts the tail's root chord over the wing's (x "
                         f"from 0 to -{case.wing.root_chord:g} m behind the wing-root leading edge, within a quarter "
                         "chord of its plane): the two lattices overlap; a tail sits behind the wing, x negative")
    d = case.dynamics
    if d is not None:
        reach = math.hypot(case.wing.semi_span, case.wing.root_chord)
        if math.dist(d.wing_cg, (0.0, 0.0, 0.0)) > reach:
            notes.append(f"dynamics.wing_cg = {list(d.wing_cg)} m lies farther from the hinge than any point of the "
                         f"wing ({reach:.3g} m: wing.semi_span and wing.root_chord)")
        mass = dynamics_mass_note(case, d.body_mass + 2.0 * d.wing_mass)
        notes += [mass] if mass else []
    return notes


def dynamics_mass_note(case, total: float) -> str | None:
    """The note (and the dynamics stage's warning) when [vehicle] mass and the multi-body model's ``total`` mass [kg]
    differ by more than 1 %."""
    if abs(case.vehicle.mass - total) <= 0.01 * case.vehicle.mass:
        return None
    return (f"vehicle.mass = {case.vehicle.mass:g} kg but dynamics.body_mass + 2 wing_mass = {total:g} kg; the "
            "dynamics stage uses the latter")


def _ignored(case) -> list[str]:
    """Inputs the stages will not use, as the case's other keys decide."""
    notes = []
    d, s = case.derivatives, case.stability
    if d is not None and s is not None and not s.include_pitch_rate_derivatives:
        keys = [f"derivatives.{name}" for name in ("Xq", "Zq", "Mq") if getattr(d, name) is not None]
        keys += ["derivatives.pitch_rate_steps"] if d.pitch_rate_steps else []
        if keys:
            notes.append(f"{', '.join(keys)}: Xq, Zq, Mq are left out of the eigen-analysis "
                         "(stability.include_pitch_rate_derivatives is false)")
    dyn = case.dynamics
    if dyn is not None and dyn.loads != "quasi-steady":
        set_keys = [name for name in ("lift_slope", "cd0", "cd90") if name in dyn.model_fields_set]
        if set_keys:
            notes.append(", ".join(f"dynamics.{name}" for name in set_keys)
                         + f" not used: dynamics.loads = {dyn.loads!r} (they are the quasi-steady loads')")
    # sections whose stage needs others the case lacks (a newcomer's [stability] alone ran geometry and aero, without
    # a word; `fsi stability` said why)
    missing = [name for name in ("trim", "derivatives") if getattr(case, name) is None]
    if case.stability is not None and missing:
        notes.append(f"[stability] given, but the stability and sweep stages also need "
                     f"{' and '.join(f'[{name}]' for name in missing)}: they do not run (an empty [trim] and "
                     "[derivatives] take their defaults)")
    if case.derivatives is not None and case.trim is None:
        notes.append("[derivatives] given, but the derivatives stage flies about the trim state: without [trim] it "
                     "does not run")
    t = case.trim
    if t is not None and not t.given and t.mass == "from-lift" and "mass" not in t.model_fields_set:
        notes.append(f"vehicle.mass = {case.vehicle.mass:g} kg is not the trim's: with one flight unknown the trim "
                     "takes the weight from the lift ([trim] mass = 'from-lift', the default; mass = 'given' flies "
                     "this mass, with velocity and angle_of_attack as the unknowns)")
    c = case.coupling
    if case.structure.model == "beam" and c.scheme != "loose" and c.tolerance > LOOSE_COUPLING_TOLERANCE:
        notes.append(f"coupling.tolerance = {c.tolerance:g} leaves each step's (or cycle's) interface that far from "
                     "the coupled solution: a user's trial diverged at 0.5 and 0.1 and lost 7 % of the lift at 0.03 "
                     "on the bird wing (the bundled cases take 1e-3)")
    if case.structure.model == "beam" and c.scheme == "loose":
        unused = [k for k in ("acceleration", "relaxation", "added_mass", "tolerance", "max_iterations")
                  if k in c.model_fields_set]
        if unused:  # one solve a step: nothing iterates (a user's trial set them to no effect)
            notes.append(", ".join(f"coupling.{k}" for k in unused) + " not used: coupling.scheme = 'loose' solves "
                         "each step once")
    if case.structure.model == "beam" and c.acceleration == "none" and "relaxation" in c.model_fields_set \
            and c.scheme == "strong":  # a user's trial lowered it, as a divergence message had said, to no effect
        notes.append(f"coupling.relaxation = {c.relaxation:g} not used: coupling.acceleration = 'none' is the plain "
                     "fixed point ('constant' relaxes by it)")
    return notes
