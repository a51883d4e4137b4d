"""Case files: every kind of bad input is refused before any computation (exit 2,
a message naming the key path, no results folder); angles are held in radians."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import tomli_w

from fsi.case import case_to_toml, load_case, parse_case
from fsi.cli import main
from fsi.errors import CaseError


def write_case(tmp_path: Path, data: dict | str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else tomli_w.dumps(data))
    return path


def run_cli(args, tmp_path, capsys):
    out = tmp_path / "out"
    status = main([*args, "--out", str(out)] if args[0] != "check" else args)
    captured = capsys.readouterr()
    return status, captured.err, out


def test_angles_are_read_in_degrees_and_held_in_radians(minimal_case):
    case = parse_case(minimal_case)
    assert case.flight.angle_of_attack == pytest.approx(math.radians(4.0), rel=1e-15)
    assert case.kinematics.flap_amplitude == pytest.approx(math.radians(30.0), rel=1e-15)


def test_resolved_case_round_trips(minimal_case):
    case = parse_case(minimal_case)
    import tomllib

    again = parse_case(tomllib.loads(case_to_toml(case)))
    assert again == case


def test_the_resolved_case_names_its_data_files_from_any_folder(tmp_path):
    """A results folder's case.toml (DIR/<case>/case.toml) is read from another folder than the case file: the data
    files it names (a load table here) are given by absolute path, so it checks and runs from there (a contract
    audit: `fsi check results/multibody-forward-flight/case.toml` failed on a load table looked for beside it)."""
    from casedata import CASES

    case = load_case(CASES / "multibody-forward-flight.toml")
    original = case.resolve_path(case.dynamics.load_table)
    assert original.is_file()
    copy = tmp_path / "elsewhere" / "case.toml"
    copy.parent.mkdir()
    copy.write_text(case_to_toml(case))
    again = load_case(copy)
    assert again.resolve_path(again.dynamics.load_table) == original
    # one input either way: the stages that read the table are up to date when the copy is run (a review)
    from fsi.case import sections_hash

    for sections in (["dynamics"], ["dynamics.load_table"], ["wing", "dynamics"]):
        assert sections_hash(again, sections) == sections_hash(case, sections)
    edited = tmp_path / "elsewhere" / "table.csv"
    edited.write_bytes(original.read_bytes() + b"\n")
    moved = load_case(copy)
    moved.dynamics.load_table = str(edited)
    assert sections_hash(moved, ["dynamics"]) != sections_hash(case, ["dynamics"])  # its content still counts


@pytest.mark.parametrize(
    "mutate, key_path, expected",
    [
        (lambda d: d["wing"].update(colour="red"), "wing.colour", "unknown key"),
        # a misspelt key names the section's nearest one (a user's trial: no suggestion)
        (lambda d: d["kinematics"].update(flap_amplitude=25.0), "kinematics.flap_amplitude",
         "did you mean 'flap_amplitude_deg'?"),
        # a key of another section names it (a trial put [kinematics] pitch_axis_chord_fraction under [wing])
        (lambda d: d["wing"].update(pitch_axis_chord_fraction=0.25), "wing.pitch_axis_chord_fraction",
         "it is a key of [kinematics]: write it there"),
        (lambda d: d["flight"].update(cg_sweep={}), "flight.cg_sweep", "it is a key of [stability]: write it there"),
        # an exact key elsewhere before a near one here (a review: 'skin_areal_density' was suggested), a list of
        # tables as the case file heads it, and no section named for a key that several take (a mass, a name)
        (lambda d: d.setdefault("structure", {}).update(air_density=1.2), "structure.air_density",
         "it is a key of [flight]: write it there"),
        (lambda d: d["wing"].update(elements=4), "wing.elements", "it is a key of [[structure.rods]]: write it there"),
        (lambda d: d["vehicle"].update(mass="heavy"), "vehicle.mass", "valid number"),
        (lambda d: d["vehicle"].pop("mass"), "vehicle.mass", "missing"),
        (lambda d: d.pop("flight"), "flight", "missing"),
        (lambda d: d["vehicle"].update(mass=-1.0), "vehicle.mass", "greater than 0"),
        (lambda d: d["flight"].update(air_density=0.0), "flight.air_density", "greater than 0"),
        (lambda d: d["kinematics"].update(frequency_hz=0.0), "kinematics.frequency_hz", "greater than 0"),
        (lambda d: d["wing"].update(spanwise_panels=0), "wing.spanwise_panels", "greater than or equal to 1"),
        (lambda d: d["wing"].update(planform="triangle"), "wing.planform", "rectangle"),
        (lambda d: d["vehicle"].update(pitch_radius_of_gyration=0.05), "vehicle", "exactly one of `pitch_inertia`"),
        # strict types and finite numbers (issue 12): true is no speed, "5" no number, 1e400 (inf) and nan no value
        (lambda d: d["flight"].update(velocity=True), "flight.velocity", "valid number"),
        (lambda d: d["flight"].update(velocity="5"), "flight.velocity", "valid number"),
        (lambda d: d["vehicle"].update(mass=float("inf")), "vehicle.mass", "finite number"),
        (lambda d: d["wing"].update(root_position=[0.0, float("nan"), 0.0]), "wing.root_position[1]", "finite number"),
        (lambda d: d.update(stability={"cg_sweep": {"start": float("nan"), "stop": 0.05}}), "stability.cg_sweep.start",
         "finite number"),
        (lambda d: d["vehicle"].pop("pitch_inertia"), "vehicle", "exactly one of `pitch_inertia`"),
        (
            lambda d: d.update(stability={"cg_sweep": {"start": 0.3, "stop": 0.05}}),
            "stability.cg_sweep",
            "start must be below stop",
        ),
        (
            lambda d: d.update(
                structure={
                    "model": "beam",
                    "rods": [
                        {"name": "a", "points": [[0, 0, 0], [0, 0.1, 0]], "section": {"diameter": 1e-3}, "material": {"E": 1e9, "G": 1e8, "density": 1e3}},
                        {"name": "b", "points": [[0, 0, 0], [0, 0.1, 0]], "section": {"diameter": 1e-3}, "material": {"E": -1e9, "G": 1e8, "density": 1e3}},
                    ],
                }
            ),
            "structure.rods[1].material.E",
            "greater than or equal to 1",
        ),
        # a rod past the wing tip (a user's trial: y = 0.35 m on a 0.25 m semi-span ran to the end, exit 0)
        (
            lambda d: d.update(structure={"model": "beam", "rods": [
                {"name": "a", "points": [[0, 0, 0], [0, 1.5 * d["wing"]["semi_span"], 0]],
                 "section": {"diameter": 1e-3}, "material": {"E": 1e9, "G": 1e8, "density": 1e3}}]}),
            "structure.rods[0].points[1]",
            "lies outside the wing",
        ),
        # a batten past the trailing edge (a user's trial: 44 mm behind it ran; the span alone was checked)
        (
            lambda d: d.update(structure={"model": "beam", "rods": [
                {"name": "a", "points": [[0, 0, 0], [-2.0 * d["wing"]["root_chord"], 0.5 * d["wing"]["semi_span"], 0]],
                 "section": {"diameter": 1e-3}, "material": {"E": 1e9, "G": 1e8, "density": 1e3}}]}),
            "structure.rods[0].points[1]",
            "behind the trailing edge",
        ),
        # a batten far off the surface (a user's trial: its end 0.3 m below an 8 cm chord ran, the planform alone
        # checked in x and y)
        (
            lambda d: d.update(structure={"model": "beam", "rods": [
                {"name": "a", "points": [[0, 0, 0], [-0.5 * d["wing"]["root_chord"], 0.5 * d["wing"]["semi_span"],
                                                     0.3]],
                 "section": {"diameter": 1e-3}, "material": {"E": 1e9, "G": 1e8, "density": 1e3}}]}),
            "structure.rods[0].points[1]",
            "off the wing's surface",
        ),
    ],
)
def test_bad_input_exits_2_naming_the_key_and_writes_nothing(tmp_path, capsys, minimal_case, mutate, key_path, expected):
    mutate(minimal_case)
    path = write_case(tmp_path, minimal_case)
    for command in (["check", str(path)], ["run", str(path)], ["geometry", str(path)]):
        status, err, out = run_cli(command, tmp_path, capsys)
        assert status == 2, err
        assert f"{key_path}:" in err and expected in err and str(path) in err
        assert "Traceback" not in err
        assert not out.exists()


def test_a_key_that_several_sections_take_names_none_of_them(minimal_case):
    """[wing] mass: [vehicle], [trim] and [[structure.lumped_masses]] each take a mass of their own meaning, so the
    message names none of them (a review: it said 'write it there' of all three)."""
    minimal_case["wing"]["mass"] = 0.01
    with pytest.raises(CaseError) as info:
        parse_case(minimal_case, "x.toml")
    (problem,) = info.value.problems
    assert problem.startswith("wing.mass: unknown key") and "key of" not in problem, problem


def test_a_sections_own_checks_name_the_key_they_are_about(minimal_case):
    """Checks across a section's keys (or the case's sections) name the key path, not only the section or "(top
    level)" (a review: "trim: velocity_bounds: ..." and "(top level): trim.unknowns: ...")."""
    minimal_case["trim"] = {"unknowns": ["velocity", "tail_incidence"], "velocity_bounds": [5.0, 3.0]}
    with pytest.raises(CaseError) as info:
        parse_case(minimal_case, "x.toml")
    problems = info.value.problems
    assert any(p.startswith("trim.velocity_bounds: lower bound must be below") for p in problems), problems
    minimal_case["trim"] = {"unknowns": ["velocity", "tail_incidence"], "tail": False}
    with pytest.raises(CaseError) as info:
        parse_case(minimal_case, "x.toml")
    assert info.value.problems == ["trim.unknowns: 'tail_incidence' needs a [tail] section"]


