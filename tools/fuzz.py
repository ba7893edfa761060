"""Fuzzing optiloc's command line with mutated input files (``make fuzz``; a bounded run in the tests).

A case is a valid file of one format (a seed, written at start by optiloc's own commands), one
mutation of it, and one command that reads it. The command runs in-process (``optiloc.cli.main``)
under a time limit, and its outcome is one of:

===============  ==================================================================================
``ok``           exit 0
``refused``      exit 2 with one line on stderr, at most 300 characters, naming the file
``traceback``    an exception other than a refusal escaped
``long``         a refusal longer than 300 characters, or on more than one line
``unnamed``      a refusal that does not name the mutated file
``slow``         the command ran past the time limit
``exit``         any other exit code
===============  ==================================================================================

Only ``ok`` and ``refused`` pass. ``python tools/fuzz.py --cases 100000`` prints the counts per
category, format and mutation, and the first failures of each kind.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import random
import re
import signal
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["COMMANDS", "MUTATIONS", "Case", "Outcome", "make_seeds", "mutate", "run_case", "run_many"]

LONGEST_REFUSAL = 300
"""Characters a one-line refusal may have."""
TIME_LIMIT_S = 20.0
"""Seconds a case may run."""
_NUMBER = re.compile(r"(?<![A-Za-z_])-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
_ODD_NUMBERS = (
    "nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e309", "1e-320", "0", "-0", "-1", "1e999",
    "99999999999999999999999", "\u0661\u0662", "", "x", "0x10", "1_000", "\u0663.\u0665", "\uff11", "True", "null",
)  # fmt: skip


@dataclass(frozen=True)
class Command:
    """A command that reads a file of ``format``: its argv, ``{file}`` the mutated file, ``{NAME}`` a seed."""

    format: str
    argv: tuple[str, ...]


COMMANDS: tuple[Command, ...] = tuple(
    Command(fmt, tuple(line.split()))
    for fmt, line in (
        ("beacons.yaml", "beacons check {file}"),
        ("beacons.yaml", "solve --beacons {file} --bearings {bearings.csv} --json"),
        ("beacons.yaml", "dop map --beacons {file} --step 0.5 --json"),
        ("beacons.json", "beacons check {file}"),
        ("beacons.csv", "beacons check {file}"),
        ("beacons.csv", "solve --beacons {file} --bearings {bearings.csv} --method pose --json"),
        ("bearings.csv", "solve --beacons {beacons.yaml} --bearings {file} --json"),
        ("bearings.csv", "solve --beacons {beacons.yaml} --bearings {file} --method adoa --json"),
        ("camera.yaml", "camera check {file}"),
        ("camera.yaml", "camera sigma --camera {file} --json"),
        ("camera.yaml", "dop map --beacons {beacons.yaml} --camera {file} --step 0.5 --json"),
        ("observations.csv",
         "camera calibrate --camera {camera.yaml} --beacons {beacons.yaml} --observations {file} -o {out}/cal.yaml"),
        ("scene.yaml", "scene show {file} --json"),
        ("phone.yaml", "scene show {file} --json"),
        ("photo.jpg", "locate-image {file} --scene rolling-photo --json"),
        ("rss-long.csv", "rss locate --beacons {leds.csv} --measurements {file} --json"),
        ("rss-long.csv", "rss calibrate --beacons {leds.csv} --measurements {file} -o {out}/model.yaml --json"),
        ("rss-wide.csv", "rss locate --beacons {leds.csv} --measurements {file} --fingerprints {rss-long.csv} --json"),
        ("model.yaml", "rss locate --beacons {leds.csv} --measurements {rss-wide.csv} --model {file} --json"),
        ("leds.csv", "rss locate --beacons {file} --measurements {rss-wide.csv} --json"),
        ("run.json", "bench --from {file} --json"),
        ("track.csv", "evaluate {file} {truth.csv} --json"),
    )
)  # fmt: skip


def make_seeds(folder: Path) -> dict[str, Path]:
    """Write a valid file of every format into ``folder`` with optiloc's own commands."""
    import numpy as np

    from optiloc.beacons import grid_layout, save_beacons
    from optiloc.camera import load_camera
    from optiloc.records import save_bearings
    from optiloc.rss import RssModel, save_model, save_rss, simulate_rss
    from optiloc.simulate import simulate_bearings

    folder.mkdir(parents=True, exist_ok=True)
    beacons = grid_layout(3, 3, 1.0, 2.5, center=(1.0, 1.0))
    paths = {name: folder / name for name in ("beacons.yaml", "beacons.json", "beacons.csv")}
    for path in paths.values():
        save_beacons(beacons, path)
    epochs = [simulate_bearings(p, beacons, rng=k, time_s=k) for k, p in enumerate([[0.5, 0.8, 0.4], [1.2, 1.1, 0.9]])]
    paths["bearings.csv"] = save_bearings(epochs, folder / "bearings.csv")
    paths["camera.yaml"] = folder / "camera.yaml"
    paths["camera.yaml"].write_text(
        "model: fisheye\nwidth_px: 640\nheight_px: 480\npixel_pitch_m: 3.0e-6\n"
        "camera_matrix: [[250.0, 0.0, 319.5], [0.0, 250.0, 239.5], [0.0, 0.0, 1.0]]\n"
        "distortion: [0.0, 0.0, 0.0, 0.0]\n"
    )
    camera = load_camera(paths["camera.yaml"])
    rows = ["pose,x_m,y_m,z_m,qx,qy,qz,qw,id,u_px,v_px"]
    for pose, position in enumerate([[0.5, 0.5, 0.5], [1.5, 1.0, 0.2], [1.0, 1.5, 0.8]]):
        seen = camera.project(beacons.positions - np.array(position))
        for i in np.flatnonzero(seen.visible):
            u, v = seen.pixels[i]
            rows.append(f"{pose},{position[0]},{position[1]},{position[2]},0,0,0,1,{beacons.ids[i]},{u:.3f},{v:.3f}")
    paths["observations.csv"] = folder / "observations.csv"
    paths["observations.csv"].write_text("\n".join(rows) + "\n")
    with contextlib.redirect_stdout(io.StringIO()):
        _optiloc(["scene", "default", "-o", str(folder / "scene.yaml")])
    paths["scene.yaml"] = folder / "scene.yaml"
    with contextlib.redirect_stdout(io.StringIO()):  # a phone photo's scene: distractors, reflections
        _optiloc(["scene", "default", "--name", "phone-photo", "-o", str(folder / "phone.yaml")])
        _optiloc(["render", "rolling-photo", "-o", str(folder / "photo.jpg"), "--json"])
    paths["phone.yaml"], paths["photo.jpg"] = folder / "phone.yaml", folder / "photo.jpg"
    leds = grid_layout(3, 2, 2.0, 2.8, center=(3.0, 2.0))
    paths["leds.csv"] = save_beacons(leds, folder / "leds.csv")
    model = RssModel(gains=dict.fromkeys(leds.ids, 1.0), orders={"B1": 1.2})
    readings = simulate_rss(leds, np.random.default_rng(1).uniform([0, 0, 0], [6, 4, 1], (6, 3)), model,
                            normals=[0.1, 0.0, 1.0])  # fmt: skip
    paths["rss-long.csv"] = save_rss(readings, folder / "rss-long.csv", "long")
    paths["rss-wide.csv"] = save_rss(readings, folder / "rss-wide.csv", "wide")
    paths["model.yaml"] = save_model(model, folder / "model.yaml", leds.ids)
    paths["run.json"] = folder / "run.json"
    saved = Path(__file__).resolve().parents[1] / "docs" / "bench" / "latest.json"
    paths["run.json"].write_text(saved.read_text())
    paths.update(_track_seeds(folder))
    return paths


