"""Small scenes for fast end-to-end tests: the default scene seen by a 640 x 360 camera (a third of the
default's resolution and focal length: the same field of view)."""

from pathlib import Path
from typing import Any

import yaml

from optiloc.scene import Scene, default_scene

SMALL_CAMERA = {
    "width_px": 640,
    "height_px": 360,
    "camera_matrix": [[213.333, 0.0, 319.5], [0.0, 213.333, 179.5], [0.0, 0.0, 1.0]],
    "row_rate_hz": 86400,
}


def small_scene(**changes: Any) -> Scene:
    """The default scene on a 640 x 360 camera; ``changes`` as for :func:`optiloc.scene.default_scene`."""
    return default_scene(camera={**SMALL_CAMERA, **changes.pop("camera", {})}, **changes)


STATIC = [
    {"position_m": [0.463, 0.328, 0.22], "hold_s": 0.75},
    {"position_m": [0.445, 0.797, 0.522], "hold_s": 0.75},
]
"""Two of the default scene's static positions."""
MOVING = [
    {"position_m": [0.1, 0.5, 0.3], "hold_s": 0.25},
    {"position_m": [0.9, 0.5, 0.3], "move_s": 1.6},
]
"""0.8 m along x at 0.5 m/s."""


def small_scene_file(folder: Path, trajectory: list[dict[str, Any]], **sections: Any) -> Path:
    """A scene file of :func:`small_scene` (``extends: default``) with this trajectory, for the CLI."""
    path = folder / "small_scene.yaml"
    document = {"extends": "default", "camera": SMALL_CAMERA, "trajectory": trajectory, **sections}
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return path