def test_both_flight_unknowns_take_the_vehicles_mass_by_default(minimal_case):
    """DESIGN.md's [trim] unknowns = ["velocity", "angle_of_attack"] solves X = 0 and Z = -m g, so its mass is the
    [vehicle]'s unless the case says otherwise (a review found the example refused under the from-lift default);
    one unknown keeps the weight from the lift, and from-lift given with both is refused naming the key."""
    minimal_case["trim"] = {"unknowns": ["velocity", "angle_of_attack"]}
    assert parse_case(minimal_case).trim.mass == "given"
    minimal_case["trim"] = {"unknowns": ["velocity"]}
    assert parse_case(minimal_case).trim.mass == "from-lift"
    minimal_case["trim"] = {"unknowns": ["velocity", "angle_of_attack"], "mass": "from-lift"}
    with pytest.raises(CaseError, match="trim.unknowns: with mass = 'from-lift' only X = 0 is solved"):
        parse_case(minimal_case)


def test_all_problems_are_reported_at_once(minimal_case):
    minimal_case["vehicle"]["mass"] = -1
    minimal_case["wing"]["root_chord"] = "wide"
    minimal_case["flight"]["bogus"] = 1
    with pytest.raises(CaseError) as info:
        parse_case(minimal_case, "x.toml")
    assert len(info.value.problems) == 3


