"""The results store as a cache: unchanged stages are not recomputed, a changed key
recomputes exactly the stages that read it (and those downstream), --force
recomputes, a second run on a locked folder waits or is refused."""

from __future__ import annotations

import json

import pytest

from fsi.case import parse_case
from fsi.errors import UserError
from fsi.pipeline import run_pipeline
from fsi.store import folder_lock

GEOMETRY_CASE = {
    "case": {"name": "cache"},
    "flight": {"velocity": 5.0},
    "vehicle": {"mass": 0.05, "pitch_inertia": 1e-4},
    "wing": {"planform": "quarter-ellipse", "semi_span": 0.2, "root_chord": 0.1, "chordwise_panels": 3, "spanwise_panels": 6},
    "kinematics": {"frequency_hz": 10.0, "flap_amplitude_deg": 30.0},
    "aero": {"steps_per_cycle": 12, "cycles": 2},  # a quick aero stage: this tests the cache, not the physics
    "structure": {
        "skin_areal_density": 0.03,
        "damping": 0.01,
        "rods": [{"name": "spar", "points": [[0, 0, 0], [0, 0.2, 0]], "elements": 4, "section": {"diameter": 0.002}, "material": {"E": 1.2e11, "G": 5e9, "density": 1600}}],
    },
}


def computed(outcomes) -> set[str]:
    return {o.name for o in outcomes if o.computed}


def test_second_run_recomputes_nothing_and_force_recomputes(tmp_path):
    case = parse_case(GEOMETRY_CASE)
    first = run_pipeline(case, tmp_path, stages=["geometry"], quiet=True)
    assert computed(first) == {"geometry"}
    stamp = (tmp_path / "cache" / "geometry" / "summary.json").stat().st_mtime_ns
    again = run_pipeline(case, tmp_path, stages=["geometry"], quiet=True)
    assert computed(again) == set()
    assert (tmp_path / "cache" / "geometry" / "summary.json").stat().st_mtime_ns == stamp
    forced = run_pipeline(case, tmp_path, stages=["geometry"], force=True, quiet=True)
    assert computed(forced) == {"geometry"}


@pytest.mark.parametrize(
    "dotted, value, recomputed",
    [
        # skin mass: the skeleton changes, the lattice does not, so aero is kept
        ("structure.skin_areal_density", 0.05, {"geometry"}),
        ("structure.damping", 0.05, set()),  # read by the beam stages only (this case is rigid)
        ("wing.spanwise_panels", 8, {"geometry", "aero"}),
        ("flight.velocity", 6.0, {"aero"}),
    ],
)
def test_changing_a_key_recomputes_only_the_stages_that_read_it(tmp_path, dotted, value, recomputed):
    case = parse_case(GEOMETRY_CASE)
    first = run_pipeline(case, tmp_path, quiet=True)
    assert [o.name for o in first] == ["geometry", "aero"]
    section, key = dotted.split(".")
    data = json.loads(json.dumps(GEOMETRY_CASE))
    data[section][key] = value
    changed = run_pipeline(parse_case(data), tmp_path, quiet=True)
    assert computed(changed) == recomputed


def test_summary_carries_hash_version_and_wall_time(tmp_path):
    run_pipeline(parse_case(GEOMETRY_CASE), tmp_path, stages=["geometry"], quiet=True)
    summary = json.loads((tmp_path / "cache" / "geometry" / "summary.json").read_text())
    assert {"inputs_hash", "version", "wall_time_s"} <= summary.keys()
    assert (tmp_path / "cache" / "case.toml").is_file()


def test_locked_folder_is_refused_without_waiting(tmp_path):
    case = parse_case(GEOMETRY_CASE)
    with folder_lock(tmp_path / "cache"):
        with pytest.raises(UserError, match="in use by another run"):
            run_pipeline(case, tmp_path, stages=["geometry"], quiet=True, wait_for_lock=False)


