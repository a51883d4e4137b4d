"""Valid but implausible case values are noted, naming the key (fsi.plausibility): the unit slips two users' trials
made (a modulus in GPa, a density in g/cm^3, a CG metres from the wing) and inputs the case's other keys make the
stages ignore; `fsi check` prints the notes and still passes; no bundled case has any."""

from __future__ import annotations

import tomllib

import pytest
import tomli_w

from casedata import CASES
from fsi.case import load_case, parse_case
from fsi.cli import main
from fsi.plausibility import case_notes


def _case(name: str, edit) -> object:
    data = tomllib.loads((CASES / name).read_text())
    edit(data)
    return parse_case(data, CASES / name)


@pytest.mark.parametrize("name", sorted(p.name for p in CASES.glob("*.toml")))
def test_the_bundled_cases_have_no_notes(name):
    assert case_notes(load_case(CASES / name)) == []


@pytest.mark.parametrize("key, value, expected", [
    ("E", 120.0, "structure.rods[1].material.E = 120 Pa"),  # 120 GPa given as 120
    ("G", 5.0e3, "structure.rods[1].material.G = 5000 Pa"),  # 5 GPa in MPa
    ("density", 1.6, "structure.rods[1].material.density = 1.6 kg/m^3"),  # 1.6 g/cm^3
    ("G", 2.0e11, "structure.rods[1].material.G = 2e+11 Pa exceeds E / 2"),  # a trial's: Poisson's ratio -0.7
])
def test_a_rod_material_in_the_wrong_unit_is_noted(key, value, expected):
    def edit(data):
        data["structure"]["rods"][1]["material"][key] = value

    notes = case_notes(_case("flexible-bird-wing.toml", edit))
    assert len(notes) == 1 and expected in notes[0] and "flexible-bird-wing.toml" in notes[0]


def test_a_rod_section_in_the_wrong_unit_is_noted():
    """A diameter of 2 (mm typed as m) on the flexible bird wing's spar: noted (a user's trial: it passed the check
    and the geometry gave a wing of 2011 kg)."""
    notes = case_notes(_case("flexible-bird-wing.toml",
                             lambda data: data["structure"]["rods"][0]["section"].update(diameter=2.0)))
    assert len(notes) == 1 and "structure.rods[0].section.diameter = 2 m is more than 0.25" in notes[0]


def test_a_rigid_wings_rod_section_in_the_wrong_unit_is_noted_and_its_moduli_are_not():
    """The rigid bird wing's rods give the geometry stage's wing mass: a 2 m spar (a newcomer's mm typed as m) is
    noted by fsi check too (it was caught only by the geometry stage's 2513 kg wing), and a modulus that a rigid wing
    never uses is not."""
    def edit(data):
        data["structure"]["rods"][0]["section"].update(diameter=2.0)
        data["structure"]["rods"][1]["material"]["E"] = 120.0

    notes = case_notes(_case("bird-wing.toml", edit))
    assert len(notes) == 1 and "structure.rods[0].section.diameter = 2 m" in notes[0], notes


def test_a_cg_far_from_the_wing_is_noted():
    notes = case_notes(_case("dove-rigid.toml", lambda data: data["vehicle"].update(cg=[-5.0, 0.0, 0.01])))
    assert len(notes) == 1 and "vehicle.cg = [-5.0, 0.0, 0.01]" in notes[0]


def test_a_mass_in_the_wrong_unit_is_noted_where_the_stages_use_it():
    """30 g typed as 30 on the dove's wing (about 0.1 m^2): some 2,900 N/m^2 against a dove's 30 (a user's trial:
    it passed the check, and the trim failed later). A weight from the lift ([trim] mass = 'from-lift') makes the
    case's mass unused: no note then."""
    def given(mass):
        def edit(data):
            data["vehicle"]["mass"] = mass
            data["trim"].update(mass="given", unknowns=["velocity", "angle_of_attack", "tail_incidence"])
        return edit

    notes = case_notes(_case("dove-rigid.toml", given(30.0)))
    assert len(notes) == 1 and "vehicle.mass = 30 kg" in notes[0] and "wing loading" in notes[0]
    assert case_notes(_case("dove-rigid.toml", given(0.3))) == []
    def weightless(data):  # g = 0 weighs nothing: no unit to blame (a user's trial was told the mass was in kg)
        given(0.3)(data)
        data["flight"]["gravity"] = 0.0

    assert not any("wing loading" in note for note in case_notes(_case("dove-rigid.toml", weightless)))
    assert case_notes(_case("dove-rigid.toml", lambda data: data["vehicle"].update(mass=30.0))) == []  # from-lift
    # where the non-dimensional derivatives' m+ replaces the mass it is not used either (a user's trial was told of a
    # wing loading from a [vehicle] mass the analysis did not use)
    def nondimensional(data):
        data["vehicle"]["mass"] = 175.0
        data["derivatives"].update(given_form="nondimensional", mass_nondim=669.0)

    assert case_notes(_case("given-derivatives.toml", nondimensional)) == []
    assert "wing loading" in case_notes(_case("given-derivatives.toml",
                                              lambda data: data["vehicle"].update(mass=175.0)))[0]
    # a pitch inertia of a radius of gyration beyond the span (a user's trial: 40 kg m^2 on 30 g, 36 m)
    def inertia(data):
        given(0.3)(data)
        data["vehicle"].pop("pitch_radius_of_gyration", None)
        data["vehicle"]["pitch_inertia"] = 40.0

    notes = case_notes(_case("dove-rigid.toml", inertia))
    assert len(notes) == 1 and "vehicle.pitch_inertia = 40 kg m^2 is a radius of gyration of 11.5 m" in notes[0]