@pytest.mark.parametrize("text", ["[case\nname = 'x'", "name = = 1", "\x00\x01"])
def test_unreadable_toml_exits_2(tmp_path, capsys, text):
    path = write_case(tmp_path, text)
    status, err, out = run_cli(["run", str(path)], tmp_path, capsys)
    assert status == 2 and "not valid TOML" in err and not out.exists()


def test_missing_file_exits_2(tmp_path, capsys):
    status, err, _ = run_cli(["check", str(tmp_path / "nope.toml")], tmp_path, capsys)
    assert status == 2 and "file not found" in err


def test_missing_mesh_file_is_refused(tmp_path, minimal_case):
    minimal_case["wing"].update(planform="mesh", mesh_file="wing.stl")
    with pytest.raises(CaseError, match=r"wing.mesh_file: file not found"):
        load_case(write_case(tmp_path, minimal_case))


def test_a_mesh_in_millimetres_is_refused_at_check(tmp_path, minimal_case):
    """A trial's surface scaled by 1000 passed fsi check and was refused by the run's geometry (1.06e3 times the
    wing): fsi check refuses it now, as the run does; the same surface in metres passes."""
    import trimesh

    chord, span = minimal_case["wing"]["root_chord"], minimal_case["wing"]["semi_span"]
    vertices = [[0.01, -0.01, 0.0], [-chord - 0.01, -0.01, 0.0], [-chord - 0.01, span + 0.01, 0.0],
                [0.01, span + 0.01, 0.0]]
    for scale, name in ((1.0, "m.stl"), (1000.0, "mm.stl")):
        trimesh.Trimesh([[scale * c for c in v] for v in vertices], [[0, 1, 2], [0, 2, 3]]).export(tmp_path / name)
    minimal_case["wing"].update(planform="mesh", mesh_file="m.stl")
    assert load_case(write_case(tmp_path, minimal_case)).wing.mesh_file == "m.stl"
    minimal_case["wing"]["mesh_file"] = "mm.stl"
    with pytest.raises(CaseError, match=r"wing.mesh_file: .*mm.stl: the surface spans .* give it in metres"):
        load_case(write_case(tmp_path, minimal_case))


