"""The design report: one self-contained HTML page, opened in a real headless browser (Chromium)."""

import os
import re
import shutil

import pytest
import yaml

from optiloc.design import check_design, design_problem, design_room
from optiloc.design.report import design_report
from tests.cli._helpers import run, run_json
from tests.test_design import ROOM

CHROMIUM = os.environ.get("OPTILOC_CHROMIUM", shutil.which("chromium") or "/usr/bin/chromium")
"""The browser: Debian's chromium package (``make test`` installs it)."""


@pytest.fixture(scope="module")
def page_html():
    problem = design_problem({**ROOM, "search": {"step_m": 0.5, "layouts": ["square", "hexagon"]}}, "room.yaml")
    result = design_room(problem)
    return result, design_report(result, check_design(problem, result.best, trials=100))


def test_the_report_holds_its_figures_and_needs_no_network(page_html):
    result, html = page_html
    assert html.count('src="data:image/png;base64,') == 2
    assert not re.search(r'(src|href)="(https?:)?//', html)  # nothing fetched from elsewhere
    assert "Requirement met" in html and f"{result.best.beacon_count} beacons" in html
    assert "paper 001&#39;s minimum h/a" in html or "paper 001's minimum h/a" in html
    assert html.count("\n", html.index("<pre>")) > result.best.beacon_count  # a line per beacon


def _in_chromium(html, path):
    """Open a page in headless Chromium: its console messages, requests, images (complete, width,
    height), verdict text, rows of its designs table and a full-page screenshot."""
    from playwright.sync_api import sync_playwright

    assert os.path.exists(CHROMIUM), f"no Chromium at {CHROMIUM}: install Debian's chromium (make test does)"
    path.write_text(html, encoding="utf-8")
    messages, requests = [], []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=CHROMIUM,
            args=["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--no-first-run"],
        )  # fmt: skip
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 800})
            page.on("console", lambda message: messages.append(f"{message.type}: {message.text}"))
            page.on("pageerror", lambda error: messages.append(f"page error: {error}"))
            page.on("request", lambda request: requests.append(request.url))
            page.goto(path.as_uri(), wait_until="load")
            images = page.evaluate(
                "Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight])"
            )
            verdict = page.inner_text("#verdict")
            rows = page.locator("#designs tr").count()
            shot = page.screenshot(full_page=True)
        finally:
            browser.close()
    assert messages == []
    assert all(url.startswith(("file:", "data:")) for url in requests), requests
    assert all(done and width > 300 and height > 200 for done, width, height in images)
    return images, verdict, rows, shot


def test_chromium_renders_the_report_with_every_figure_and_no_error(page_html, tmp_path):
    images, verdict, rows, shot = _in_chromium(page_html[1], tmp_path / "report.html")
    assert len(images) == 2 and "Requirement met" in verdict
    assert rows == 1 + 1 + 2 + 1  # header, the chosen (pruned) design, the two lattices, the rule of thumb
    assert len(shot) > 50_000  # a page with two figures, not a blank one


def test_chromium_renders_a_scene_s_report(tmp_path):
    from optiloc.design.report import scene_result
    from optiloc.scene import load_scene

    result = scene_result(load_scene("default"))
    html = design_report(result, check_design(result.problem, result.best, trials=50))
    images, verdict, rows, shot = _in_chromium(html, tmp_path / "scene.html")
    assert len(images) == 2 and "Requirement met" in verdict and rows == 1 + 1 and len(shot) > 50_000


def test_the_command_writes_the_report(capsys, tmp_path):
    spec = tmp_path / "small.yaml"
    spec.write_text(yaml.safe_dump({**ROOM, "search": {"step_m": 0.5, "layouts": ["square"]}}))
    document = run_json(capsys, "report", str(spec), "-o", str(tmp_path / "r.html"), "--trials", "0")
    assert document["report"].endswith("r.html") and document["meets_requirement"]
    assert (tmp_path / "r.html").read_text().count("data:image/png;base64,") == 1  # no check: no error figure
    code, _, error = run(capsys, "report", str(tmp_path / "missing.yaml"))
    assert code == 2 and "missing.yaml" in error


def test_a_scene_is_reported_as_a_design_of_its_camera(capsys, tmp_path):
    document = run_json(capsys, "report", "default", "-o", str(tmp_path / "scene.html"), "--trials", "50",
                        "--pdf", str(tmp_path / "scene.pdf"))  # fmt: skip
    pdf = (tmp_path / "scene.pdf").read_bytes()
    assert document["pdf"].endswith("scene.pdf") and pdf.startswith(b"%PDF") and len(pdf) > 20_000
    assert document["kind"] == "scene" and document["layout"] == "given" and document["beacon_count"] == 9
    html = (tmp_path / "scene.html").read_text()
    assert html.count("data:image/png;base64,") == 2 and "fisheye camera" in html
    strict = run_json(capsys, "report", "default", "-o", str(tmp_path / "strict.html"), "--trials", "0",
                      "--sigma-p-cm", "0.001")  # fmt: skip
    assert not strict["meets_requirement"] and "Requirement not met" in (tmp_path / "strict.html").read_text()
    code, _, error = run(capsys, "report", "default", "--coverage", "2")
    assert code == 2 and "--coverage" in error