def _track_seeds(folder: Path) -> dict[str, Path]:
    """A track CSV of the walk's first 0.1 s (from its bearings, no video) and that stretch's truth."""
    import math

    from optiloc.scene import load_scene
    from optiloc.track import PoseTracker
    from optiloc.track.records import TrackWriter
    from optiloc.track.simulate import frame_bearings

    walk = load_scene("walk")
    tracker = PoseTracker(walk.beacons)
    with TrackWriter(folder / "track.csv") as writer:
        for bearings in frame_bearings(walk, math.radians(1.0), frames=24)[1]:
            writer.write(tracker.update(bearings))
    with contextlib.redirect_stdout(io.StringIO()):
        _optiloc(["render", "walk", "-o", str(folder / "walk"), "--codec", "png", "--duration-s", "0.1",
                  "--truth", str(folder / "truth.csv"), "--json"])  # fmt: skip
    return {"track.csv": folder / "track.csv", "truth.csv": folder / "truth.csv"}


def _optiloc(argv: Sequence[str]) -> int:
    from optiloc.cli import main

    try:
        main(list(argv))
    except SystemExit as stop:
        return stop.code if isinstance(stop.code, int) else 1
    return 0


# ---------------------------------------------------------------------------------------------------------
# mutations: (text, rng) -> bytes


