"""The exceptions optiloc raises for bad input.

Every error a user can cause (a malformed file, a NaN coordinate, a negative height, an impossible
field of view) is an :class:`OptilocError`. The command line turns one into a single readable line
and exit code 2; library users catch the class they care about.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["FieldError", "FileFormatError", "InputError", "OptilocError", "OutputError", "shorten"]

_WHERE = 80
"""Characters a field path or line reference keeps in a message."""
_MESSAGE = 240
"""Characters the description of a problem keeps."""
_WORD = 120
"""Characters a single word keeps: a file's own text quoted in a message (a 200,000-character field,
brackets thousands deep) is cut to its start and end."""


def _clip(text: str, limit: int) -> str:
    if len(text) <= limit:
        return text
    head = (limit - 3) * 2 // 3
    return text[:head] + "..." + text[len(text) - (limit - 3 - head) :]


def shorten(text: str, limit: int, word: int = _WORD) -> str:
    """``text`` on one line (every run of whitespace a single space), each word at most ``word``
    characters and the whole at most ``limit``: what is longer keeps its start and end around ``...``."""
    return _clip(" ".join(_clip(part, word) for part in str(text).split()), limit)


class OptilocError(Exception):
    """Base class of every error optiloc raises on purpose."""


class InputError(OptilocError, ValueError):
    """A value is out of range, of the wrong shape, or inconsistent with another value."""


class FieldError(InputError):
    """A field of a structured input (a scene's trajectory, a camera's parameters) is wrong.

    The field path is kept apart from the message, so that a reader of a file can name the file and
    the field in a :class:`FileFormatError`.

    Parameters
    ----------
    field : str
        The field path (``"trajectory[0].move_s"``).
    message : str
        What is wrong and what was expected.
    owner : str, optional
        What the field belongs to (``"camera"``), put before the field in the text.
    """

    def __init__(self, field: str, message: str, owner: str = "") -> None:
        field, message = shorten(field, _WHERE, _WHERE), shorten(message, _MESSAGE)
        self.field = field
        self.message = message
        super().__init__(f"{owner}: {field}: {message}" if owner else f"{field}: {message}")


class FileFormatError(InputError):
    """A file cannot be read as what it claims to be.

    Parameters
    ----------
    path : str or Path
        The file.
    where : str
        Where in the file: a line (``"line 4"``) or a field path (``"beacons[2].x_m"``); empty when
        the problem concerns the whole file.
    message : str
        What is wrong and what was expected.
    """

    def __init__(self, path: str | Path, where: str, message: str) -> None:
        where, message = shorten(where, _WHERE, _WHERE), shorten(message, _MESSAGE)
        self.path = str(path)
        self.where = where
        self.message = message
        location = f"{self.path}: {where}" if where else self.path
        super().__init__(f"{location}: {message}")


class OutputError(OptilocError):
    """A result cannot be written: an unwritable path, a folder, an unknown figure format.

    Parameters
    ----------
    path : str or Path
        The file that was to be written.
    message : str
        What is wrong and what was expected.
    """

    def __init__(self, path: str | Path, message: str) -> None:
        self.path = str(path)
        self.message = message
        super().__init__(f"{self.path}: {message}")