def test_a_run_waiting_for_a_locked_folder_says_so(tmp_path, capsys):
    """A second run on a folder in use waits for the first, and says so at once (it waited 23 s without a word in a
    user's trial), then runs."""
    import threading

    case = parse_case(GEOMETRY_CASE)
    held, release = threading.Event(), threading.Event()

    def first_run():
        with folder_lock(tmp_path / "cache"):
            held.set()
            release.wait(30)

    holder = threading.Thread(target=first_run, daemon=True)
    holder.start()
    held.wait(30)
    timer = threading.Timer(1.0, release.set)
    timer.start()
    outcomes = run_pipeline(case, tmp_path, stages=["geometry"])
    holder.join(30)
    assert "is in use by another run: waiting for it" in capsys.readouterr().err
    assert [o.name for o in outcomes] == ["geometry"]


def test_unknown_stage_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="unknown or unavailable stage"):
        run_pipeline(parse_case(GEOMETRY_CASE), tmp_path, stages=["nonsense"], quiet=True)


def test_run_stages_key_chooses_what_fsi_run_runs(tmp_path):
    data = json.loads(json.dumps(GEOMETRY_CASE))
    data["run"] = {"stages": ["geometry"]}
    outcomes = run_pipeline(parse_case(data), tmp_path, quiet=True)
    assert [o.name for o in outcomes] == ["geometry"]


def test_a_non_finite_result_leaves_nothing_of_the_stage(tmp_path, monkeypatch):
    """Issue 12: "non-finite result; nothing was written" was false when the stage had written its files before
    the summary: the stage's folder is removed with the refused result."""
    import dataclasses

    import numpy as np

    from fsi.errors import StageError
    from fsi.stages import REGISTRY

    def nan_result(ctx):
        np.save(ctx.dir / "partial.npy", np.zeros(3))
        return {"value": float("nan")}

    REGISTRY["geometry"]  # loaded, then replaced for this test
    monkeypatch.setitem(REGISTRY._stages, "geometry", dataclasses.replace(REGISTRY["geometry"], func=nan_result))
    with pytest.raises(StageError, match="non-finite result .*nothing was written"):
        run_pipeline(parse_case(GEOMETRY_CASE), tmp_path, stages=["geometry"], quiet=True)
    assert not (tmp_path / "cache" / "geometry").exists()


@pytest.mark.parametrize("new_complete", [True, False])
def test_a_run_killed_between_the_swaps_renames_is_recovered(tmp_path, new_complete):
    """fsi.store.install_stage_folder puts a computed stage in place by two renames (old aside, new in); a run killed
    between them leaves both beside the stage's place, and the next run puts back the new result when its summary was
    written, else the old one (DESIGN.md §6: the old result or the new one)."""
    from fsi.store import STAGE_MARKER, fresh_stage_folder, install_stage_folder, recover_stage_folder

    stage = tmp_path / "aero"
    staging = fresh_stage_folder(stage)
    (staging / "summary.json").write_text('{"old": true}')
    install_stage_folder(staging, stage)
    assert (stage / "summary.json").read_text() == '{"old": true}' and not staging.exists()

    staging = fresh_stage_folder(stage)
    assert (stage / "summary.json").is_file()  # the old result stays while the new one is computed
    if new_complete:
        (staging / "summary.json").write_text('{"old": false}')
    stage.rename(tmp_path / ".aero.old")  # the first rename of install_stage_folder, then killed
    recover_stage_folder(stage)
    assert (stage / STAGE_MARKER).is_file()
    assert json.loads((stage / "summary.json").read_text()) == {"old": not new_complete}
    assert sorted(p.name for p in tmp_path.iterdir()) == (["aero"] if new_complete else [".aero.new", "aero"])