def _lines(text: str) -> list[str]:
    return text.splitlines(keepends=True) or [""]


def _truncate(text: str, rng: random.Random) -> bytes:
    return text[: rng.randrange(len(text) + 1)].encode()


def _drop_line(text: str, rng: random.Random) -> bytes:
    lines = _lines(text)
    del lines[rng.randrange(len(lines))]
    return "".join(lines).encode()


def _repeat_line(text: str, rng: random.Random) -> bytes:
    lines = _lines(text)
    k = rng.randrange(len(lines))
    lines.insert(k, lines[k])
    return "".join(lines).encode()


def _odd_number(text: str, rng: random.Random) -> bytes:
    matches = list(_NUMBER.finditer(text))
    if not matches:
        return text.encode()
    chosen = rng.choice(matches)
    return (text[: chosen.start()] + rng.choice(_ODD_NUMBERS) + text[chosen.end() :]).encode()


def _all_numbers(text: str, rng: random.Random) -> bytes:
    odd = rng.choice(_ODD_NUMBERS)
    return _NUMBER.sub(lambda _: odd, text).encode()


def _long_field(text: str, rng: random.Random) -> bytes:
    at = rng.randrange(len(text) + 1)
    return (text[:at] + rng.choice("a7,") * rng.choice((1_000, 200_000)) + text[at:]).encode()


def _deep_nesting(text: str, rng: random.Random) -> bytes:
    depth = rng.choice((100, 5_000, 100_000))
    at = rng.randrange(len(text) + 1)
    return (text[:at] + "[" * depth + "]" * depth + text[at:]).encode()


def _byte_order_mark(text: str, rng: random.Random) -> bytes:
    return ("\ufeff" + text).encode()


def _crlf(text: str, rng: random.Random) -> bytes:
    return text.replace("\n", "\r\n").encode()


def _nul(text: str, rng: random.Random) -> bytes:
    at = rng.randrange(len(text) + 1)
    return (text[:at] + "\x00" + text[at:]).encode()


def _garbage(text: str, rng: random.Random) -> bytes:
    data = bytearray(text.encode())
    for _ in range(rng.randint(1, 8)):
        if data:
            data[rng.randrange(len(data))] = rng.randrange(256)
    return bytes(data)


def _binary(text: str, rng: random.Random) -> bytes:
    return bytes(rng.randrange(256) for _ in range(rng.choice((0, 1, 64, 4096))))


def _duplicate_key(text: str, rng: random.Random) -> bytes:
    lines = _lines(text)
    keyed = [k for k, line in enumerate(lines) if ":" in line or "," in line]
    if not keyed:
        return text.encode()
    k = rng.choice(keyed)
    lines.insert(k + 1, lines[k])
    return "".join(lines).encode()


