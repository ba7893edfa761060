"""Reports as self-contained HTML pages: a design (the verdict, the inputs, the designs compared,
the room plan with its error map, the Monte Carlo check's error distribution, the beacon positions),
a scene's layout judged as a design, and a ``locate`` run scored against its truth.

Written through Jinja2 templates (``optiloc/data/templates/``, one base page); the figures are
embedded as PNG data, so a page needs nothing else to be viewed.
"""

from __future__ import annotations

import base64
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from optiloc._files import provenance, write_text
from optiloc.design.search import DesignCheck, DesignResult, receiver_heights
from optiloc.design.spec import polygon_area

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from optiloc.evaluate import Evaluation
    from optiloc.scene import Scene

__all__ = ["PDF_TIMEOUT_S", "design_report", "print_pdf", "run_report", "scene_result", "write_design_report",
           "write_run_report"]  # fmt: skip

PDF_TIMEOUT_S = 120.0
"""Seconds the browser has to print a page as PDF."""


def _render(template: str, **values: Any) -> str:
    """A page from its template, with what every page shows (version, date, machine)."""
    from jinja2 import Environment, PackageLoader, StrictUndefined

    from optiloc import __version__

    environment = Environment(
        loader=PackageLoader("optiloc", "data/templates"), autoescape=True, undefined=StrictUndefined
    )
    return environment.get_template(template).render(version=__version__, provenance=provenance(), **values)


def _figure(figure: Figure, alt: str, caption: str) -> dict[str, str]:
    from optiloc.plot import figure_png

    return {"data": base64.b64encode(figure_png(figure)).decode("ascii"), "alt": alt, "caption": caption}


def design_report(result: DesignResult, check: DesignCheck | None) -> str:
    """The HTML page of a design (module notes)."""
    from optiloc.plot import design_errors_figure, design_figure

    problem, best = result.problem, result.best
    figures = [_figure(
        design_figure(problem, best), f"error map of the {best.layout} design with its {best.beacon_count} beacons",
        "The room, its keep-out zones and the beacons (dots); the colour is the worst error over the receiver "
        "heights, blank where too few beacons are in view; the white line is the requirement.",
    )]  # fmt: skip
    if check is not None:
        figures.append(_figure(
            design_errors_figure(problem, check), "distribution of the 3D position error, simulated and predicted",
            "Expected error: the share of receivers within each error, from the real solver and from the "
            "Cramer-Rao bound.",
        ))  # fmt: skip
    rows = [("chosen" if best.meets else "best achievable", best)]
    rows += [("runner-up", design) for design in result.runner_ups]
    if result.rule_of_thumb is not None:
        rows.append(("paper 001's minimum h/a", result.rule_of_thumb))
    return _render(
        "design_report.html.j2",
        problem=problem,
        best=best,
        binding=result.binding,
        rows=rows,
        figures=figures,
        check=check,
        identification=result.identification,
        candidates=result.candidates,
        heights=receiver_heights(problem),
        area_m2=polygon_area(problem.polygon_m),
        tilt_deg=math.degrees(problem.max_tilt_rad),
        fov_deg=2.0 * math.degrees(problem.fov.max_polar_rad),
        sigma_deg=math.degrees(problem.sigma_rad),
        beacons=list(zip(best.beacons.ids, best.beacons.positions.tolist(), strict=True)),
        inf=math.inf,
    )


def write_design_report(result: DesignResult, check: DesignCheck | None, path: str | Path) -> Path:
    """Write :func:`design_report` to ``path``.

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.
    """
    return write_text(Path(path), design_report(result, check))


def scene_result(scene: Scene, required_m: float = 0.01, coverage: float = 0.95, step_m: float = 0.25) -> DesignResult:
    """A scene's beacons judged as a design (:func:`optiloc.design.evaluate_layout`), for its report.

    The room is the beacons' bounding rectangle (1 m wider where they stand in a line), the receiver
    the scene's camera (:attr:`DesignProblem.camera`, 0.3 px of centroid noise) over the heights and
    tilts of its trajectory, the requirement ``sigma_p <= required_m`` [m] on ``coverage`` of the floor,
    AOA.
    """
    from optiloc.design.search import Design, evaluate_layout, judged
    from optiloc.design.spec import DesignProblem, inscribed_polar_rad
    from optiloc.errors import InputError
    from optiloc.geometry import FieldOfView
    from optiloc.planning import camera_weights

    poses = scene.trajectory.poses(np.linspace(0.0, scene.duration_s, 200, endpoint=False))
    heights = poses.positions_m[:, 2]
    axes = poses.rotations.as_matrix()[:, :, 2]  # body +z in the global frame
    tilt = float(np.arccos(np.clip(axes[:, 2], -1.0, 1.0)).max())
    inscribed = inscribed_polar_rad(scene.camera)
    if tilt >= inscribed:
        raise InputError(
            f"scene {scene.name}: its trajectory tilts the camera up to {math.degrees(tilt):.0f} deg, beyond the "
            f"{math.degrees(inscribed):.0f} deg its sensor sees on every side: no direction "
            "is always in view to judge its layout by"
        )
    low, high = scene.beacons.positions[:, :2].min(axis=0), scene.beacons.positions[:, :2].max(axis=0)
    flat = high - low < 1e-9
    low, high = low - np.where(flat, 0.5, 0.0), high + np.where(flat, 0.5, 0.0)
    polygon = np.array([[low[0], low[1]], [high[0], low[1]], [high[0], high[1]], [low[0], high[1]]])
    camera = scene.camera
    problem = DesignProblem(
        name=scene.name, polygon_m=polygon, keep_out_m=(), ceiling_m=float(scene.beacons.positions[:, 2].max()),
        heights_m=(float(heights.min()), float(heights.max())), max_tilt_rad=tilt,
        fov=FieldOfView(camera.max_polar_rad, camera.min_polar_rad), sigma_rad=camera_weights(camera, 0.3)[1],
        measure="sigma_p", required_m=required_m, coverage=coverage, method="aoa", min_in_view=2, layouts=(),
        step_m=step_m, camera=camera,
    )  # fmt: skip
    floor = problem.floor_points()
    errors, in_view = evaluate_layout(problem, scene.beacons, floor)
    share, reached, _ = judged(problem, errors, in_view)
    a_m = math.sqrt(polygon_area(polygon) / len(scene.beacons))
    design = Design("given", a_m, a_m, 0.0, (0.0, 0.0), scene.beacons, share, reached, float(in_view.mean()),
                    share >= coverage)  # fmt: skip
    binding = "" if design.meets else (
        f"the scene's {len(scene.beacons)} beacons reach sigma_p {100 * reached:.2f} cm on {100 * coverage:g} % of "
        f"the floor ({100 * required_m:g} cm asked)"
    )  # fmt: skip
    return DesignResult(problem, design, (), binding, None, 1)