def _dynamics(**kw) -> dict:
    return {"duration": 0.1, "body_mass": 0.1, "body_inertia": [4e-5, 4e-4, 4.3e-4], "wing_mass": 0.006,
            "wing_inertia": [3.1e-5, 4.6e-6, 3.56e-5], **kw}


@pytest.mark.parametrize("dynamics, match", [
    (_dynamics(wing_inertia=[3.1e-5, 4.6e-6, 3.6e-5]), r"`wing_inertia`: .* violate the triangle inequality"),
    (_dynamics(body_inertia=[4e-5, 4e-4, 0.0]), r"`body_inertia`: the principal moments .* must be positive"),
    (_dynamics(body_inertia=[1e-4, 1e-4, 1e-4], body_inertia_products=[2e-4, 0.0, 0.0]),
     r"`body_inertia`: the principal moments .* must be positive"),  # products that make the tensor indefinite
    (_dynamics(wing_mass=0.0), r"`wing_inertia`: a wing of zero `wing_mass` has no inertia"),
])
def test_impossible_inertia_tensors_are_refused(minimal_case, dynamics, match):
    """A rigid body's principal moments are positive and obey I_a + I_b >= I_c (issue 11; MuJoCo refuses such
    bodies too): the old bundled multibody wing (Ixx + Iyy = 3.56e-5 < Izz = 3.6e-5) is refused by key."""
    minimal_case["dynamics"] = dynamics
    with pytest.raises(CaseError, match=match) as info:
        parse_case(minimal_case, "x.toml")
    assert info.value.problems[0].startswith("dynamics: ")


def test_thin_plate_inertia_meets_the_triangle_inequality_with_equality(minimal_case):
    minimal_case["dynamics"] = _dynamics()  # Izz = Ixx + Iyy
    parse_case(minimal_case, "x.toml")


def test_bundled_cases_validate():
    from casedata import CASES

    paths = sorted(CASES.glob("*.toml"))
    assert paths
    for path in paths:
        load_case(path)


