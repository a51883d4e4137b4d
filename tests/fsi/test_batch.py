"""`fsi batch` (fsi/batch.py, fsi/case/batch.py): many cases and the sweeps they declare, one results folder each,
and the table of their key results (issue 13)."""

from __future__ import annotations

import csv
import json

import tomli_w

from casedata import MINIMAL_CASE
from fsi.batch import COLUMNS, table_row
from fsi.cli import main


def _write(tmp_path, name, **sections):
    data = {**MINIMAL_CASE, "case": {"name": name}, **sections}
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def test_two_cases_and_a_three_value_sweep_make_five_folders_and_the_table(tmp_path, capsys):
    one, two = _write(tmp_path, "one"), _write(tmp_path, "two")
    swept = _write(tmp_path, "sw", batch={"vary": {"flight.velocity": [4.0, 6.0, 8.0]}})
    out = tmp_path / "out"
    status = main(["batch", str(one), str(two), str(swept), "--stages", "geometry", "--out", str(out), "--workers",
                   "2"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    names = ["one", "two", "sw--velocity-4", "sw--velocity-6", "sw--velocity-8"]
    for name in names:
        assert (out / name / "geometry" / "summary.json").is_file()
        assert f"{name}: done" in captured.out
    resolved = (out / "sw--velocity-6" / "case.toml").read_text()
    assert "velocity = 6.0" in resolved
    with open(out / "batch.csv", newline="") as table:
        rows = list(csv.DictReader(table))
    assert [r["case"] for r in rows] == names and all(r["state"] == "done" for r in rows)
    assert (out / "batch.md").read_text().startswith("# fsi batch results")
    assert "5/5 cases done (0 failed)" in captured.err


def test_zip_pairs_the_values_and_list_entries_are_reached_by_index(tmp_path, capsys):
    swept = _write(tmp_path, "z", batch={"vary": {"flight.velocity": [4.0, 5.0], "wing.spanwise_panels": [4, 6]},
                                         "zip": True})
    assert main(["check", str(swept)]) == 0
    out = capsys.readouterr().out
    assert "declares a sweep of 2 cases (fsi batch): z--velocity-4--spanwise_panels-4, z--velocity-5--spanwise_panels-6" \
        in out
    assert f"# fsi batch {swept} runs the stages of each case: " in out  # fsi run refuses it (a user's trial was told)
    # an entry's index keeps its list's name, a minus sign reads m (two keys named "0", and "0--0.03" read as the
    # name's separator: a user's trial), and a key that takes a list takes a list
    placed = {"vehicle": {**MINIMAL_CASE["vehicle"], "cg": [-0.02, 0.0, 0.0]},
              "wing": {**MINIMAL_CASE["wing"], "root_position": [0.0, 0.0, 0.0]}}
    vary = {"vehicle.cg.0": [-0.03, -0.02], "wing.root_position.0": [0.0, 0.01]}
    indexed = _write(tmp_path, "i", batch={"vary": vary}, **placed)
    assert main(["check", str(indexed)]) == 0
    assert ("i--cg.0-m0.03--root_position.0-0, i--cg.0-m0.03--root_position.0-0.01, i--cg.0-m0.02--root_position.0-0, "
            "i--cg.0-m0.02--root_position.0-0.01") in capsys.readouterr().out
    listed = _write(tmp_path, "l", batch={"vary": {"vehicle.cg": [[-0.01, 0.0, 0.002], [-0.02, 0.0, 0.0]]}})
    assert main(["check", str(listed)]) == 0
    assert "l--cg-m0.01_0_0.002, l--cg-m0.02_0_0" in capsys.readouterr().out


def test_a_bad_key_path_of_a_sweep_is_refused_naming_it(tmp_path, capsys):
    for vary, expected in (({"flight.velocty": [4.0]}, "batch.vary, case bad--velocty-4: flight.velocty: unknown key"),
                           ({"flight.velocity": [4.0, -6.0]}, "batch.vary, case bad--velocity-m6: flight.velocity: "
                                                              "Input should be greater than or equal to 0"),
                           ({"structure.rods.2.section.diameter": [0.002]}, "'structure.rods.2.section.diameter': the case has no structure.rods"),
                           ({"flight.velocity": []}, "give at least one value"),
                           ({"run.workers": [2]}, "outside [case], [run] and [batch]")):
        path = _write(tmp_path, "bad", batch={"vary": vary})
        status = main(["batch", str(path), "--out", str(tmp_path / "out")])
        err = capsys.readouterr().err
        assert status == 2 and expected in err, err
        assert not (tmp_path / "out").exists()  # nothing ran, nothing written
    # a problem of the file's own keys is not blamed on the sweep (a review)
    path = _write(tmp_path, "own", flight={"velocity": -3.0}, batch={"vary": {"kinematics.frequency_hz": [4.0]}})
    assert main(["batch", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "own.toml: flight.velocity: Input should be greater than or equal to 0" in err and "batch.vary" not in err


def test_fsi_run_refuses_a_sweep_and_a_foreign_table_is_not_overwritten(tmp_path, capsys):
    swept = _write(tmp_path, "sw", batch={"vary": {"flight.velocity": [4.0, 6.0]}})
    assert main(["run", str(swept), "--out", str(tmp_path / "o")]) == 2
    assert "run it with `fsi batch`" in capsys.readouterr().err
    out = tmp_path / "mine"
    out.mkdir()
    (out / "batch.csv").write_text("my,own,data\n")
    assert main(["batch", str(_write(tmp_path, "one")), "--stages", "geometry", "--out", str(out)]) == 2
    assert "was not written by fsi batch" in capsys.readouterr().err
    assert (out / "batch.csv").read_text() == "my,own,data\n" and not (out / "one").exists()
    # a table fsi batch wrote and the user edited since (notes added under its title): not overwritten either (its
    # first line alone had been judged, and the notes were lost); the unedited tables are rewritten as before
    (out / "batch.csv").unlink()
    assert main(["batch", str(_write(tmp_path, "one")), "--stages", "geometry", "--out", str(out), "-q"]) == 0
    assert main(["batch", str(_write(tmp_path, "one")), "--stages", "geometry", "--out", str(out), "-q"]) == 0
    with open(out / "batch.md", "a") as handle:
        handle.write("\nmy notes on the batch\n")
    capsys.readouterr()
    assert main(["batch", str(_write(tmp_path, "one")), "--stages", "geometry", "--out", str(out)]) == 2
    assert "was not written by fsi batch, or was changed since" in capsys.readouterr().err
    assert (out / "batch.md").read_text().endswith("my notes on the batch\n")


def test_the_table_row_reads_every_stage_summary(tmp_path):
    folder = tmp_path / "c"
    figures = {"trim": {"velocity": 7.5, "angle_of_attack_deg": 4.0, "mass": 0.05, "tail_moment": -0.001},
               "derivatives": {"Xu": -0.1, "Xw": 0.2, "Zu": -0.3, "Zw": -1.5, "Mu": 0.01, "Mw": -0.02},
               "stability": {"eigenvalues": [[-1.0, 2.0], [-1.0, -2.0], [0.5, 0.0]], "stable": False},
               "sweep": {"critical": [-0.021], "parameter": "cg_x", "unit": "m"},
               # the cycle means at the case's flight point: a newcomer's aero-only sweep had a table of blanks
               "aero": {"lift": 0.241, "thrust": 0.824}, "fsi": {"lift": 0.669, "thrust": -0.0786}}
    for stage, summary in figures.items():
        (folder / stage).mkdir(parents=True)
        (folder / stage / "summary.json").write_text(json.dumps(summary))
    row = table_row("c", folder, "done")
    assert set(row) == set(COLUMNS)
    assert (row["velocity_m_s"], row["mass_kg"], row["Zw"], row["stable"]) == ("7.5", "0.05", "-1.5", "no")
    assert row["eigenvalues_1_s"] == "-1.0+2.0j -1.0-2.0j 0.5+0.0j" and row["critical_cg"] == "-0.021"
    assert row["critical_cg_measure"] == "cg_x m"
    assert (row["aero_lift_N"], row["aero_thrust_N"], row["fsi_lift_N"], row["fsi_thrust_N"]) == (
        "0.241", "0.824", "0.669", "-0.0786")
    # batch.csv keeps every digit of the summaries (read back exactly: a user's trial lost them to 6 digits, and the
    # eigenvalues to 4), batch.md shows 6
    (folder / "stability" / "summary.json").write_text(json.dumps({"eigenvalues": [[-0.123456789012345, 1 / 3]]}))
    (folder / "trim" / "summary.json").write_text(json.dumps({"velocity": 9.194123456789012}))
    row = table_row("c", folder, "done")
    assert float(row["velocity_m_s"]) == 9.194123456789012
    assert complex(row["eigenvalues_1_s"]) == complex(-0.123456789012345, 1 / 3)
    from fsi.batch import _complex

    assert complex(_complex(-1.0, -0.0)) == complex(-1.0, -0.0) and _complex(-1.0, -0.0) == "-1.0-0.0j"
    from fsi.batch import _markdown

    assert "| 9.19412 |" in _markdown([row]) and "-0.123457+0.333333j" in _markdown([row])
    assert table_row("none", tmp_path / "missing", "failed: x")["velocity_m_s"] == ""


def test_an_entry_of_an_array_of_tables_is_set_by_its_index():
    from fsi.case.batch import expand

    data = {"case": {"name": "rods"}, "structure": {"rods": [{"section": {"diameter": 0.001}}, {"section": {}}]},
            "batch": {"vary": {"structure.rods.1.section.diameter": [0.0015, 0.002]}}}
    cases = expand(data, "rods.toml")
    assert [name for name, _ in cases] == ["rods--diameter-0.0015", "rods--diameter-0.002"]
    assert [c["structure"]["rods"][1]["section"]["diameter"] for _, c in cases] == [0.0015, 0.002]
    assert all(c["structure"]["rods"][0]["section"]["diameter"] == 0.001 and "batch" not in c for _, c in cases)
    assert data["structure"]["rods"][1]["section"] == {}  # the file's own data untouched
    # written as the case's messages write it, rods[1] (a user's trial): the same cases
    bracketed = dict(data, batch={"vary": {"structure.rods[1].section.diameter": [0.0015, 0.002]}})
    assert expand(bracketed, "rods.toml") == cases


def test_the_jobs_of_several_cases_are_pooled_on_the_workers(tmp_path, capsys, monkeypatch):
    """Two cases on two workers: their aero stages are in flight on the executor at the same time (each case's
    pipeline in its own thread, its single-run stages as jobs), the results equal `fsi run`'s bit for bit, and the
    progress counts jobs and gives the time left once the first run is in."""
    import threading
    import time

    from fsi.batch_progress import CaseRuns

    spans, real = [], CaseRuns.outcomes

    def recorded(self, func, items):
        start = time.monotonic()
        yield from real(self, func, items)
        spans.append((self.name, self.stage, start, time.monotonic(), threading.current_thread().name))

    monkeypatch.setattr(CaseRuns, "outcomes", recorded)
    paths = [_write(tmp_path, name, flight={"velocity": v, "angle_of_attack_deg": 4.0})
             for name, v in (("one", 5.0), ("two", 6.0))]
    out = tmp_path / "o"
    status = main(["batch", *map(str, paths), "--stages", "aero", "--out", str(out), "--workers", "2"])
    err = capsys.readouterr().err
    assert status == 0, err
    aero = {name: (start, end, thread) for name, stage, start, end, thread in spans if stage == "aero"}
    assert set(aero) == {"one", "two"} and aero["one"][2] != aero["two"][2]  # one thread per case
    assert max(aero["one"][0], aero["two"][0]) < min(aero["one"][1], aero["two"][1])  # both in flight at once
    assert "2/2 cases done (0 failed), 4 jobs done (0 failed)" in err  # geometry and aero of each
    assert "time left: known after the first run" in err and " s left" in err
    assert "2/2 cases done" in err.splitlines()[-1] and err.splitlines()[-1].endswith("finished")  # not "time left"
    monkeypatch.setattr(CaseRuns, "outcomes", real)
    assert main(["run", str(paths[1]), "--stages", "aero", "--out", str(tmp_path / "single"), "-q"]) == 0
    batch, single = (json.loads((folder / "two" / "aero" / "summary.json").read_text()) for folder in (out, tmp_path / "single"))
    assert batch["mean"] == single["mean"] and batch["cycle_change"] == single["cycle_change"]


def test_the_time_left_is_the_jobs_measured_speed_times_the_estimated_work_left():
    """fsi.batch_progress: t_left = (measured / estimated seconds of the finished jobs) x (estimated seconds of the
    stages not ended, at least their jobs in flight) / workers, on a clock of its own."""
    from fsi.batch_progress import BatchProgress
    from fsi.case import parse_case

    cases = {name: parse_case({**MINIMAL_CASE, "case": {"name": name}}, f"{name}.toml") for name in ("a", "b")}
    now = [0.0]
    progress = BatchProgress(cases, ["aero"], workers=2, quiet=True, clock=lambda: now[0])
    estimate = progress.estimates["a"]["aero"]
    assert estimate > 0.0 and progress.estimates["b"] == {"aero": estimate}  # geometry flies no run: not estimated
    assert progress.seconds_left() is None  # nothing measured yet
    progress.jobs_submitted("a", "aero", 1, estimate)
    progress.job_done("a", estimate, 3.0 * estimate, "aero")  # three times slower than estimated
    assert progress.seconds_left() == 3.0 * estimate / 2  # b's aero left, on two workers
    progress.jobs_submitted("b", "aero", 4, estimate)  # more runs than estimated in flight: they count
    assert abs(progress.seconds_left() - 3.0 * 4 * estimate / 2) < 1e-12
    progress.stage_ended("b", "aero")
    assert progress.seconds_left() == 0.0
    progress.case_done("a", "failed: x")
    assert progress.line(10.0).startswith("[batch] 1/2 cases done (1 failed), 1 jobs done (0 failed), 10 s elapsed")


def test_a_batch_flies_every_trim_run_on_the_workers_and_matches_fsi_run(tmp_path, capsys):
    """Two trimmed cases (tests/fsi/test_cluster.py's quick wing) on two workers: every run of the trim, its search
    steps too, goes through the job store to the workers (one stored job per evaluation), and the trim and the
    derivatives are the same bits as `fsi run`'s (serial, search steps in its own process)."""
    import os

    from test_cluster import _case_file

    paths = [_case_file(tmp_path, name) for name in ("t1", "t2")]
    out = tmp_path / "o"
    assert main(["batch", *map(str, paths), "--stages", "derivatives", "--out", str(out), "--workers", "2", "-q"]) == 0
    assert main(["run", str(paths[0]), "--stages", "derivatives", "--out", str(tmp_path / "single"), "-q"]) == 0
    capsys.readouterr()
    for name in ("t1", "t2"):
        trim = json.loads((out / name / "trim" / "summary.json").read_text())
        derivatives = json.loads((out / name / "derivatives" / "summary.json").read_text())
        stored = len(os.listdir(out / name / "jobs"))
        assert stored == len(trim["evaluations"]) + len(derivatives["samples"]) - 1, stored  # the trim point is reused
    single = {stage: json.loads((tmp_path / "single" / "t1" / stage / "summary.json").read_text())
              for stage in ("trim", "derivatives")}
    batch = {stage: json.loads((out / "t1" / stage / "summary.json").read_text()) for stage in ("trim", "derivatives")}
    assert batch["trim"]["velocity"] == single["trim"]["velocity"]
    assert all(batch["derivatives"][k] == single["derivatives"][k] for k in ("Xu", "Xw", "Zu", "Zw", "Mu", "Mw"))


def test_a_batch_without_workers_takes_the_first_cases_run_workers(tmp_path, capsys, monkeypatch):
    """DESIGN.md §4: [run] workers is a case's worker count; `fsi batch` without --workers takes the first case's (as
    it takes the first case's [run.cluster]: one pool serves every case), --workers overrides it."""
    import fsi.executor

    made = []
    real = fsi.executor.make_executor
    monkeypatch.setattr(fsi.executor, "make_executor", lambda workers, *a, **k: (made.append(workers),
                                                                               real(workers, *a, **k))[1])
    one = _write(tmp_path, "one", run={"workers": 2})
    two = _write(tmp_path, "two", run={"workers": 1})
    out = tmp_path / "out"
    assert main(["batch", str(one), str(two), "--stages", "geometry", "--out", str(out)]) == 0, capsys.readouterr().err
    assert main(["batch", str(one), str(two), "--stages", "geometry", "--out", str(out), "--workers", "1"]) == 0
    assert made == [2, 1]


def test_a_stage_not_up_to_date_is_left_blank_in_the_table(tmp_path, capsys):
    """The table shows only figures that are up to date with the case: a batch that runs the trim alone after the
    trim's inputs changed leaves the stored derivatives, stability and sweep (of the old trim) blank and names them in
    the state (they were shown beside the new trim, state "done": found in a review); fresh figures are shown."""
    d = json.loads(json.dumps({**MINIMAL_CASE, "case": {"name": "st"}}))
    d["aero"] = {"steps_per_cycle": 16, "cycles": 1, "wake": "prescribed"}
    d["trim"] = {"velocity_bounds": [0.5, 30.0]}
    d["derivatives"] = {"velocity_steps": [-0.5, 0.5], "alpha_steps_deg": [-1.0, 1.0]}
    path = tmp_path / "st.toml"
    path.write_text(tomli_w.dumps(d))
    out = tmp_path / "out"
    assert main(["batch", str(path), "--stages", "derivatives", "--out", str(out), "-q"]) == 0
    with open(out / "batch.csv", newline="") as table:
        first = list(csv.DictReader(table))[0]
    assert first["Xu"] != "" and first["state"] == "done"
    d["trim"]["velocity_bounds"] = [0.5, 29.0]  # a trim input: the stored derivatives are now of another trim
    path.write_text(tomli_w.dumps(d))
    assert main(["batch", str(path), "--stages", "trim", "--out", str(out), "-q"]) == 0
    with open(out / "batch.csv", newline="") as table:
        row = list(csv.DictReader(table))[0]
    assert row["velocity_m_s"] != "" and row["Xu"] == ""
    assert row["state"] == "done (not up to date, left blank: derivatives)"
    capsys.readouterr()


def test_a_second_batch_on_a_folder_in_use_is_refused(tmp_path, capsys):
    """Two batches on one --out shared out its cases, failed each other's as "in use" and left a table of both (a
    user's trial): while one batch holds the folder (its lock), another is refused at once, naming it, and runs
    nothing."""
    from fsi.batch import BATCH_LOCK
    from fsi.store import folder_lock

    out = tmp_path / "out"
    with folder_lock(out, wait=False, name=BATCH_LOCK):  # the first batch, still running
        assert main(["batch", str(_write(tmp_path, "one")), "--stages", "geometry", "--out", str(out)]) == 2
        assert f"{out} is in use by another fsi batch" in capsys.readouterr().err
        assert not (out / "one").exists() and not (out / "batch.csv").exists()
    assert main(["batch", str(_write(tmp_path, "one")), "--stages", "geometry", "--out", str(out), "-q"]) == 0


def test_fsi_report_of_a_sweep_file_reports_its_cases(tmp_path, capsys):
    """fsi report on the case file that declares a sweep reports the cases fsi batch made of it (it said "no results
    of case 'sw'": a user's trial)."""
    swept = _write(tmp_path, "sw", batch={"vary": {"flight.velocity": [4.0, 6.0]}})
    out = tmp_path / "out"
    assert main(["batch", str(swept), "--stages", "geometry", "--out", str(out), "-q"]) == 0
    capsys.readouterr()
    assert main(["report", str(swept), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "case sw--velocity-4" in text and "case sw--velocity-6" in text


def test_a_batch_into_the_cases_own_results_folder_notes_nothing_of_it(tmp_path, capsys, monkeypatch):
    """fsi batch without --out writes into each case's [run] output_directory, made absolute for the workers: its
    notes are taken from the case files as written (a review found every batch noting its default 'results' as "outside
    the working folder"), and a swept value's note names its case."""
    monkeypatch.chdir(tmp_path)
    swept = _write(tmp_path, "sw", batch={"vary": {"kinematics.flap_amplitude_deg": [30.0, 0.5]}})
    assert main(["batch", str(swept), "--stages", "geometry"]) == 0
    err = capsys.readouterr().err
    assert "lies outside the working folder" not in err
    assert "(case sw--flap_amplitude_deg-0.5)" in err and "flap_amplitude_deg = 0.5 deg" in err
    assert (tmp_path / "results" / "sw--flap_amplitude_deg-0.5" / "geometry" / "summary.json").is_file()