def test_a_relaxation_the_plain_fixed_point_does_not_use_is_noted():
    def edit(data):
        data["coupling"].update(acceleration="none", relaxation=0.3)

    notes = case_notes(_case("flexible-bird-wing.toml", edit))
    assert len(notes) == 1 and "coupling.relaxation = 0.3 not used" in notes[0]
    def without(data):
        data["coupling"].update(acceleration="none")
        data["coupling"].pop("relaxation", None)

    assert case_notes(_case("flexible-bird-wing.toml", without)) == []


def test_a_tail_over_the_wing_is_noted():
    """A [tail] at position [0, 0, 0] lies on the wing's root chord (a user's trial: accepted silently, the aero run
    gave numbers); the dove's own tail, behind the wing, has no note (above)."""
    notes = case_notes(_case("dove-rigid.toml", lambda data: data["tail"].update(position=[0.0, 0.0, 0.0])))
    assert len(notes) == 1 and "tail.position = [0.0, 0.0, 0.0] m" in notes[0] and "overlap" in notes[0]


def test_pitch_rate_derivatives_left_out_of_the_eigen_analysis_are_noted():
    notes = case_notes(_case("given-derivatives.toml", lambda data: data["derivatives"].update(Mq=-1e-3)))
    assert len(notes) == 1 and "derivatives.Mq" in notes[0] and "include_pitch_rate_derivatives" in notes[0]

    def with_q(data):
        data["derivatives"]["Mq"] = -1e-3
        data["stability"]["include_pitch_rate_derivatives"] = True

    assert case_notes(_case("given-derivatives.toml", with_q)) == []


def test_the_multibody_inputs_are_noted():
    def edit(data):
        data["dynamics"]["wing_cg"] = [0.0, 3.0, 0.0]
        data["vehicle"]["mass"] *= 1.5
        data["dynamics"]["loads"] = "none"

    notes = case_notes(_case("multibody-forward-flight-quasi-steady.toml", edit))
    text = "\n".join(notes)
    assert "dynamics.wing_cg = [0.0, 3.0, 0.0]" in text
    assert "dynamics stage uses the latter" in text
    # the quasi-steady loads' keys the case gives are not used without the quasi-steady loads
    given = [k for k in ("lift_slope", "cd0", "cd90")
             if k in tomllib.loads((CASES / "multibody-forward-flight-quasi-steady.toml").read_text())["dynamics"]]
    assert given and all(f"dynamics.{k}" in text for k in given)


def test_check_prints_the_notes_and_passes(tmp_path, capsys):
    data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    data["structure"]["rods"][0]["material"]["E"] = 120.0
    path = tmp_path / "gpa.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["check", str(path)]) == 0
    captured = capsys.readouterr()  # on the error stream, seen when the resolved case goes to a file
    assert "fsi: note: " in captured.err and "material.E = 120 Pa" in captured.err and "fsi: note" not in captured.out