def test_named_files_are_checked_by_content_before_any_run(tmp_path, minimal_case):
    """Issue 12: a mesh_file of random bytes, /dev/null, and load tables with words or absurd loads are refused by
    `fsi check` (CaseError with the key), and an error never echoes a line of the file (it may not be the user's)."""
    mesh = tmp_path / "wing.stl"
    mesh.write_bytes(bytes(range(256)) * 4)
    minimal_case["wing"].update(planform="mesh", mesh_file=str(mesh))
    with pytest.raises(CaseError, match=r"wing.mesh_file: cannot read a triangulated surface"):
        parse_case(minimal_case, tmp_path / "case.toml")
    minimal_case["wing"].update(mesh_file="/dev/null")
    with pytest.raises(CaseError, match=r"wing.mesh_file: not a regular file"):
        parse_case(minimal_case, tmp_path / "case.toml")
    # a hostile-file trial: a zip of 1 GiB of zeros (1 MB on disk) took 3.25 GB to check, and a glTF reads the buffer
    # files it names; only an STL, OBJ or PLY is read, from its own bytes, and its vertices must lie within 1 km
    import zipfile

    archive = tmp_path / "wing.zip"
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("wing.stl", b"\0" * 2**20)
    for name in ("wing.zip", "wing.gltf", "wing"):
        (tmp_path / name).write_bytes(archive.read_bytes())
        minimal_case["wing"].update(mesh_file=str(tmp_path / name))
        with pytest.raises(CaseError, match=r"wing.mesh_file: .*a surface file is STL, OBJ or PLY"):
            parse_case(minimal_case, tmp_path / "case.toml")
    (tmp_path / "zipped.stl").write_bytes(archive.read_bytes())
    minimal_case["wing"].update(mesh_file=str(tmp_path / "zipped.stl"))
    with pytest.raises(CaseError, match=r"wing.mesh_file: cannot read a triangulated surface"):
        parse_case(minimal_case, tmp_path / "case.toml")
    far = ("solid w\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 1e200\nendloop\n"
           "endfacet\nendsolid w\n")
    (tmp_path / "far.stl").write_text(far)
    minimal_case["wing"].update(mesh_file=str(tmp_path / "far.stl"))
    with pytest.raises(CaseError, match=r"wing.mesh_file: .*beyond the 1000 m of a wing"):
        parse_case(minimal_case, tmp_path / "case.toml")
    minimal_case["wing"] = {k: v for k, v in minimal_case["wing"].items() if k != "mesh_file"} | {"planform": "rectangle"}
    table = tmp_path / "loads.csv"
    minimal_case["dynamics"] = {"duration": 0.1, "body_mass": 0.1, "body_inertia": [4e-5, 4e-4, 4.3e-4],
                                "loads": "table", "load_table": str(table)}
    table.write_text("phase,Fz\nsecret-password,1\n0.5,2\n0.7,3\n")
    with pytest.raises(CaseError, match=r"dynamics.load_table: .*data row 1 holds a value that is not a number") as info:
        parse_case(minimal_case, tmp_path / "case.toml")
    assert "secret-password" not in str(info.value)
    table.write_text("phase,Fz\n0.0,1e300\n0.5,2\n0.7,3\n")
    with pytest.raises(CaseError, match=r"dynamics.load_table: .*beyond the"):
        parse_case(minimal_case, tmp_path / "case.toml")


def test_geometry_that_cannot_work_and_deep_nesting_are_refused(tmp_path, minimal_case):
    """Issue 12: semi_span = 1e-300 (a division by zero), flapping that reaches 90 degrees (the wings meet over the
    body: a singular influence matrix) and a case nested 5000 deep (a RecursionError) are refused as case errors."""
    bad = dict(minimal_case, wing={**minimal_case["wing"], "semi_span": 1e-300})
    with pytest.raises(CaseError, match="wing.semi_span"):
        parse_case(bad, "x.toml")
    bad = dict(minimal_case, kinematics={"frequency_hz": 10.0, "flap_amplitude_deg": 30.0, "flap_mean_deg": 60.0})
    with pytest.raises(CaseError, match="the two wings meet over the body"):
        parse_case(bad, "x.toml")
    path = write_case(tmp_path, "a = " + "[" * 5000 + "]" * 5000)
    with pytest.raises(CaseError, match="nested too deeply"):
        load_case(path)


def test_a_file_named_by_a_long_path_enters_the_hash_by_content(tmp_path, minimal_case):
    """A surface named by a path of 1010 characters ("./" 500 times, a valid path) was left out of the wing's hash (a
    hostile-file trial: the mesh edited, the geometry stage still up to date); every text up to PATH_MAX is looked
    up."""
    from fsi.case import sections_hash

    mesh = tmp_path / "plate.stl"
    triangle = ("solid w\nfacet normal 0 0 1\nouter loop\nvertex 0 0 {z}\nvertex 1 0 0\nvertex 0 1 0\nendloop\n"
                "endfacet\nendsolid w\n")
    mesh.write_text(triangle.format(z=0.0))
    minimal_case["wing"].update(planform="mesh", mesh_file="./" * 500 + "plate.stl")
    minimal_case["wing"]["mesh_outline"] = "rectangle"
    case = parse_case(minimal_case, tmp_path / "case.toml")
    before = sections_hash(case, ["wing"])
    mesh.write_text(triangle.format(z=0.001))
    assert sections_hash(case, ["wing"]) != before


