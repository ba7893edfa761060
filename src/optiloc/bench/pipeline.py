"""Benchmarks of the pipeline: ``locate`` on H.264 video against decoding alone, and its memory."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from optiloc.bench.registry import BenchRow, benchmark
from optiloc.render import render_clip

__all__: list[str] = []


def _decode_only(path: Path) -> float:
    """Frames per second of PyAV decoding ``path`` and touching nothing else (the pipeline's ceiling)."""
    import av

    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        start = time.perf_counter()
        count = sum(1 for _ in container.decode(stream))
        return count / (time.perf_counter() - start)


@benchmark("video")
def _bench_video(repeats: int) -> list[BenchRow]:
    """The whole pipeline (decode, spots, tracks, identification, AOA fixes) on 1920x1080 H.264 of the
    default scene, against PyAV decoding the same file alone, and against the camera's 240 fps."""
    import tempfile

    from optiloc.locate import locate_video
    from optiloc.scene import default_scene

    scene = default_scene()
    plan = scene.temporal_plan
    frames = round(6.0 * scene.fps)
    with tempfile.TemporaryDirectory() as folder:
        clip = render_clip(scene, Path(folder) / "bench.mp4", frames)

        def run() -> int:
            return len(list(locate_video(clip, scene.beacons, scene.camera, plan, hop_s=scene.hop_s)))

        run()  # compile and warm the caches
        ceiling, located = [], []
        for _ in range(max(repeats, 3)):  # interleaved, so both see the same machine
            ceiling.append(_decode_only(clip))
            start = time.perf_counter()
            run()
            located.append(frames / (time.perf_counter() - start))
    fps, top = float(np.median(located)), float(np.median(ceiling))
    return [
        BenchRow.rate("locate 1920x1080 H.264 (aoa)", fps, "frames/s", top, "PyAV decode only, same file"),
        BenchRow.rate("locate 1920x1080 H.264 (aoa)", fps, "frames/s", scene.fps, "real time (the camera's fps)"),
    ]


_CHILD = """
import sys
from optiloc.locate import locate_video
from optiloc.scene import load_scene
scene = load_scene("default")
count = sum(1 for _ in locate_video(sys.argv[1], scene.beacons, scene.camera, scene.temporal_plan, hop_s=scene.hop_s))
try:  # Linux: this process image's peak [kB]
    peak = float(open("/proc/self/status").read().split("VmHWM:")[1].split()[0])
except OSError:  # elsewhere: ru_maxrss (bytes on macOS)
    import resource
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / (1024 if sys.platform == "darwin" else 1)
print(count, peak)
"""
"""Runs ``locate`` on a clip and prints the windows and its peak resident memory (VmHWM: unlike
``ru_maxrss``, not inherited from the parent across ``exec``)."""


@benchmark("memory")
def _bench_memory(repeats: int) -> list[BenchRow]:
    """Peak resident memory of ``locate`` (a fresh process each) on a 60 s 1920x1080 H.264 clip against
    a 10 s one: streaming keeps it independent of the clip's length (target < 500 MB)."""
    import subprocess
    import sys
    import tempfile

    from optiloc.scene import default_scene

    scene = default_scene(trajectory=[{"position_m": [0.5, 0.5, 0.3], "hold_s": 60.0}])
    period = scene.temporal_plan.frames
    peaks = {}
    with tempfile.TemporaryDirectory() as folder:
        for seconds in (10, 60):
            clip = render_clip(scene, Path(folder) / f"{seconds}s.mp4", round(seconds * scene.fps), noise=False,
                                period=period)  # fmt: skip
            result = subprocess.run(
                [sys.executable, "-c", _CHILD, str(clip)], capture_output=True, text=True, check=True
            )
            peaks[seconds] = float(result.stdout.split()[-1]) / 1024.0  # kB -> MB
    return [
        BenchRow.better_when_lower("locate peak memory, 60 s clip", peaks[60], "MB", peaks[10], "the same, 10 s clip")
    ]
