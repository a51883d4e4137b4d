"""The fsi stage (fsi/stages/fsi.py) through the pipeline, and the flexible wing's trim, derivatives,
stability and sweep stages flying coupled runs."""

import csv
import json
import math

import h5py
import numpy as np
import pytest

from casedata import DESIGN_SUMMARY_KEYS, spar_wing_case
from fsi.case import parse_case
from fsi.pipeline import run_pipeline

pytestmark = pytest.mark.usefixtures("one_numba_thread")

DESIGN_KEYS = DESIGN_SUMMARY_KEYS["fsi"]


def test_fsi_stage_outputs_and_cache(tmp_path):
    """The stage writes DESIGN.md §6's summary keys, iterations.csv (one row per step), history.h5 (the last
    cycle, nodal arrays over the skeleton), the three plots and the ParaView series; a second run is cached, so is
    one with another structure.modes, and an edit of [coupling] recomputes it (and not the rigid aero stage)."""
    d = spar_wing_case()
    d["aero"]["vtk"] = True
    case = parse_case(d)
    out = run_pipeline(case, tmp_path, stages=["fsi"], quiet=True)
    folder = tmp_path / "spar" / "fsi"
    summary = json.loads((folder / "summary.json").read_text())
    assert DESIGN_KEYS <= set(summary)
    assert summary["periodic"] and summary["scheme"] == "strong"
    assert summary["tip_deflection_amplitude"] > 1e-3
    energy = summary["energy_per_cycle"]  # the last cycle's work balance, small once periodic (structure.energy)
    assert energy["damping_dissipation_J"] > 0.0 and abs(energy["imbalance"]) < 0.01  # measured 2.0e-3
    assert abs(energy["imbalance_J"]) == pytest.approx(abs(energy["imbalance"]) * max(
        abs(energy[k]) for k in ("aero_work_J", "frame_work_J", "damping_dissipation_J")), rel=1e-9)
    with open(folder / "iterations.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == summary["cycles"] * summary["steps_per_cycle"]
    assert sum(int(r["iterations"]) for r in rows) == summary["coupling_iterations"]
    assert math.isnan(float(rows[0]["residual"]))  # the impulsive start: nothing iterated
    assert max(float(r["residual"]) for r in rows[1:]) <= case.coupling.tolerance
    with h5py.File(folder / "history.h5") as f:
        n, nodes = summary["steps_per_cycle"], f["nodes"].shape[0]
        assert f["nodal_displacement"].shape == (n, nodes, 6)
        assert f["forces"].shape == (n, 3) and f["tip_twist"].shape == (n,)
        np.testing.assert_allclose(0.5 * np.ptp(f["tip_deflection"][:]), summary["tip_deflection_amplitude"])
        # the phase of each step exactly (t / T mod 1 read 0.9999999999999996 for a cycle's first step: a user's
        # trial's plots drew it at the cycle's end)
        np.testing.assert_array_equal(np.sort(f["phase"][:]), np.arange(n) / n)
        assert f["lattice_deflection"].shape == (n, 4, 7, 3)
    for name in ("deflection.png", "forces.png", "snapshots.png", "vtk/fsi.pvd", "vtk/skeleton.pvd"):
        assert (folder / name).is_file(), name
    assert summary["rigid"]["lift"] != summary["lift"]
    # the spar bends by millimetres: its rotations stay in the linear beam's range, without a warning; its damping
    # (Rayleigh at modes 1 and 2, its two bending planes of one frequency) is warned of, as the modes stage does
    warnings = summary.get("warnings", [])
    assert 0.0 < summary["max_rotation_deg"] < 5.0 and not [w for w in warnings if not w.startswith("Rayleigh")]
    assert len(warnings) == 1 and "structure.damping_modes = [1, 3]" in warnings[0]
    assert 0.0 < summary["max_crease_deg"] < 10.0
    again = run_pipeline(case, tmp_path, stages=["fsi"], quiet=True)
    assert not any(o.computed for o in again)
    d["structure"]["modes"] = 4  # the modes stage's count: a coupled run does not use it
    assert not any(o.computed for o in run_pipeline(parse_case(d), tmp_path, stages=["fsi"], quiet=True))
    d["coupling"]["tolerance"] = 1e-6
    edited = run_pipeline(parse_case(d), tmp_path, stages=["fsi"], quiet=True)
    assert {o.name for o in edited if o.computed} == {"fsi"}
    assert out[-1].name == "fsi"


def test_a_failed_coupling_keeps_its_iterations_and_no_summary(tmp_path):
    """A diverging coupling (loose on a light spar) fails the stage with exit status 1; its iterations.csv is
    written for the diagnosis and the stage has no summary (the next run recomputes it)."""
    from fsi.errors import StageError

    case = parse_case(spar_wing_case(scheme="loose", diameter=2e-3, density=200.0))
    with pytest.raises(StageError, match="loose coupling diverged at step") as error:
        run_pipeline(case, tmp_path, stages=["fsi"], quiet=True)
    folder = tmp_path / "spar" / "fsi"
    assert (folder / "iterations.csv").is_file() and not (folder / "summary.json").exists()
    rows = (folder / "iterations.csv").read_text().split()
    assert rows[0] == "step,iterations,residual"
    assert all(row.endswith(",1,nan") for row in rows[1:])  # one solve a step, no residual: loose does not iterate
    assert f"at step {rows[-1].split(',')[0]} " in str(error.value)  # the failing step is the file's last row
    # the report names the failure, not "not computed" (a user's trial), and a rerun says nothing of a damaged result
    from fsi.report import load_results, report_text

    found = load_results(case, tmp_path)
    assert found.failed["fsi"] == str(error.value)
    assert f"fsi: FAILED in its last run: {error.value}" in report_text(found)
    from fsi.stages import StageResult

    assert StageResult.inspect("fsi", folder) == (None, None)


@pytest.mark.slow
def test_flexible_trim_derivatives_stability_and_sweep(tmp_path):
    """With structure.model = "beam" the trim and derivatives stages fly coupled runs (the same FlightJob
    through the executor) and stability and sweep follow: the flexible wing trims with |X| below the
    tolerance, its derivatives come from coupled perturbed runs whose forces differ from the rigid wing's."""
    d = spar_wing_case()
    d["drag"] = {"enabled": True, "body_drag_area": 2e-3}  # thrust = drag near 7.5 m/s
    d["trim"] = {"unknowns": ["velocity"], "velocity_bounds": [3.0, 12.0], "scan_points": 4, "force_tolerance": 1e-4}
    d["derivatives"] = {"velocity_steps": [-0.5, 0.5], "alpha_steps_deg": [-1.0, 1.0]}
    d["stability"] = {"cg_sweep": {"start": -0.05, "stop": 0.02, "count": 50}}
    flexible = parse_case(d)
    run_pipeline(flexible, tmp_path, stages=["sweep", "stability"], quiet=True)
    trim = json.loads((tmp_path / "spar" / "trim" / "summary.json").read_text())
    derivatives = json.loads((tmp_path / "spar" / "derivatives" / "summary.json").read_text())
    assert trim["converged"] and abs(trim["residual"]["X"]) <= 1e-4
    assert derivatives["runs"] == 4 and all(np.isfinite(derivatives[k]) for k in ("Xu", "Zw", "Mw"))
    assert (tmp_path / "spar" / "stability" / "summary.json").is_file()
    assert (tmp_path / "spar" / "sweep" / "summary.json").is_file()
    d["structure"]["model"] = "rigid"
    rigid = parse_case(d)
    run_pipeline(rigid, tmp_path / "rigid", stages=["trim"], quiet=True)
    rigid_trim = json.loads((tmp_path / "rigid" / "spar" / "trim" / "summary.json").read_text())
    assert abs(rigid_trim["velocity"] - trim["velocity"]) > 1e-3


def test_the_bundled_flexible_case_runs_its_fsi_stage(tmp_path):
    """cases/flexible-bird-wing.toml (the bird wing on its carbon-rod skeleton) couples: two cycles of its fsi
    stage converge every step (at most 30 sub-iterations, the case's limit; measured 4 on average) and the
    membrane wing deflects by centimetres at the tip (measured 27 mm). Its thin battens turn by far more than a
    linear beam's small rotations (measured 73 deg at the tip batten's end, 72 of them torsion about the batten's
    own axis) and the stage says so."""
    import tomllib

    from casedata import CASES

    data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    data["aero"]["cycles"] = 2
    case = parse_case(data, CASES / "flexible-bird-wing.toml")
    run_pipeline(case, tmp_path, stages=["fsi"], quiet=True)
    summary = json.loads((tmp_path / "flexible-bird-wing" / "fsi" / "summary.json").read_text())
    assert summary["mean_iterations"] < 8
    assert 0.01 < summary["tip_deflection_amplitude"] < 0.06
    assert summary["max_rotation_deg"] > 15.0 and summary["max_rotation_torsion_deg"] > 0.5 * summary["max_rotation_deg"]
    assert any("small-rotation range" in w and "neighbouring panels" in w for w in summary["warnings"])
    # the torsion is the nodal links': a film skin twists no rod (a trial: its first mode and lift halved by it)
    assert any('links = \"projected\"' in w for w in summary["warnings"]) and case.coupling.links == "nodal"
    assert 30.0 < summary["max_crease_deg"] < 90.0  # measured 81 over the case's three cycles