def test_a_description_is_free_text_of_a_few_pages_at_most(minimal_case):
    """A 50 MB description went into case.toml, report.html and report.md at 48 MB each (a hostile-file trial): it is
    refused beyond 4000 characters, naming the key."""
    minimal_case["case"]["description"] = "x" * 4000
    parse_case(minimal_case)
    minimal_case["case"]["description"] = "x" * 100_000
    with pytest.raises(CaseError, match=r"case.description") as error:
        parse_case(minimal_case)
    assert len(str(error.value)) < 500 and "(100002 characters)" in str(error.value)  # not repeated whole


def test_a_device_a_pipe_or_a_byte_order_mark(tmp_path, minimal_case):
    """A hostile-file trial: `fsi check /dev/zero` read until memory ran out and a FIFO blocked forever (both are
    no regular file: refused); a case file saved with a byte-order mark failed at line 1, column 1 (read as text)."""
    import os

    with pytest.raises(CaseError, match="not a regular file"):
        load_case("/dev/zero")
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(CaseError, match="not a regular file"):
        load_case(fifo)
    marked = tmp_path / "bom.toml"
    marked.write_bytes(b"\xef\xbb\xbf" + tomli_w.dumps(minimal_case).encode())
    assert load_case(marked).case.name == minimal_case["case"]["name"]


def test_a_results_folder_given_as_the_case_says_to_give_the_case_file(tmp_path):
    """A newcomer's `fsi report results/<case>` read "not a regular file": a folder is named as one, and a results
    folder's copy of its case pointed to."""
    (tmp_path / "results").mkdir()
    with pytest.raises(CaseError, match=r"a folder, not a case file: give the case's .toml file$"):
        load_case(tmp_path / "results")
    (tmp_path / "results" / "case.toml").write_text("")
    with pytest.raises(CaseError, match=r"keeps its case's copy as case.toml"):
        load_case(tmp_path / "results")


@pytest.mark.parametrize("section, key, value", [("flight", "velocity", 1e-300),
                                                 ("flight", "kinematic_viscosity", 5e-324),
                                                 ("derivatives", "reference_chord", 1e-300)])
def test_values_that_divided_by_zero_are_refused(minimal_case, section, key, value):
    """In range before, each ended in an internal error (ZeroDivisionError in the non-dimensional forms, overflow
    warnings in the skin friction; a hostile-file trial): refused with the key."""
    minimal_case.setdefault(section, {})[key] = value
    with pytest.raises(CaseError, match=rf"{section}.{key}"):
        parse_case(minimal_case)


def test_messages_for_a_quoted_dotted_key_a_key_in_another_case_and_a_non_ascii_sweep_value(minimal_case):
    """A hostile-file trial: a top-level "flight.velocity" = 3 read "flight.velocity: unknown key", like a valid key;
    derivatives.XU got no suggestion of Xu; a sweep's value "plätte.stl" made a case name the name pattern refuses
    (str.isalnum takes letters beyond ASCII), an error on a key the user never wrote."""
    from fsi.case.batch import _label

    data = dict(minimal_case)
    data["flight.velocity"] = 3.0
    with pytest.raises(CaseError, match=r"a quoted key is one name: write velocity = \.\.\. under \[flight\]"):
        parse_case(data)
    data = dict(minimal_case)
    data["derivatives"] = {"XU": -0.1}
    with pytest.raises(CaseError, match=r"derivatives.XU: .*did you mean 'Xu'"):
        parse_case(data)
    assert _label("wing.mesh_file", "plätte.stl") == "mesh_file-pl_tte.stl"


