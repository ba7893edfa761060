"""A design as one self-contained HTML page: the verdict, the inputs, the designs compared, the
room plan with its ``sigma_p`` map, the Monte Carlo check's error distribution, the beacon positions.

Written through a Jinja2 template (``optiloc/data/templates/design_report.html.j2``); the figures
are embedded as PNG data, so the page needs nothing else to be viewed.
"""

from __future__ import annotations

import base64
import math
from pathlib import Path

from optiloc._files import provenance, write_text
from optiloc.design.search import DesignCheck, DesignResult, receiver_heights
from optiloc.design.spec import polygon_area

__all__ = ["design_report", "write_design_report"]


def design_report(result: DesignResult, check: DesignCheck | None) -> str:
    """The HTML page of a design (module notes)."""
    from jinja2 import Environment, PackageLoader, StrictUndefined

    from optiloc import __version__
    from optiloc.plot import design_errors_figure, design_figure, figure_png

    problem, best = result.problem, result.best
    figures = [{
        "data": base64.b64encode(figure_png(design_figure(problem, best))).decode("ascii"),
        "alt": f"sigma_p map of the {best.layout} design with its {best.beacon_count} beacons",
        "caption": "The room, its keep-out zones and the beacons (dots); the colour is the worst sigma_p over the "
        "receiver heights, blank where too few beacons are in view; the white line is the requirement.",
    }]  # fmt: skip
    if check is not None:
        figures.append({
            "data": base64.b64encode(figure_png(design_errors_figure(problem, check))).decode("ascii"),
            "alt": "distribution of the 3D position error, simulated and predicted",
            "caption": "Expected error: the share of receivers within each error, from the real solver and from "
            "the Cramer-Rao bound.",
        })  # fmt: skip
    rows = [("chosen" if best.meets else "best achievable", best)]
    rows += [("runner-up", design) for design in result.runner_ups]
    if result.rule_of_thumb is not None:
        rows.append(("paper 001's minimum h/a", result.rule_of_thumb))
    environment = Environment(
        loader=PackageLoader("optiloc", "data/templates"), autoescape=True, undefined=StrictUndefined
    )
    return environment.get_template("design_report.html.j2").render(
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
        version=__version__,
        provenance=provenance(),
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
