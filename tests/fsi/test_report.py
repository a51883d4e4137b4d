"""`fsi report`'s document (fsi/report_document.py, fsi/report_study.py): the two renderings, the verdicts, the
stale and missing stages, and when `fsi run` writes the report again. The full study's report in a browser:
tests/fsi/test_dove_study.py."""

import base64
import json
import os
import stat

import pytest

from casedata import MINIMAL_CASE
from fsi.case import parse_case
from fsi.report_document import Document, Figure, Heading, Paragraph, Table, to_html, to_markdown
from fsi.report_study import derivative_verdict, num

PNG = base64.b64decode(  # a 1 x 1 PNG
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNkYPhfDwAChwGA60e6kgAAAABJRU5ErkJggg==")


def test_html_is_self_contained_and_escaped_markdown_links_relative(tmp_path):
    fig = tmp_path / "stage" / "plot.png"
    fig.parent.mkdir()
    fig.write_bytes(PNG)
    doc = Document("a <b> & c")
    doc.add(Heading("h"), Paragraph("x < y"), Table(("a|b", "c"), (("1", "<2>"),), "cap"), Figure(fig, "the plot"),
            None)
    html = to_html(doc)
    assert "a &lt;b&gt; &amp; c" in html and "x &lt; y" in html and "&lt;2&gt;" in html
    assert "data:image/png;base64," + base64.b64encode(PNG).decode() in html  # embedded, not linked
    assert "plot.png" not in html
    where = tmp_path / "report"
    where.mkdir()
    md = to_markdown(doc, where)
    assert "![the plot](../stage/plot.png)" in md
    assert "| a\\|b | c |" in md  # a cell's | escaped
    # a case's text is shown as written, never as markup (a hostile-file trial: a description's <script>, <img
    # onerror=...> and ![t](http://127.0.0.1:9/track.png) went verbatim into report.md, the image loaded when viewed)
    hostile = "<script>x</script> ![t](http://127.0.0.1:9/track.png) `code` \\"
    doc = Document("t")
    doc.add(Paragraph(hostile), Table(("a",), ((hostile,),), hostile), Figure(fig, hostile))
    md = to_markdown(doc, where)
    assert "<script>" not in md and "![t]" not in md and "`code`" not in md
    assert "\\<script\\>x\\</script\\> !\\[t\\](http://127.0.0.1:9/track.png) \\`code\\` \\\\" in md
    assert md.count("](../stage/plot.png)") == 1  # the figure's own link stays a link


def test_numbers_never_read_minus_zero_or_nan():
    assert num(-0.0) == "0" and num(float("nan")) == "–" and num(None) == "–" and num(True) == "–"
    assert num(1234.5678) == "1235" and num(1.5e-7, 3) == "1.5e-07"


def test_derivative_verdicts():
    """Linear, curved (symmetric steps keep the slope), not linear, uncertain by the runs' scatter, given."""
    summary = {"fit_r2": {"Xu": 0.9999, "Xw": 0.97, "Zw": 0.9, "Mw": 0.9999},
               "scatter_to_response": {"Xu": 0.01, "Mw": 0.3},
               "warnings": ["Xw: the w-series is curved (R^2 = 0.97 ...)", "Zw: the w-series is not linear"],
               "given": ["Mu"]}
    assert derivative_verdict(summary, "Xu") == "linear"
    assert derivative_verdict(summary, "Xw").startswith("curved")
    assert derivative_verdict(summary, "Zw").startswith("NOT linear")
    assert "uncertain" in derivative_verdict(summary, "Mw")
    assert derivative_verdict(summary, "Mu") == "given in the case"


def _case_file(tmp_path, d):
    import tomli_w

    path = tmp_path / f"{d['case']['name']}.toml"
    path.write_text(tomli_w.dumps(d))
    return path


def test_report_of_a_partial_run_names_what_is_missing_and_stale(tmp_path, capsys):
    """A case with only its geometry computed: the report says the aero stage is not computed; after an edit
    of [wing] the geometry is STALE; fsi run writes the report only when a result changed."""
    from fsi.cli import main

    d = json.loads(json.dumps(MINIMAL_CASE))
    d["case"]["name"] = "partial"
    path = _case_file(tmp_path, d)
    out = tmp_path / "out"
    assert main(["geometry", str(path), "--out", str(out), "-q"]) == 0
    assert main(["report", str(path), "--out", str(out)]) == 0
    md = (out / "partial" / "report" / "report.md").read_text()
    assert "aero stage: partial: not computed" in md and "plan view" in md
    d["wing"]["root_chord"] = 0.09
    path = _case_file(tmp_path, d)
    assert main(["report", str(path), "--out", str(out)]) == 0
    assert "STALE" in (out / "partial" / "report" / "report.md").read_text()
    capsys.readouterr()


def test_the_report_needs_distinct_case_names_and_a_writable_folder(tmp_path, capsys):
    from fsi.cli import main

    d = json.loads(json.dumps(MINIMAL_CASE))
    d["case"]["name"] = "same"
    path = _case_file(tmp_path, d)
    other = tmp_path / "other"
    other.mkdir()
    copy = other / "same.toml"
    copy.write_text(path.read_text())
    assert main(["report", str(path), str(copy), "--out", str(tmp_path / "out")]) == 2
    assert "same [case] name" in capsys.readouterr().err
    assert main(["geometry", str(path), "--out", str(tmp_path / "out"), "-q"]) == 0
    if os.geteuid() == 0:
        pytest.skip("root writes into a read-only folder")
    folder = tmp_path / "out" / "same"
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        assert main(["report", str(path), "--out", str(tmp_path / "out")]) == 2
        assert "cannot write the report" in capsys.readouterr().err
    finally:
        folder.chmod(stat.S_IRWXU)


def test_run_writes_the_report_once_per_change(tmp_path, capsys):
    from fsi.cli import main
    from fsi.report import load_results
    from fsi.report_study import report_key

    d = json.loads(json.dumps(MINIMAL_CASE))
    d["case"]["name"] = "once"
    d["run"] = {"stages": ["geometry"]}
    path = _case_file(tmp_path, d)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    html = out / "once" / "report" / "report.html"
    first = html.stat().st_mtime_ns
    assert "report       written" in capsys.readouterr().out
    assert main(["run", str(path), "--out", str(out)]) == 0
    assert "report       up to date" in capsys.readouterr().out and html.stat().st_mtime_ns == first
    marker = json.loads((out / "once" / "report" / "report.json").read_text())
    assert marker["key"] == report_key([load_results(parse_case(d), out)])
    # the description is shown in the report but read by no stage: edited, the report is written again
    d["case"]["description"] = "the second version"
    path = _case_file(tmp_path, d)
    assert main(["run", str(path), "--out", str(out)]) == 0
    assert "report       written" in capsys.readouterr().out
    assert "the second version" in (out / "once" / "report" / "report.md").read_text()


def test_cycle_coefficients_are_the_wind_axis_forces_over_q_s(tmp_path):
    """C_L = lift / (q S) with the lift normal to the freestream (up: -Z turned by alpha), C_T = thrust / (q S)
    along the flight direction, C_M = M / (q S c): a history of known body forces gives them exactly."""
    import math

    import h5py
    import numpy as np

    from fsi.report_figures import cycle_coefficients

    alpha = math.radians(5.0)
    n = 8
    phase = (np.arange(n) / n)[::-1].copy()  # stored backwards: the coefficients come sorted by phase, with it
    lift = 1.5 + 0.3 * np.sin(2 * np.pi * phase)
    thrust = 0.2 * np.cos(2 * np.pi * phase)
    moment = -0.03 + 0.01 * phase
    # body axes (x forward, z down), the freestream from ahead and below at alpha: lift up and thrust forward in
    # wind axes, resolved into body X, Z
    X = thrust * math.cos(alpha) + lift * math.sin(alpha)
    Z = thrust * math.sin(alpha) - lift * math.cos(alpha)
    with h5py.File(tmp_path / "history.h5", "w") as f:
        f["phase"] = phase
        f["flap_angle"] = np.sin(2 * np.pi * phase)
        f["forces"] = np.column_stack([X, np.zeros(n), Z])
        f["moments"] = np.column_stack([np.zeros(n), moment, np.zeros(n)])
    U, rho, S, c = 8.0, 1.2, 0.05, 0.1
    r = cycle_coefficients(tmp_path / "history.h5", "x", False, U, 5.0, rho, S, c)
    qs = 0.5 * rho * U ** 2 * S
    order = np.argsort(phase)
    np.testing.assert_allclose(r.phase, phase[order], rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.lift, lift[order] / qs, rtol=1e-12)
    np.testing.assert_allclose(r.thrust, thrust[order] / qs, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r.moment, moment[order] / (qs * c), rtol=1e-12)


def test_a_sweep_with_a_critical_cg_is_reported_with_it(tmp_path, capsys):
    """cases/given-derivatives.toml (stability and sweep from given derivatives, no aero runs) changes stability
    at one CG: the report gives the value and says its roots are marked; the stages that case does not run are
    said not to be run, not "not computed"."""
    from casedata import CASES
    from fsi.cli import main

    out = tmp_path / "out"
    assert main(["run", str(CASES / "given-derivatives.toml"), "--out", str(out), "-q"]) == 0
    sweep = json.loads((out / "given-derivatives" / "sweep" / "summary.json").read_text())
    assert len(sweep["critical"]) == 1
    md = (out / "given-derivatives" / "report" / "report.md").read_text()
    assert num(sweep["critical"][0], 5) in md and "the roots at the critical CG marked" in md
    assert "not computed" not in md
    # the sweep's neutral point in its table (a newcomer found it in the plot's title alone)
    assert f"| neutral point (Mw = 0, in the sweep's measure) | {num(sweep['neutral_point'], 4)} |" in md
    # the eigenvalue table as the summary's roots say: times, periods and damping recomputed here
    import math

    stability = json.loads((out / "given-derivatives" / "stability" / "summary.json").read_text())
    for mode in stability["modes"]:
        re, im = mode["eigenvalue"]
        assert f"{'half' if re < 0 else 'double'} in {num(math.log(2) / abs(re))}" in md
        if im:
            assert num(2 * math.pi / im) in md and num(-re / math.hypot(re, im), 3) in md
    assert "Xq, Zq, Mq taken as 0" in md  # include_pitch_rate_derivatives is off in this case
    assert "| wing pair mass \\[g\\] | none given |" in md  # no rods, no skin: not a massless wing (a trial read "0")
    assert "| trimmed again at each CG | no (" in md and sweep["retrim"] == "none"  # a given trim has no device
    # the modes' classic names and the static margin, as the summary has them
    assert "oscillatory (phugoid)" in md and "oscillatory (short period)" in md
    assert (f"neutral point x = {num(stability['neutral_point_x'])} m, static margin "
            f"{num(stability['static_margin'], 3)}") in md
    capsys.readouterr()


def test_a_comparison_reports_folder_name_stays_short_and_no_case_takes_it(tmp_path):
    """Three cases of 100-character names made a folder name the file system refuses ("File name too long", a
    hostile-file trial): past REPORT_NAME_MAX the name takes the first names cut short and a digest of all, distinct
    for distinct sets; a case named report--a--b, which received the comparison report of a and b, is refused."""
    from types import SimpleNamespace

    from fsi.errors import CaseError
    from fsi.report_study import REPORT_NAME_MAX, report_folder

    def found(*names):
        return [SimpleNamespace(case=SimpleNamespace(case=SimpleNamespace(name=n))) for n in names]

    assert report_folder(found("a", "b"), tmp_path) == tmp_path / "report--a--b"
    long_names = ["x" * 99 + c for c in "abc"]
    one, other = report_folder(found(*long_names), tmp_path), report_folder(found(*long_names[::-1]), tmp_path)
    assert len(one.name) <= REPORT_NAME_MAX and one != other and one.name.startswith("report--" + "x" * 24 + "--")
    data = json.loads(json.dumps(MINIMAL_CASE))
    data["case"]["name"] = "report--a--b"
    with pytest.raises(CaseError, match="case.name.*comparison report"):
        parse_case(data)


def test_a_flight_simulation_is_reported_with_its_end_state_and_the_cases_own_geometry(tmp_path):
    """A dynamics-only case (the bundled multi-body case, 0.3 s): the report tables the simulation's end state and
    last-cycle means of both models (a user's trial found its figures alone), gives the span, area and wing mass
    from the case where no geometry stage ran (it showed dashes), and leaves the UVLM's settings, which no stage of
    this case uses, blank (it listed them)."""
    import shutil
    import tomllib

    from casedata import CASES
    from fsi.cli import main

    data = tomllib.loads((CASES / "multibody-forward-flight.toml").read_text())
    data["dynamics"]["duration"] = 0.3
    shutil.copytree(CASES / "data", tmp_path / "data")
    path = _case_file(tmp_path, data)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "-q"]) == 0
    summary = json.loads((out / data["case"]["name"] / "dynamics" / "summary.json").read_text())
    md = (out / data["case"]["name"] / "report" / "report.md").read_text()
    rows = {line.split(" | ")[0].lstrip("| "): line.split(" | ")[1:]
            for line in md.splitlines() if line.startswith("| ")}
    altitude = [num(summary["final_state"][model]["altitude"]) for model in ("multibody", "single")]
    assert [cell.rstrip(" |") for cell in rows["final altitude \\[m\\]"]] == altitude
    assert rows["span \\[m\\]"][0].rstrip(" |") == "0.5" and rows["wing pair mass \\[g\\]"][0].rstrip(" |") == "12"
    assert rows["wing pair area \\[m^2\\]"][0].rstrip(" |") == num(2 * 0.25 * 3.141592653589793 * 0.25 * 0.12)
    assert rows["lattice panels per wing"][0].rstrip(" |") == "–" and rows["wake"][0].rstrip(" |") == "–"