def _huge_count(text: str, rng: random.Random) -> bytes:
    lines = _lines(text)
    body = lines[1:] or lines
    count = rng.choice((1_000, 20_000))
    return ("".join(lines[:1]) + "".join(body) * (count // max(len(body), 1))).encode()


def _unicode(text: str, rng: random.Random) -> bytes:
    at = rng.randrange(len(text) + 1)
    return (text[:at] + rng.choice(("é", "\u202e", "\U0001f600", "\u3000", "\u00a0", "\u2028")) + text[at:]).encode()


def _swap_characters(text: str, rng: random.Random) -> bytes:
    if len(text) < 2:
        return text.encode()
    chars = list(text)
    i, j = rng.randrange(len(chars)), rng.randrange(len(chars))
    chars[i], chars[j] = chars[j], chars[i]
    return "".join(chars).encode()


def _none(text: str, rng: random.Random) -> bytes:
    return text.encode()


MUTATIONS: dict[str, Callable[[str, random.Random], bytes]] = {
    "none": _none,
    "truncate": _truncate,
    "drop line": _drop_line,
    "repeat line": _repeat_line,
    "odd number": _odd_number,
    "all numbers odd": _all_numbers,
    "long field": _long_field,
    "deep nesting": _deep_nesting,
    "byte-order mark": _byte_order_mark,
    "CRLF": _crlf,
    "NUL": _nul,
    "flipped bytes": _garbage,
    "binary": _binary,
    "duplicate key": _duplicate_key,
    "huge count": _huge_count,
    "unicode": _unicode,
    "swapped characters": _swap_characters,
}


_BINARY = (".jpg", ".png")
"""Seed formats read byte for byte (as Latin-1 text, so each byte is one character the mutations move)."""


def mutate(text: str, mutation: str, seed: int, binary: bool = False) -> bytes:
    """``text`` with ``mutation`` applied, reproducibly for ``seed`` (``binary``: Latin-1 back to bytes)."""
    mutated = MUTATIONS[mutation](text, random.Random(seed))
    if not binary:
        return mutated
    try:  # the text mutations encode UTF-8; a mutation of raw bytes (garbage) is kept as it is
        return mutated.decode("utf-8").encode("latin-1", errors="replace")
    except UnicodeDecodeError:
        return mutated


# ---------------------------------------------------------------------------------------------------------
# running


@dataclass(frozen=True)
class Case:
    """A command, a mutation and the seed of its randomness."""

    command: Command
    mutation: str
    seed: int


@dataclass(frozen=True)
class Outcome:
    """What a case did: its category (module notes), exit code, seconds, and what went wrong."""

    case: Case
    category: str
    code: int | None
    seconds: float
    detail: str = ""

    @property
    def passed(self) -> bool:
        return self.category in ("ok", "refused")


class _TimeLimitError(Exception):
    """A case ran past its time limit."""


@contextlib.contextmanager
def _time_limit(seconds: float) -> Iterator[None]:
    def stop(signum: int, frame: object) -> None:
        raise _TimeLimitError

    previous = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def run_case(case: Case, seeds: dict[str, Path], folder: Path, time_limit_s: float = TIME_LIMIT_S) -> Outcome:
    """Mutate the case's seed file into ``folder``, run its command, judge what it printed."""
    seed = seeds[case.command.format]
    target = folder / f"fuzzed{seed.suffix}"
    binary = seed.suffix in _BINARY
    text = seed.read_bytes().decode("latin-1") if binary else seed.read_text(encoding="utf-8")  # no newline mapping
    target.write_bytes(mutate(text, case.mutation, case.seed, binary))
    names = {f"{{{name}}}": str(path) for name, path in seeds.items()} | {"{file}": str(target), "{out}": str(folder)}
    argv = [names.get(part, part) for part in case.command.argv]
    argv = [part.replace("{out}", str(folder)) for part in argv]
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    code: int | None = None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), _time_limit(time_limit_s):
            code = _console_run(argv)
    except _TimeLimitError:
        return Outcome(case, "slow", None, time.perf_counter() - start, f"over {time_limit_s:g} s")
    except BaseException as error:  # anything that escapes is what the fuzzer looks for
        return Outcome(case, "traceback", None, time.perf_counter() - start, f"{type(error).__name__}: {error}"[:500])
    seconds = time.perf_counter() - start
    text = err.getvalue().strip()
    if code == 0:
        return Outcome(case, "ok", 0, seconds)
    if code != 2:
        return Outcome(case, "exit", code, seconds, text[:500])
    if "\n" in text or len(text) > LONGEST_REFUSAL:
        return Outcome(case, "long", 2, seconds, f"{len(text)} characters: {text[:300]}")
    if target.name not in text:
        return Outcome(case, "unnamed", 2, seconds, text)
    return Outcome(case, "refused", 2, seconds)


def _console_run(argv: Sequence[str]) -> int:
    """Run the CLI with its consoles bound to the redirected streams (rich keeps its own file)."""
    from optiloc.cli import _common

    # the consoles' own setting, not their ``file``: that resolves an unset one to the sys.stderr of the
    # moment, and restoring it would bind the console to a stream later replaced (pytest's captures)
    previous = (_common.stdout._file, _common.stderr._file)
    _common.stdout.file, _common.stderr.file = sys.stdout, sys.stderr
    try:
        return _optiloc(argv)
    finally:
        _common.stdout._file, _common.stderr._file = previous


def cases(count: int, seed: int = 0) -> list[Case]:
    """``count`` cases cycling through every command, the mutations drawn at random (reproducibly)."""
    rng = random.Random(seed)
    names = sorted(MUTATIONS)
    return [Case(COMMANDS[k % len(COMMANDS)], rng.choice(names), rng.randrange(2**32)) for k in range(count)]


def run_many(
    count: int, seed: int = 0, time_limit_s: float = TIME_LIMIT_S, progress: Callable[[int], None] | None = None
) -> list[Outcome]:
    """Run ``count`` cases (:func:`cases`) in a scratch folder; their outcomes."""
    with tempfile.TemporaryDirectory(prefix="optiloc-fuzz-") as scratch:
        folder = Path(scratch)
        seeds = make_seeds(folder / "seeds")
        outcomes = []
        for k, case in enumerate(cases(count, seed)):
            outcomes.append(run_case(case, seeds, folder, time_limit_s))
            if progress is not None and (k + 1) % 100 == 0:
                progress(k + 1)
        return outcomes


def summary(outcomes: Sequence[Outcome]) -> dict[str, object]:
    """Counts per category, per format and per mutation, and the first failure of each (category, format)."""
    failures: dict[str, dict[str, object]] = {}
    for outcome in outcomes:
        key = f"{outcome.category} / {outcome.case.command.format}"
        if not outcome.passed and key not in failures:
            failures[key] = {
                "command": " ".join(outcome.case.command.argv),
                "mutation": outcome.case.mutation,
                "seed": outcome.case.seed,
                "detail": outcome.detail,
            }
    return {
        "cases": len(outcomes),
        "categories": dict(Counter(o.category for o in outcomes)),
        "by_format": {f: dict(Counter(o.category for o in outcomes if o.case.command.format == f))
                      for f in sorted({o.case.command.format for o in outcomes})},
        "by_mutation": {m: dict(Counter(o.category for o in outcomes if o.case.mutation == m))
                        for m in sorted({o.case.mutation for o in outcomes})},
        "slowest_s": max((o.seconds for o in outcomes), default=0.0),
        "failures": failures,
    }  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Fuzz optiloc's command line with mutated input files.")
    parser.add_argument("--cases", type=int, default=2000, help="cases to run (default 2000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the cases")
    parser.add_argument("--time-limit", type=float, default=TIME_LIMIT_S, help="seconds a case may run")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    outcomes = run_many(args.cases, args.seed, args.time_limit,
                        lambda done: print(f"{done} cases", file=sys.stderr, flush=True))  # fmt: skip
    document = summary(outcomes) | {"seconds": time.perf_counter() - start}
    print(json.dumps(document, indent=2))
    return 0 if all(o.passed for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
