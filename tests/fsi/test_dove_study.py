"""The study end to end (issue 14): the bundled Dove cases, at a reduced resolution, run every stage through
`fsi run`; every summary key of DESIGN.md §6 is there and finite; `fsi report` sets the two side by side in
one self-contained HTML page that a real browser (Debian's headless Chromium, through Selenium) renders with
every figure decoded and every table filled."""

import json
import math
import os
import re
import shutil
import tomllib
from html import unescape as html_unescape
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from casedata import CASES, DESIGN_SUMMARY_KEYS, run_quietly
from fsi.report_study import num

STAGES_FLEXIBLE = ["geometry", "modes", "aero", "fsi", "trim", "derivatives", "stability", "sweep"]
STAGES_RIGID = ["geometry", "aero", "trim", "derivatives", "stability", "sweep"]



def reduced(name: str, folder: Path) -> Path:
    """The bundled case at a test's resolution: 6 x 12 wing panels instead of 6 x 24, half the beam elements, at
    most 6 cycles per run, 100 CG positions, the trim's moment tolerance ten times the case's (its tail balance
    takes fewer runs per speed: measured 2026-12-24, the flexible trim's 19 runs in 71 s became 12 in 29 s, the
    rigid one's 12 in 26 s became 11 in 17 s); the physics (planform, tail, skeleton, kinematics, leading edge, drag,
    coupling, trim equations) is the case's own. (A
    4 x 8 lattice makes the trim's coupling tolerance unreachable in 30 sub-iterations at some speeds, and so do 30
    steps per cycle: measured.)"""
    d = tomllib.loads((CASES / f"{name}.toml").read_text())
    d["trim"]["moment_tolerance"] = 10.0 * d["trim"].get("moment_tolerance", 1e-5)
    d["wing"]["spanwise_panels"] = 12
    for rod in d["structure"]["rods"]:
        rod["elements"] = max(2, rod["elements"] // 2)
    d["aero"]["max_cycles"] = 6
    d["stability"]["cg_sweep"]["count"] = 100
    path = folder / f"{name}.toml"
    path.write_text(tomli_w.dumps(d))
    return path


def _finite(value, where: str) -> None:
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return
    if isinstance(value, (int, float)):
        assert math.isfinite(value), where
    elif isinstance(value, dict):
        for k, v in value.items():
            _finite(v, f"{where}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _finite(v, f"{where}[{i}]")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """Both reduced cases run by `fsi run` (every stage, 2 workers) into one results folder."""
    folder = tmp_path_factory.mktemp("dove")
    cases = {name: reduced(name, folder) for name in ("dove-rigid", "dove-flexible")}
    for path in cases.values():
        status, err = run_quietly(["run", str(path), "--out", str(folder / "results"), "--workers", "2"])
        assert status == 0, err
    return folder, cases


@pytest.mark.slow
def test_both_cases_run_every_stage_with_the_design_keys(study):
    folder, _ = study
    for name, stages in (("dove-rigid", STAGES_RIGID), ("dove-flexible", STAGES_FLEXIBLE)):
        case_dir = folder / "results" / name
        present = sorted(p.parent.name for p in case_dir.glob("*/summary.json"))
        assert present == sorted(stages), name
        for stage in stages:
            summary = json.loads((case_dir / stage / "summary.json").read_text())
            keys = DESIGN_SUMMARY_KEYS.get(stage, set()) | {"inputs_hash", "version", "wall_time_s"}
            assert keys <= set(summary), (name, stage, keys - set(summary))
            for key in keys:
                _finite(summary[key], f"{name}/{stage}.{key}")
        modes = json.loads((case_dir / "stability" / "summary.json").read_text())["modes"]
        for mode in modes:  # DESIGN.md §6's layout of a mode
            assert mode["kind"] in ("oscillatory", "subsidence", "divergence")
            assert ("time_to_half_s" in mode) != ("time_to_double_s" in mode)
            assert ("period_s" in mode) == (mode["kind"] == "oscillatory")
            assert set(mode["eigenvector"]) == {"u", "w", "q", "theta"}
        trim = json.loads((case_dir / "trim" / "summary.json").read_text())
        assert trim["converged"], name
        if name == "dove-flexible":
            f = json.loads((case_dir / "modes" / "summary.json").read_text())["frequencies_hz"]
            assert np.all(np.diff(f) >= 0)
        report = case_dir / "report" / "report.html"
        assert report.is_file() and (case_dir / "report" / "report.md").is_file()
        if name == "dove-flexible":  # its battens turn beyond the linear beam's range: the stage and the report say so
            assert any("small-rotation range" in w for w in
                       json.loads((case_dir / "fsi" / "summary.json").read_text())["warnings"])
            assert "dove-flexible, fsi stage: the skeleton's largest rotation" in (
                case_dir / "report" / "report.md").read_text()
    # a rerun with nothing changed computes nothing and leaves the report as it was
    before = (folder / "results" / "dove-rigid" / "report" / "report.html").stat().st_mtime_ns
    status, err = run_quietly(["run", str(folder / "dove-rigid.toml"), "--out", str(folder / "results")])
    assert status == 0, err
    assert (folder / "results" / "dove-rigid" / "report" / "report.html").stat().st_mtime_ns == before


def _browser():
    """A headless Chromium driven by Selenium, or None where the machine has neither (.ci/run installs Debian's
    chromium and chromium-driver; FSI_REQUIRE_BROWSER=1, which it sets, turns a missing browser into a failure)."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    try:
        from selenium import webdriver
    except ImportError:
        webdriver = None
    if not (chromium and driver and webdriver):
        if os.environ.get("FSI_REQUIRE_BROWSER") == "1":
            pytest.fail(f"FSI_REQUIRE_BROWSER=1 but chromium={chromium}, chromedriver={driver}, "
                        f"selenium={'yes' if webdriver else 'no'}")
        pytest.skip("no headless Chromium here (apt-get install chromium chromium-driver; pip install selenium)")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1280,900"):
        options.add_argument(arg)
    return webdriver.Chrome(options=options, service=webdriver.ChromeService(executable_path=driver))


@pytest.mark.slow
def test_the_comparison_report_renders_in_a_browser(study, tmp_path):
    """`fsi report` of both cases writes one HTML file with every PNG embedded; Chromium decodes every figure
    (naturalWidth > 0), shows the tables the study needs (derivatives with R^2 and verdict, eigenvalues with the
    damping ratio, eigenvectors, trim, root locus) and the screenshot is not blank."""
    folder, cases = study
    status, err = run_quietly(["report", str(cases["dove-rigid"]), str(cases["dove-flexible"]),
                               "--out", str(folder / "results")])
    assert status == 0, err
    where = folder / "results" / "report--dove-rigid--dove-flexible"
    html = (where / "report.html").read_text()
    assert "src=\"http" not in html and "<script" not in html  # self-contained, nothing fetched or run
    markdown = (where / "report.md").read_text()
    for link in [line[line.index("](") + 2:-1] for line in markdown.splitlines() if line.startswith("![")]:
        assert (where / link).is_file(), link  # the Markdown twin's figures resolve from its folder
    alone = tmp_path / "alone" / "report.html"  # opened away from the results: nothing but the file itself
    alone.parent.mkdir()
    alone.write_text(html)
    results = folder / "results"
    trim = json.loads((results / "dove-flexible" / "trim" / "summary.json").read_text())
    derivatives = json.loads((results / "dove-rigid" / "derivatives" / "summary.json").read_text())
    modes = json.loads((results / "dove-flexible" / "stability" / "summary.json").read_text())["modes"]
    # plan views, coefficients, snapshots, deflection, modes, scans, eigenvalues, loci: each stage's PNG is in the
    # page; the message names the figures that are not, and the PNGs the stages left, should one be missing
    embedded = re.findall(r'<img src="data:image/png;base64,[^"]*" alt="([^"]*)"', html)
    stored = sorted(str(p.relative_to(results)) for p in results.glob("dove-*/*/*.png"))
    assert len(embedded) >= 12, (embedded, stored)
    driver = _browser()
    from selenium.webdriver.support.ui import WebDriverWait

    try:
        driver.get(alone.as_uri())
        WebDriverWait(driver, 60).until(  # a large page on a slow machine: parsed and every figure decoded
            lambda d: d.execute_script("return document.readyState === 'complete' && "
                                       f"document.images.length >= {len(embedded)} && "
                                       "Array.from(document.images).every(i => i.complete);"))
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight, i.alt]);")
        assert [alt for *_, alt in images] == [html_unescape(a) for a in embedded], (images, embedded)
        assert all(complete and w > 100 and h > 100 for complete, w, h, _ in images), images
        headers = driver.execute_script(
            "return Array.from(document.querySelectorAll('th')).map(t => t.textContent);")
        for header in ("R^2", "verdict", "damping ratio", "|w/U|", "theta phase [deg]", "dove-rigid", "dove-flexible"):
            assert header in headers, header
        rows = driver.execute_script("return Array.from(document.querySelectorAll('tr')).map("
                                     "r => Array.from(r.children).map(c => c.textContent));")
        by_label = {}
        for row in rows:
            by_label.setdefault(row[0], row[1:])
        # the figures shown are the stored ones: the trim speed, a derivative, an eigenvalue's damping ratio
        assert by_label["flight speed U [m/s]"][1] == num(trim["velocity"])
        assert by_label["Mw"][:4] == ["N s", num(derivatives["Mw"]), num(derivatives["fit_r2"]["Mw"], 5), "linear"]
        damped = [m for m in modes if m["kind"] == "oscillatory"]
        assert damped and any(num(m["damping_ratio"], 3) in row and num(m["period_s"]) in row
                              for m in damped for row in rows)
        assert "critical values (stability changes)" in by_label
        height = driver.execute_script("return document.body.scrollHeight;")
        driver.set_window_size(1280, min(int(height), 16000))
        shot = tmp_path / "report.png"
        driver.save_screenshot(str(shot))
    finally:
        driver.quit()
    from matplotlib.image import imread

    pixels = imread(shot)
    assert pixels.shape[0] > 2000 and float(np.std(pixels[..., :3])) > 0.05  # a long page with figures, not blank
