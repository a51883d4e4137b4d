"""The `fsi` command: console script, check/run/batch/report, exit statuses."""

from __future__ import annotations

import shutil
import subprocess
import sys

import tomli_w

from casedata import CASES, MINIMAL_CASE
from fsi.cli import main


def test_console_script_check_prints_the_resolved_case():
    exe = shutil.which("fsi") or None
    cmd = [exe] if exe else [sys.executable, "-m", "fsi.cli"]
    done = subprocess.run([*cmd, "check", str(CASES / "bird-wing.toml")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "[aero]" in done.stdout and "steps_per_cycle" in done.stdout  # defaults filled in


def test_console_script_user_error_is_one_clear_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[case]\nname = 'x'\n")
    # python -m fsi (fsi/__main__.py), as the console script
    done = subprocess.run([sys.executable, "-m", "fsi", "run", str(bad), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and "flight: missing required value" in done.stderr


def _case_file(tmp_path, name):
    data = {**MINIMAL_CASE, "case": {"name": name}}
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def test_batch_runs_each_case_into_its_own_folder(tmp_path, capsys):
    paths = [_case_file(tmp_path, n) for n in ("one", "two")]
    out = tmp_path / "out"
    status = main(["batch", *map(str, paths), "--stages", "geometry", "--out", str(out), "--quiet"])
    assert status == 0, capsys.readouterr().err
    assert (out / "one" / "geometry" / "summary.json").is_file()
    assert (out / "two" / "geometry" / "summary.json").is_file()


def test_batch_refuses_cases_sharing_a_name(tmp_path, capsys):
    path = _case_file(tmp_path, "same")
    copy = tmp_path / "copy.toml"
    copy.write_text(path.read_text())
    status = main(["batch", str(path), str(copy), "--out", str(tmp_path / "out")])
    assert status == 2 and "share the name" in capsys.readouterr().err


def test_report_lists_computed_and_missing_stages(tmp_path, capsys):
    path = _case_file(tmp_path, "rep")
    out = tmp_path / "out"
    assert main(["geometry", str(path), "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["report", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "geometry: up to date" in text and "wing_area" in text
    assert " m^2" in text  # figures with their units


def test_report_speaks_no_python():
    """fsi report writes yes/no and none, not Python's True/False/None, and names the units of a mapping's
    members (issue 12)."""
    from fsi.report import _fmt

    assert _fmt(True) == "yes" and _fmt(False) == "no" and _fmt(None) == "none"
    assert _fmt({"X": 0.5, "M": None}) == "X = 0.5 N, M = none"


def test_check_names_the_stages_run_will_run_and_refuses_what_run_refuses(tmp_path, capsys):
    """`fsi check` prints the stages `fsi run` runs, and refuses a [run] stages that does not apply (as `fsi run`
    does), with the stage and what it needs; a stage asked for whose prerequisite does not apply names both."""
    from fsi.cli import main

    assert main(["check", str(CASES / "given-derivatives.toml")]) == 0
    out = capsys.readouterr().out
    assert "runs the stages: geometry, trim, derivatives, stability, sweep" in out  # no aero: no runs at all
    import tomllib

    import tomli_w

    data = tomllib.loads((CASES / "bird-wing.toml").read_text())
    data["run"]["stages"] = ["fsi"]
    path = tmp_path / "beamless.toml"
    path.write_text(tomli_w.dumps(data))
    status = main(["check", str(path)])
    err = capsys.readouterr().err
    assert status == 2 and "stage 'fsi' does not apply" in err
    assert main(["stability", str(CASES / "bird-wing.toml"), "--out", str(tmp_path / "out")]) == 2
    assert "stage 'stability' needs stage 'trim', which does not apply" in capsys.readouterr().err
    # a trim speed of 0 (hover) without a reference speed: the derivatives stage would refuse it after the trim;
    # check refuses it before any runs (found in a user's trial)
    data = tomllib.loads((CASES / "given-derivatives.toml").read_text())
    data["flight"]["velocity"] = 0.0
    path = tmp_path / "hover.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["check", str(path)]) == 2
    assert "derivatives.reference_speed: needed when the trim speed is 0" in capsys.readouterr().err
    data["derivatives"]["reference_speed"] = 3.0
    path.write_text(tomli_w.dumps(data))
    assert main(["check", str(path)]) == 0


def test_every_command_takes_the_verbose_flag_its_internal_error_names():
    """An internal error says "run with -v for the traceback" (fsi.cli._internal_error) whatever the command: each
    one must accept -v (fsi check did not)."""
    from fsi.cli import build_parser

    parser = build_parser()
    commands = next(a for a in parser._actions if a.dest == "command").choices
    for command in commands:
        args = parser.parse_args([command, "-v", "case.toml"])
        assert args.verbose, command


def test_stages_naming_no_stage_is_refused(tmp_path, capsys):
    """`--stages ,,,` ran nothing and exited 0 (a hostile-file trial): it names no stage, exit 2."""
    path = _case_file(tmp_path, "nothing")
    assert main(["run", str(path), "--stages", ",,,", "--out", str(tmp_path / "out")]) == 2
    assert "--stages ',,,' names no stage" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_run_of_some_stages_brings_an_existing_report_up_to_date(tmp_path, capsys):
    """fsi run --stages rewrites the case's report where it has one (a user's trial: after `--stages stability` with
    a changed pitch inertia the report still showed the eigenvalues from before, without a word); without a report
    it writes none, as before."""
    import tomllib

    data = tomllib.loads((CASES / "given-derivatives.toml").read_text())
    path = tmp_path / "given.toml"
    path.write_text(tomli_w.dumps(data))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--stages", "stability"]) == 0
    assert "report " not in capsys.readouterr().out  # none made: the pipeline was not run whole
    assert main(["run", str(path), "--out", str(out)]) == 0
    report = out / data["case"]["name"] / "report" / "report.md"
    before = report.read_text()
    assert "m = 279 g, Iy = 0.001 kg m^2" in before  # the condition the eigen-analysis took, beside its eigenvalues
    capsys.readouterr()
    data["vehicle"]["pitch_inertia"] = 2.0 * data["vehicle"]["pitch_inertia"]
    path.write_text(tomli_w.dumps(data))
    assert main(["run", str(path), "--out", str(out), "--stages", "stability"]) == 0
    assert "report       written" in capsys.readouterr().out
    assert report.read_text() != before