def run_report(evaluation: Evaluation, fixes_name: str, truth_name: str) -> str:
    """The HTML page of a ``locate`` run scored against its truth (:func:`optiloc.evaluate.evaluate_fixes`):
    the error statistics of static and moving windows, the statuses, the identification rate, and the
    positions with the error distribution."""
    from optiloc.evaluate import error_stats
    from optiloc.plot import evaluation_figure

    overall = error_stats(evaluation.estimate_m - evaluation.truth_m)
    figures = [_figure(
        evaluation_figure(evaluation, title=f"{fixes_name} against {truth_name}"),
        "true and estimated positions, and the distribution of the 3D error",
        "Left: the true positions and the fixes; right: the share of fixes within each 3D error.",
    )]  # fmt: skip
    rate = evaluation.identified / evaluation.in_view if evaluation.in_view else math.nan
    return _render(
        "run_report.html.j2", fixes_name=fixes_name, truth_name=truth_name, overall=overall,
        static=evaluation.static, rows=[("static", evaluation.static), ("moving", evaluation.moving),
                                        ("all scored", overall)],
        windows=evaluation.windows, statuses=evaluation.statuses, identified_rate=rate, figures=figures,
    )  # fmt: skip


def write_run_report(evaluation: Evaluation, fixes_name: str, truth_name: str, path: str | Path) -> Path:
    """Write :func:`run_report` to ``path`` (:class:`OutputError` if it cannot be written)."""
    return write_text(Path(path), run_report(evaluation, fixes_name, truth_name))


def print_pdf(page: str | Path, pdf: str | Path, browser: str | None = None) -> Path:
    """Print an HTML page (a report) as PDF with headless Chromium.

    Parameters
    ----------
    page, pdf : path
        The page to print and the PDF to write.
    browser : str, optional
        The Chromium executable; default ``$OPTILOC_CHROMIUM``, else ``chromium`` (Debian's package)
        or ``chromium-browser`` on the ``PATH``.

    Raises
    ------
    InputError
        No Chromium found.
    OutputError
        Chromium did not write the PDF within :data:`PDF_TIMEOUT_S`.
    """
    import os
    import shutil
    import signal
    import subprocess
    import tempfile

    from optiloc.errors import InputError, OutputError

    named = browser or os.environ.get("OPTILOC_CHROMIUM")
    executable = shutil.which(named) if named else shutil.which("chromium") or shutil.which("chromium-browser")
    if not executable:
        raise InputError("a PDF is printed by Chromium, and none was found: install Debian's chromium package")
    target = Path(pdf).resolve()
    if target.is_dir():
        raise OutputError(target, "is a folder; expected a PDF file name")
    command = [executable, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run", "--no-pdf-header-footer",
               f"--print-to-pdf={target}", Path(page).resolve().as_uri()]  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="optiloc-chromium-", ignore_cleanup_errors=True) as profile:
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            # a session of its own: a timeout stops the browser's renderer and helper processes too
            process = subprocess.Popen([*command, f"--user-data-dir={profile}"], stdout=subprocess.DEVNULL,
                                       stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
        except OSError as error:
            raise OutputError(target, f"Chromium did not start: {error.strerror or error}") from None
        try:
            _, stderr = process.communicate(timeout=PDF_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
            raise OutputError(target, f"Chromium did not print the page within {PDF_TIMEOUT_S:g} s") from None
    if process.returncode != 0 or not target.is_file() or target.stat().st_size == 0:
        last = (stderr.strip().splitlines() or ["no message"])[-1]
        raise OutputError(target, f"Chromium did not print the page (exit {process.returncode}): {last[:200]}")
    return target