@pytest.mark.parametrize("section, expected", [
    ({"diameter": 0.004, "inner_diameter": 0.003}, "`inner_diameter`: not a dimension of shape = 'circular' (the "
                                                   "default), which takes `diameter`; a tube is shape = 'hollow'"),
    ({"shape": "rectangle", "width": 0.01, "height": 0.001, "diameter": 0.002}, "`diameter`: not a dimension of shape "
                                                                              "= 'rectangle', which takes `width`, "
                                                                              "`height`"),
    ({"shape": "hollow", "diameter": 0.004, "inner_diameter": 0.003, "height": 0.001}, "`height`: not a dimension"),
])
def test_a_dimension_the_sections_shape_does_not_take_is_refused(minimal_case, section, expected):
    """A tube's inner diameter without shape = 'hollow' ran as the default solid rod (2.3 times the mass, the first
    frequency 20 % low) without a word (a user's trial): a dimension of another shape is refused, naming it."""
    minimal_case["structure"] = {"model": "beam", "rods": [{"name": "spar", "points": [[0, 0, 0], [0, 0.15, 0]],
                                                            "section": section,
                                                            "material": {"E": 1.2e11, "G": 5e9, "density": 1600}}]}
    with pytest.raises(CaseError) as info:
        parse_case(minimal_case, "x.toml")
    assert any(p.startswith("structure.rods[0].section:") and expected in p for p in info.value.problems), \
        info.value.problems


def test_a_prescribed_wake_in_hover_is_refused(minimal_case):
    """A prescribed wake moves with the flight speed alone: at velocity 0 its rows would stay on the trailing edge (a
    user's trial, told by a divergence message to prescribe it, got "periodic" loads of no meaning)."""
    minimal_case["flight"]["velocity"] = 0.0
    minimal_case["aero"] = {"wake": "prescribed"}
    with pytest.raises(CaseError) as info:
        parse_case(minimal_case, "x.toml")
    assert any(p.startswith("aero.wake: a prescribed wake is carried by the flight speed alone") for p in
               info.value.problems), info.value.problems
    minimal_case["aero"] = {"wake": "free"}
    assert parse_case(minimal_case).aero.wake == "free"


def test_a_weight_from_the_lift_without_gravity_is_refused(minimal_case):
    """[trim] mass = "from-lift" is m = L / g: with gravity 0 a trial's case passed fsi check, flew its trim runs and
    ended in a division by zero. Refused before any run, naming the keys; a given mass trims at g = 0."""
    minimal_case["flight"]["gravity"] = 0.0
    minimal_case["trim"] = {"unknowns": ["velocity"]}
    with pytest.raises(CaseError) as info:
        parse_case(minimal_case, "x.toml")
    assert any(p.startswith("trim.mass: 'from-lift' takes the weight from the mean lift") and "flight.gravity" in p
               for p in info.value.problems), info.value.problems
    minimal_case["trim"]["mass"] = "given"
    assert parse_case(minimal_case).trim.mass == "given"


@pytest.mark.parametrize("kernel, radius, expected", [
    ("gaussian", 0.05, "the interpolation is ill-conditioned: a skin mass point's weights on the nodes' translations "
                       "sum to"),
    ("gaussian", 0.001, "coupling.rbf_radius = 0.001 m: the Gaussian's shape length is under 1/3 of the distance"),
    ("gaussian", 0.5, "rbf_radius = 0.5 m: the interpolation is ill-conditioned (An ill-conditioned matrix"),
])
def test_a_transfer_that_cannot_carry_the_wing_is_refused_naming_the_key(kernel, radius, expected):
    """A user's trial: a Gaussian of the default 0.05 m crumpled the bird wing's lattice (weights summing to 8.8e3 in
    magnitude, against Wendland's 2.6), one of 1 mm gave the polynomial's motion alone (half the lift), one of 0.5 m
    printed scipy's warnings and failed: each is refused, naming [coupling]'s keys."""
    from casedata import CASES
    from fsi.builders import build_beam_model, case_skeleton, wing_lattice
    from fsi.case import load_case
    from fsi.errors import UserError

    data = load_case(CASES / "flexible-bird-wing.toml").model_dump()
    data["coupling"].update(rbf_kernel=kernel, rbf_radius=radius)
    case = parse_case(data, CASES / "flexible-bird-wing.toml")
    lattice = wing_lattice(case)
    with pytest.raises(UserError, match=None) as info:
        build_beam_model(case, case_skeleton(case, lattice))
    assert expected in str(info.value), str(info.value)
