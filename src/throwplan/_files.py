"""Reading the text files a user hands over (robot, scene, plan): every way a file can be
wrong becomes an :class:`~throwplan.errors.InputError` naming the file."""

from __future__ import annotations

from pathlib import Path

from throwplan.errors import InputError

MAX_TEXT_FILE_BYTES = 64 * 1024 * 1024
"""Largest description or plan file read (a 1 kHz plan of a few seconds is ~2 MB)."""


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of a file.

    Args:
        path: The file.
        what: What the file should be, for messages ("robot description", "plan file").

    Raises:
        InputError: when the file does not exist, is a folder, cannot be read, is larger
            than ``MAX_TEXT_FILE_BYTES``, or is not UTF-8 text.
    """
    file = Path(path)
    if not file.exists():
        raise InputError(f"{what} '{file}' does not exist", field=what, value=str(file))
    if file.is_dir():
        raise InputError(f"{what} '{file}' is a folder, not a file", field=what,
                         value=str(file))
    try:
        with file.open("rb") as handle:
            data = handle.read(MAX_TEXT_FILE_BYTES + 1)
    except OSError as error:
        raise InputError(f"{what} '{file}' cannot be read: {error.strerror or error}",
                         field=what, value=str(file)) from None
    if len(data) > MAX_TEXT_FILE_BYTES:
        raise InputError(f"{what} '{file}' is larger than {MAX_TEXT_FILE_BYTES} bytes",
                         field=what, value=str(file))
    if not data.strip():
        raise InputError(f"{what} '{file}' is empty", field=what, value=str(file))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise InputError(f"{what} '{file}' is not UTF-8 text (byte {error.start}: "
                         f"{data[error.start:error.start + 1]!r})", field=what,
                         value=str(file)) from None
    if "\x00" in text:
        raise InputError(f"{what} '{file}' is not a text file (it holds NUL bytes)",
                         field=what, value=str(file))
    return text