@pytest.mark.parametrize("failure, interrupted, kept", [
    ("SystemError", False, True),  # what a Ctrl-C inside a numba kernel may surface as: the old result stays
    ("StageError", True, True),  # a worker's job failed because Ctrl-C reached it too
    ("StageError", False, False),  # a failed computation: its diagnostics replace the old result
])
def test_a_failed_or_interrupted_recompute_keeps_or_replaces_the_old_result(tmp_path, monkeypatch, failure,
                                                                           interrupted, kept):
    """A stage recomputed with --force writes into its staging folder (fsi.store.fresh_stage_folder). An interruption
    (DESIGN.md §6: the old result or the new one), however it surfaces, and an exception that is not a failed
    computation leave the old result whole; a failed computation (StageError) puts what it wrote, without a summary,
    in its place, so that its diagnostics are where the stage's files go."""
    import dataclasses

    from fsi.errors import StageError
    from fsi.stages import REGISTRY

    case = parse_case(GEOMETRY_CASE)
    run_pipeline(case, tmp_path, stages=["geometry"], quiet=True)
    folder = tmp_path / "cache" / "geometry"
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}

    def failing(ctx):
        (ctx.dir / "partial.txt").write_text("diagnostics\n")
        raise {"SystemError": SystemError, "StageError": StageError}[failure]("stopped")

    REGISTRY["geometry"]  # loaded, then replaced for this test
    monkeypatch.setitem(REGISTRY._stages, "geometry", dataclasses.replace(REGISTRY["geometry"], func=failing))
    with pytest.raises((SystemError, StageError)):
        run_pipeline(case, tmp_path, stages=["geometry"], quiet=True, force=True, interrupted=lambda: interrupted)
    after = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    # an interruption's partial files go (a user's trial found .geometry.new after a Ctrl-C)
    assert (tmp_path / "cache" / ".geometry.new").exists() == (failure == "SystemError")
    if kept:
        assert after == before
    else:
        assert "summary.json" not in after and after["partial.txt"] == b"diagnostics\n"


def test_a_stage_folder_is_deleted_summary_first_and_marker_last(tmp_path, monkeypatch):
    """A run killed while fsi deletes a stage folder must leave neither a summary beside missing files (taken for an
    up-to-date result) nor a folder without its marker (which no later run would delete: fsi deletes only what it
    made)."""
    from pathlib import Path

    from fsi.store import STAGE_MARKER, fresh_stage_folder, install_stage_folder

    stage = tmp_path / "aero"
    staging = fresh_stage_folder(stage)
    for name in ("a.npz", "summary.json", "z.png"):
        (staging / name).write_text(name)
    (staging / "vtk").mkdir()
    (staging / "vtk" / "w.vtu").write_text("w")
    install_stage_folder(staging, stage)
    order = []
    real = Path.unlink
    monkeypatch.setattr(Path, "unlink", lambda self, *a, **k: (order.append(self.name), real(self, *a, **k))[1])
    install_stage_folder(fresh_stage_folder(stage), stage)  # the old result deleted after the swap
    assert order[0] == "summary.json" and order[-1] == STAGE_MARKER
    assert sorted(p.name for p in stage.iterdir()) == [STAGE_MARKER]


def test_a_velocity_step_beyond_the_trim_speed_is_refused_before_the_runs(tmp_path):
    """A step of -25 m/s on a trim at 5.3 m/s flew the wing backwards and ended in the UVLM's divergence message (a
    hostile-file trial): a perturbation of forward flight must be smaller than its speed, refused before any
    perturbed run, naming the key; a zero pitch-rate step is refused with the case as the other zero steps are."""
    data = json.loads(json.dumps(GEOMETRY_CASE))
    data["derivatives"] = {"velocity_steps": [-99.0, 0.5]}
    data["trim"] = {}  # the speed at which thrust = drag, the mass from the lift
    data["drag"] = {"body_drag_area": 0.005}
    with pytest.raises(UserError, match=r"derivatives.velocity_steps \[-99.0\]: a perturbation of the trimmed"):
        run_pipeline(parse_case(data), tmp_path, stages=["derivatives"], quiet=True)
    assert not (tmp_path / "cache" / "derivatives").exists()
    data["derivatives"] = {"pitch_rate_steps": [0.0, 1.0]}
    with pytest.raises(UserError, match=r"pitch_rate_steps: a zero step is the trim point itself"):
        parse_case(data)


