"""Reading and writing text files with errors that name the file."""

from __future__ import annotations

from pathlib import Path

from optiloc.errors import FileFormatError, OutputError

__all__ = ["read_text", "write_text"]


def read_text(path: Path) -> str:
    """The file's text (UTF-8; a byte-order mark, as Excel writes, is dropped).

    Raises
    ------
    FileFormatError
        The file is missing or cannot be read.
    """
    try:
        return path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise FileFormatError(path, "", "no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise FileFormatError(path, "", f"cannot read the file: {error}") from None


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8), creating missing parent folders; return the path.

    Raises
    ------
    OutputError
        The path is a folder or cannot be written.
    """
    if path.is_dir():
        raise OutputError(path, "is a folder; expected a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise OutputError(path, f"cannot write the file: {error.strerror or error}") from None
    return path
