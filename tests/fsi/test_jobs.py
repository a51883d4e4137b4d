"""A run's job (fsi/jobs.py): its key in the job store covers every case key the run reads and no other, so a run
is never taken from the store for a case it was not flown for, and a change that only the stage's own search or fit
reads (a trim tolerance, derivatives.r2_min) takes every run from the store instead of flying them again."""

from __future__ import annotations

import json

import numpy as np
import pytest
import tomli_w

from casedata import MINIMAL_CASE, quick_trim_case, spar_wing_case
from fsi.case import Case, parse_case
from fsi.jobs import FLEXIBLE_SECTIONS, RUN_SECTIONS, FlightJob

NOT_READ_BY_A_RUN = {
    "case": "the case's name and description",
    "run": "where the results go and how the work runs",
    "batch": "a sweep's list of values",
    "trim": "the trim search (its unknowns reach a run as the job's flight point and tail incidence)",
    "derivatives": "the perturbation steps (the job's flight point) and the fits",
    "stability": "the eigen-analysis and the CG sweep",
    "dynamics": "the multi-body simulation",
    "flight.velocity": "the job's own velocity",
    "flight.angle_of_attack_deg": "the job's own angle of attack",
    "vehicle.mass": "no rigid-body dynamics in a run",
    "vehicle.pitch_inertia": "no rigid-body dynamics in a run",
    "vehicle.pitch_radius_of_gyration": "no rigid-body dynamics in a run",
    "structure.modes": "the modes stage's count",
}


def test_every_case_key_is_read_by_a_run_or_named_as_not_read():
    """A key added to the case model must be sorted into the job's key (RUN_SECTIONS, FLEXIBLE_SECTIONS) or into the
    list above with its reason: a key a run reads but its key missed would take a stale run from the store."""
    read = set(RUN_SECTIONS) | set(FLEXIBLE_SECTIONS)
    assert not read & set(NOT_READ_BY_A_RUN)
    partial = {name.split(".")[0] for name in (*read, *NOT_READ_BY_A_RUN) if "." in name}
    unsorted = []
    for section in Case.model_fields:
        if section not in partial:
            unsorted += [] if section in read or section in NOT_READ_BY_A_RUN else [section]
            continue
        keys = [f"{section}.{name}" for name in Case.model_fields[section].annotation.model_fields]
        unsorted += [key for key in keys if key not in read and key not in NOT_READ_BY_A_RUN]
    assert not unsorted, f"case keys neither in a run's key nor named as not read by a run: {unsorted}"


def _fingerprint(data, **job):
    case = parse_case(data)
    return FlightJob(case, 5.0, np.radians(4.0), **job).fingerprint()


def _changed(data, path, value):
    out = json.loads(json.dumps(data))
    *sections, key = path.split(".")
    node = out
    for name in sections:
        node = node.setdefault(name, {})
    node[key] = value
    return out


RIGID = {**MINIMAL_CASE, "trim": {"unknowns": ["velocity"]}, "derivatives": {}}


@pytest.mark.parametrize("path, value", [("derivatives.r2_min", 0.5), ("trim.force_tolerance", 1e-6),
                                         ("vehicle.mass", 0.5), ("flight.velocity", 9.0), ("case.name", "other"),
                                         ("structure.modes", 3), ("coupling.tolerance", 1e-6), ("aero.vtk", True)])
def test_a_key_no_rigid_run_reads_leaves_its_jobs_key(path, value):
    assert _fingerprint(_changed(RIGID, path, value)) == _fingerprint(RIGID)


@pytest.mark.parametrize("path, value", [("flight.air_density", 1.0), ("vehicle.cg", [-0.01, 0.0, 0.0]),
                                         ("aero.steps_per_cycle", 24), ("kinematics.frequency_hz", 7.0),
                                         ("drag.body_drag_area", 2e-3)])
def test_a_key_a_rigid_run_reads_changes_its_jobs_key(path, value):
    assert _fingerprint(_changed(RIGID, path, value)) != _fingerprint(RIGID)


def test_a_coupled_runs_key_covers_the_structure_and_the_coupling():
    from fsi.builders import case_skeleton, wing_lattice

    data = spar_wing_case()

    def fingerprint(changed):
        case = parse_case(changed)
        lattice = wing_lattice(case)
        return FlightJob(case, 5.0, 0.1, 0.0, lattice, case_skeleton(case, lattice)).fingerprint()

    base = fingerprint(data)
    for path, value in (("coupling.tolerance", 1e-6), ("structure.damping", 0.02)):
        assert fingerprint(_changed(data, path, value)) != base, path
    assert fingerprint(_changed(data, "structure.modes", 3)) == base


def test_a_new_r2_min_refits_the_derivatives_from_the_stored_runs(tmp_path):
    """The derivatives stage runs again for a new r2_min (its own key), every run taken from the job store: no job
    file is added, and the figures are those of the first fit (only the linearity verdict reads r2_min)."""
    from fsi.pipeline import run_pipeline

    data = quick_trim_case("refit", velocity_steps=(-0.4, 0.4), alpha_steps_deg=(-1.0, 1.0))
    out = tmp_path / "out"

    def run(changed):
        path = tmp_path / "case.toml"
        path.write_text(tomli_w.dumps(changed))
        from fsi.case import load_case

        run_pipeline(load_case(path), out, stages=["derivatives"], quiet=True)
        folder = out / "refit"
        return (json.loads((folder / "derivatives" / "summary.json").read_text()),
                sorted(p.name for p in folder.rglob("jobs/*.json")))

    first, jobs = run(data)
    again, jobs_again = run(_changed(data, "derivatives.r2_min", 0.5))
    assert jobs and jobs_again == jobs
    for name in ("Xu", "Xw", "Zu", "Zw", "Mu", "Mw"):
        assert again[name] == first[name]


def test_the_paraview_series_recomputes_the_stages_that_write_it_and_no_other():
    """[aero] vtk chooses files of the aero and fsi stages, not results: the trim and the derivatives, whose runs
    write none, keep their hashes (a user's trial: vtk = true re-flew every trim and derivative run)."""
    from fsi.pipeline import stage_hash
    from fsi.stages import REGISTRY

    data = quick_trim_case("vtk")
    on = _changed(data, "aero.vtk", True)
    for name, written in (("aero", True), ("trim", False), ("derivatives", False)):
        stage = REGISTRY[name]
        assert (stage_hash(stage, parse_case(on), {}) != stage_hash(stage, parse_case(data), {})) == written, name