@pytest.mark.parametrize("dotted, value, recomputed", [
    ("vehicle.mass", 0.06, {"geometry"}),  # the geometry stage's warning reads it; the skeleton is unchanged
    ("structure.skin_areal_density", 0.05, {"geometry", "modes"}),
])
def test_the_modes_follow_the_skeleton_not_the_geometry_stages_other_inputs(tmp_path, dotted, value, recomputed):
    """The modes stage reads the geometry stage's skeleton.npz alone (its ``uses``): a new vehicle mass recomputed
    the modes before (a contract audit), a new skin still does."""
    data = json.loads(json.dumps(GEOMETRY_CASE))
    data["structure"].update(model="beam", modes=3)
    first = run_pipeline(parse_case(data), tmp_path, stages=["modes"], quiet=True)
    assert computed(first) == {"geometry", "modes"}
    section, key = dotted.split(".")
    data[section][key] = value
    assert computed(run_pipeline(parse_case(data), tmp_path, stages=["modes"], quiet=True)) == recomputed


def test_stages_json_says_which_results_belong_to_the_case_in_case_toml(tmp_path):
    """A run that computes some stages leaves the others' folders as they were: stages.json beside case.toml says
    which results are of that case (a user's script paired a new case.toml with an older aero summary), which are
    not, and which folders a case that no longer has the stage left (a rigid case kept a beam case's modes)."""
    def states():
        data = json.loads((tmp_path / "cache" / "stages.json").read_text())
        assert data["case"] == "case.toml"
        return {name: entry["state"] for name, entry in data["stages"].items()}

    run_pipeline(parse_case(GEOMETRY_CASE), tmp_path, quiet=True)
    assert states() == {"geometry": "up to date", "aero": "up to date"}
    faster = json.loads(json.dumps(GEOMETRY_CASE))
    faster["flight"]["velocity"] = 6.0
    run_pipeline(parse_case(faster), tmp_path, stages=["geometry"], quiet=True)
    assert states() == {"geometry": "up to date", "aero": "stale"}
    beam = json.loads(json.dumps(faster))
    beam["structure"]["model"] = "beam"
    run_pipeline(parse_case(beam), tmp_path, stages=["modes"], quiet=True)
    assert states()["modes"] == "up to date" and states()["fsi"] == "not computed"
    run_pipeline(parse_case(faster), tmp_path, stages=["geometry"], quiet=True)
    assert states() == {"geometry": "up to date", "aero": "stale", "modes": "not applicable"}


def test_a_results_folder_of_another_case_file_of_the_same_name_is_noted(tmp_path, capsys):
    """A newcomer copied a case file, edited it and ran it under the same [case] name: the results of the original
    were replaced with "aero computed" alone. stages.json names the case file its results came from, and a run of
    another file of that name with other keys notes whose results it replaces; a rerun of the same file, or of
    another file with the same keys (a case file moved), says nothing."""
    first, second = tmp_path / "a.toml", tmp_path / "b.toml"
    faster = json.loads(json.dumps(GEOMETRY_CASE))
    faster["flight"]["velocity"] = 6.0
    run_pipeline(parse_case(GEOMETRY_CASE, first), tmp_path, stages=["geometry"])
    assert json.loads((tmp_path / "cache" / "stages.json").read_text())["case_file"] == str(first.resolve())
    capsys.readouterr()
    run_pipeline(parse_case(faster, second), tmp_path, stages=["geometry"])
    err = capsys.readouterr().err
    assert f"holds the results of {first.resolve()}, another case file of the same [case] name" in err, err
    for data, path in ((faster, second), (faster, tmp_path / "moved.toml")):
        run_pipeline(parse_case(data, path), tmp_path, stages=["geometry"])
        assert "holds the results of" not in capsys.readouterr().err


def test_a_full_disk_at_stages_json_leaves_the_runs_own_outcome(tmp_path, monkeypatch, capsys):
    """stages.json that cannot be written (ENOSPC) is a warning: the run's stages are computed and it returns, where
    store.write_json's UserError had replaced its outcome (a review)."""
    import errno
    import os

    real = os.replace

    def full(src, dst, *args, **kwargs):
        if str(dst).endswith("stages.json"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", full)
    outcomes = run_pipeline(parse_case(GEOMETRY_CASE), tmp_path, stages=["geometry"], quiet=True)
    assert computed(outcomes) == {"geometry"}
    assert "stages.json not written" in capsys.readouterr().err
    assert not (tmp_path / "cache" / "stages.json").exists()
