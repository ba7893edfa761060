"""README's "A tour of the command line" runs as written, top to bottom, in an empty folder.

The tour's shell blocks are cut into commands (a backslash continues a line; a here-document belongs
to the command that opens it). A command reads the files it names (arguments with a file suffix) and
writes those after ``-o``, ``--output``, ``--plot``, ``--csv``, ``--truth``, ``--imu`` or ``>`` (a Python
here-document: the file its ``save_*`` call names). Every file read must have been written by an
earlier command, no two commands may write the same file, and every command must exit 0.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sysconfig
from dataclasses import dataclass
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
TOUR_HEADING = "## A tour of the command line"
FILE_SUFFIXES = {".yaml", ".yml", ".json", ".csv", ".mkv", ".mp4", ".mov", ".avi", ".png", ".pdf", ".svg"}
OUTPUT_OPTIONS = {"-o", "--output", "--plot", "--csv", "--truth", ">"}
RENDER_OUTPUT_OPTIONS = {"--imu"}
"""Options that name a file ``optiloc render`` writes and other commands read (``track --imu``)."""
HEREDOC = re.compile(r"<<(-?)\s*(['\"]?)(\w+)\2")
SAVED = re.compile(r"save_\w+\(.*[\"']([\w.-]+)[\"']\)\s*$")


@dataclass(frozen=True)
class Command:
    text: str
    """What bash runs: the command line and its here-document, if any."""
    reads: tuple[str, ...]
    writes: tuple[str, ...]


def tour_blocks(readme: str) -> list[str]:
    """The shell blocks of the tour section (```sh, ```bash or ```console)."""
    start = readme.index(TOUR_HEADING)
    end = readme.find("\n## ", start + len(TOUR_HEADING))
    section = readme[start : end if end >= 0 else len(readme)]
    return re.findall(r"^```(?:sh|bash|console)\n(.*?)^```", section, flags=re.S | re.M)


def _is_file(token: str) -> bool:
    return "/" not in token and Path(token).suffix.lower() in FILE_SUFFIXES


def _files(line: str, body: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The files a command line reads and writes (its here-document ``body`` may write one)."""
    tokens = shlex.split(HEREDOC.sub(" ", line), comments=True)
    reads: list[str] = []
    writes: list[str] = []
    outputs = OUTPUT_OPTIONS | (RENDER_OUTPUT_OPTIONS if tokens[1:2] == ["render"] else set())
    for before, token in zip(["", *tokens], tokens, strict=False):
        if not _is_file(token):
            continue
        (writes if before in outputs else reads).append(token)
    for body_line in body.splitlines():
        saved = SAVED.search(body_line)
        if saved and _is_file(saved.group(1)):
            writes.append(saved.group(1))
    return tuple(reads), tuple(writes)


def tour_commands(readme: str) -> list[Command]:
    """The tour's commands in order."""
    commands = []
    for block in tour_blocks(readme):
        lines = block.splitlines()
        index = 0
        while index < len(lines):
            line = lines[index].removeprefix("$ ") if lines[index].startswith("$ ") else lines[index]
            index += 1
            while line.endswith("\\") and index < len(lines):
                line = line[:-1].rstrip() + " " + lines[index].strip()
                index += 1
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            body: list[str] = []
            opened = HEREDOC.search(line.split(" #")[0])
            if opened:
                terminator = opened.group(3)
                while index < len(lines) and (lines[index].strip() if opened.group(1) else lines[index]) != terminator:
                    body.append(lines[index])
                    index += 1
                assert index < len(lines), f"here-document {terminator} of {line!r} is not closed"
                index += 1
            text = "\n".join([line, *body, opened.group(3)]) if opened else line
            reads, writes = _files(line, "\n".join(body))
            commands.append(Command(text, reads, writes))
    return commands


def test_the_tour_reads_only_files_written_before_and_overwrites_none():
    """Static: every file a line reads comes from an earlier line; no two lines write one name."""
    commands = tour_commands(README.read_text(encoding="utf-8"))
    assert len(commands) > 20
    written: dict[str, str] = {}
    for command in commands:
        assert command.text.startswith("optiloc ") or "<<" in command.text or " > " in command.text, command.text
        missing = [name for name in command.reads if name not in written]
        assert not missing, f"{command.text.splitlines()[0]!r} reads {missing}, which no earlier line writes"
        for name in command.writes:
            assert name not in written, f"{name} is written by {written[name]!r} and again by {command.text!r}"
            written[name] = command.text.splitlines()[0]


def test_the_parser_follows_continuations_heredocs_and_redirections():
    readme = (
        f"{TOUR_HEADING}\n\n```sh\n"
        "optiloc a --beacons room.yaml \\\n    --plot a.png   # comment: b.csv\n"
        "cat > b.csv <<'EOF'\nx,y\n1,2\nEOF\n"
        'python - <<\'EOF\'  # c.csv\nsave_it(load("b.csv"), "c.csv")\nEOF\n'
        "sed -e 's/1.0/2.0/' cam.yaml > guess.yaml\n"
        "```\n\n## Next\n\n```sh\noptiloc never\n```\n"
    )
    commands = tour_commands(readme)
    assert [c.text.splitlines()[0] for c in commands] == [
        "optiloc a --beacons room.yaml --plot a.png   # comment: b.csv",
        "cat > b.csv <<'EOF'",
        "python - <<'EOF'  # c.csv",
        "sed -e 's/1.0/2.0/' cam.yaml > guess.yaml",
    ]
    assert [(c.reads, c.writes) for c in commands] == [
        (("room.yaml",), ("a.png",)),
        ((), ("b.csv",)),
        ((), ("c.csv",)),
        (("cam.yaml",), ("guess.yaml",)),
    ]
    assert commands[1].text == "cat > b.csv <<'EOF'\nx,y\n1,2\nEOF"


@pytest.mark.slow
def test_the_tour_runs_top_to_bottom_in_an_empty_folder(tmp_path):
    """Run every tour command with bash -e in an empty folder, the venv's scripts first on PATH (minutes:
    it renders and locates video; a local ``make test`` leaves it out). ``optiloc bench`` is not run."""
    scripts = Path(sysconfig.get_path("scripts"))
    assert (scripts / "optiloc").exists(), f"no optiloc script in {scripts}"
    env = {**os.environ, "PATH": f"{scripts}{os.pathsep}{os.environ.get('PATH', '')}", "MPLBACKEND": "Agg"}
    for command in tour_commands(README.read_text(encoding="utf-8")):
        first = command.text.splitlines()[0]
        if first.startswith("optiloc bench"):  # it measures, tests nothing, and takes minutes: `make bench`
            continue
        missing = [name for name in command.reads if not (tmp_path / name).exists()]
        assert not missing, f"{first!r} reads {missing}, which do not exist when it runs"
        done = subprocess.run(
            ["bash", "-e", "-c", command.text],
            cwd=tmp_path,
            env=env,
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            timeout=1800,
            check=False,
        )
        assert done.returncode == 0, f"{first!r} exited {done.returncode}:\n{done.stderr[-2000:]}"
        absent = [name for name in command.writes if not (tmp_path / name).exists()]
        assert not absent, f"{first!r} did not write {absent}"