@pytest.mark.parametrize("edit, expected", [
    (lambda d: d["aero"].update(vortex_core_radius=0.2), "aero.vortex_core_radius = 0.2 m"),  # 2.5 chords
    (lambda d: d["kinematics"].update(flap_amplitude_deg=0.52), "kinematics.flap_amplitude_deg = 0.52 deg"),  # rad
    (lambda d: d["aero"].update(steps_per_cycle=8), "aero.steps_per_cycle = 8 is coarse"),
    # a trial's: 1000 Hz for 100, the tip at Mach 1.45 (2 pi 1000 Hz x 30 deg x 0.15 m = 493 m/s)
    (lambda d: d["kinematics"].update(frequency_hz=1000.0), "the wing tip reaches 493.5 m/s, Mach 1.4"),
    (lambda d: d["aero"].update(wake_length_cycles=0.1), "aero.wake_length_cycles = 0.1: the wake shed in the last"),
    (lambda d: d["aero"].update(vortex_core_radius=0.015), "aero.vortex_core_radius = 0.015 m is more than 0.15 of"),
    # lesp with the cases' own small core: a trial's diverged at step 27 (5 m/s / (10 Hz x 24 steps) = 0.021 m)
    (lambda d: d["aero"].update(leading_edge="lesp", vortex_core_radius=2e-3),
     "a core of about a step's travel, 0.021 m here"),
])
def test_implausible_aero_and_kinematics_values_are_noted(edit, expected):
    notes = case_notes(_case("rigid-flapping-wing.toml", edit))
    assert len(notes) == 1 and expected in notes[0]


@pytest.mark.parametrize("folder, noted", [("/tmp/elsewhere", True), ("~/results", True), ("../../up", True),
                                            ("results/a..b", False), ("results", False), ("sub/dir", False),
                                            ("results/a/../b", False), ("a/../../b", True)])
def test_a_results_folder_outside_the_working_folder_is_noted(folder, noted):
    """A hostile-file trial: a shared case file's [run] output_directory wrote results to an absolute path, through
    '../..' and into the home folder without a word; `fsi check` and `fsi run` now say so (--out overrides it)."""
    case = _case("bird-wing.toml", lambda data: data.setdefault("run", {}).update(output_directory=folder))
    notes = case_notes(case)
    assert bool(notes) is noted
    if noted:
        assert len(notes) == 1 and f"run.output_directory = {folder!r} lies outside the working folder" in notes[0]
        assert case_notes(case, out=folder) == notes  # where the run writes to it
        assert case_notes(case, out="elsewhere") == []  # --out chose another: it is not used (a user's trial)


def test_a_lumped_mass_far_from_the_rods_is_noted():
    """A hostile-file trial's 100 kg at [1000, 1000, 1000] failed the modes' eigen-solution with "is every rod
    connected to the root?"; a lumped mass beyond a semi-span from every rod point is now noted, naming it."""
    def far(data):
        data["structure"]["lumped_masses"] = [{"mass": 0.001, "position": [0.0, 0.1, 0.0]},
                                              {"mass": 100.0, "position": [1000.0, 1000.0, 1000.0]}]

    notes = case_notes(_case("flexible-wing-modes.toml", far))
    assert len(notes) == 1 and "structure.lumped_masses[1].position lies 1.73e+03 m from the nearest rod" in notes[0]


def test_sections_whose_stage_will_not_run_and_an_unused_mass_are_noted():
    """A newcomer's [stability] without [trim] and [derivatives] ran geometry and aero only, without a word; and the
    default weight from the lift left the [vehicle] mass unused, also without a word: both noted (the bundled
    cases, which say mass = 'from-lift' in so many words, are not)."""
    def only_stability(data):
        data.pop("trim", None)
        data.pop("derivatives", None)
        data["stability"] = {}

    notes = case_notes(_case("dove-rigid.toml", only_stability))
    assert any("[stability] given, but the stability and sweep stages also need [trim] and [derivatives]" in n
               for n in notes), notes

    def default_mass(data):
        data["trim"].pop("mass", None)
        data["trim"]["unknowns"] = ["velocity"]
        data["trim"].pop("tail", None)

    notes = case_notes(_case("dove-rigid.toml", default_mass))
    assert any("vehicle.mass = 0.279 kg is not the trim's" in n for n in notes), notes


def test_a_high_incidence_in_attached_flow_is_noted():
    """30 degrees with the attached flow's full leading-edge suction (a user's trial: C_L 2.3, and 4.8 at 90 degrees)
    is noted; with leading-edge shedding it is not."""
    def steep(leading_edge):
        def edit(data):
            data["flight"]["angle_of_attack_deg"] = 30.0
            data["aero"]["leading_edge"] = leading_edge
            if leading_edge == "lesp":
                data["aero"]["vortex_core_radius"] = 0.01
        return edit

    notes = case_notes(_case("bird-wing.toml", steep("attached")))
    assert any("with aero.leading_edge = 'attached'" in n for n in notes)
    assert not any("leading_edge" in n for n in case_notes(_case("bird-wing.toml", steep("lesp"))))

    def hover(data):  # there the angle is the body's attitude, no incidence (a review)
        steep("attached")(data)
        data["flight"]["velocity"] = 0.0

    assert not any("leading_edge" in n for n in case_notes(_case("bird-wing.toml", hover)))


def test_a_coarse_coupling_tolerance_and_the_loose_schemes_unused_keys_are_noted():
    """coupling.tolerance 0.5 diverged and 0.03 lost 7 % of the lift (a user's trial); the loose scheme's one solve a
    step uses no acceleration or tolerance (set, they changed nothing)."""
    def coarse(data):
        data["coupling"]["tolerance"] = 0.05

    assert any("coupling.tolerance = 0.05 leaves" in n for n in case_notes(_case("flexible-bird-wing.toml", coarse)))

    def loose(data):
        data["coupling"]["scheme"] = "loose"

    notes = case_notes(_case("flexible-bird-wing.toml", loose))
    assert any(n.endswith("not used: coupling.scheme = 'loose' solves each step once") and "coupling.tolerance" in n
               for n in notes), notes


def test_the_notes_of_every_case_of_a_sweep_are_printed(tmp_path, capsys):
    """A trial's sweeps of a rod's modulus (120, GPa typed for Pa) and of the flap amplitude (0.5, radians typed for
    degrees) in [batch] vary ran without the notes the same values get in a case file: fsi check and fsi batch now
    note every swept case's, naming the case; notes every case shares are printed once."""
    from fsi.batch import read_cases
    from fsi.plausibility import batch_notes

    data = tomllib.loads((CASES / "rigid-flapping-wing.toml").read_text())
    data["aero"]["vortex_core_radius"] = 0.2  # every case's note
    data["batch"] = {"vary": {"kinematics.flap_amplitude_deg": [30.0, 0.5]}}
    path = tmp_path / "sweep.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err
    swept = read_cases([str(path)])
    names = [name for name, _, _ in swept]
    lines = [line for line in err.splitlines() if line.startswith("fsi: note: ")]
    assert sum("kinematics.flap_amplitude_deg = 0.5 deg" in line for line in lines) == 1
    assert any(f"(case {names[1]})" in line and "flap_amplitude_deg = 0.5 deg" in line for line in lines), err
    assert sum("aero.vortex_core_radius = 0.2 m" in line for line in lines) == 1  # shared: once, no case named
    assert not any("(case " in line and "vortex_core_radius" in line for line in lines)
    cases = {name: parse_case(raw, source) for name, raw, source in swept}
    assert batch_notes(cases) == [line[len("fsi: note: "):] for line in lines]


@pytest.mark.parametrize("sign, noted", [(1.0, True), (-1.0, False)])
def test_a_mesh_surface_cambered_downward_is_noted(tmp_path, sign, noted):
    """A cambered wing drawn with z up (a parabolic camber line of 4 % of the local chord at +z, down in the wing
    frame) is noted, naming the key and the flip; the same surface with its z negated (cambered up, as wings are) is
    not."""
    import numpy as np
    import trimesh

    from cfd.geometry import build_wing_lattice, mean_camber

    data = tomllib.loads((CASES / "bird-wing.toml").read_text())
    chord, span = data["wing"]["root_chord"], data["wing"]["semi_span"]
    x, y = np.meshgrid(np.linspace(0.01, -chord - 0.01, 81), np.linspace(-0.01, span + 0.01, 61), indexing="ij")
    local = chord * np.sqrt(np.clip(1.0 - (y / span) ** 2, 1e-6, 1.0))  # the quarter ellipse's chord
    s = np.clip(-x / local, 0.0, 1.0)
    z = sign * 0.04 * local * 4.0 * s * (1.0 - s)
    points = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    n = y.shape[1]
    quads = [(i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1)
             for i in range(x.shape[0] - 1) for j in range(n - 1)]
    faces = [f for a, b, c, d in quads for f in ((a, b, c), (a, c, d))]
    trimesh.Trimesh(points, faces).export(tmp_path / "wing.stl")
    data["wing"].update(planform="mesh", mesh_file=str(tmp_path / "wing.stl"))
    case = parse_case(data, tmp_path / "case.toml")
    lattice = build_wing_lattice("mesh", span, chord, 6, 12, "cosine", "uniform", str(tmp_path / "wing.stl"))
    # the trapezoid rule's mean of the parabola on 6 uniform chordwise panels: 4 (5 + 8 + 9 + 8 + 5) / 216 of its
    # height (2/3 exactly); measured 2.4 % below it (the triangulated surface's chords under the parabola)
    assert mean_camber(lattice) == pytest.approx(sign * 0.04 * 140.0 / 216.0, rel=0.04)
    notes = case_notes(case)
    assert (len(notes) == 1) == noted
    if noted:
        assert "wing.mesh_file" in notes[0] and "cambered toward +z" in notes[0]
        assert "by a mean 2.5 % of the chord" in notes[0]
