"""Reading the text files a user gives (study files, stage TOML, LF_DEM output) as UTF-8.

Every text input is decoded strictly, so a stray latin-1 byte in a comment or a
binary file given by mistake is one :class:`~forcespace.errors.DataFormatError`
naming the file, the byte offset and its line, never a ``UnicodeDecodeError``
traceback.

>>> try:
...     decode_utf8(b"name = 'x'\\n# caf\\xe9\\n", "study.toml", "study file")
... except DataFormatError as exc:
...     print(exc)
study.toml: study file is not UTF-8 text (byte 0xe9 at offset 16, line 2)
"""

from __future__ import annotations

from pathlib import Path

from forcespace.errors import DataFormatError

__all__ = ["decode_utf8", "read_text"]


def decode_utf8(data: bytes, path: str | Path, what: str = "file") -> str:
    """``data`` decoded as UTF-8, or a :class:`DataFormatError` naming ``path`` and the offset."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise DataFormatError(
            f"{path}: {what} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
            f"{exc.start}, line {line})"
        ) from None


def read_text(path: str | Path, what: str = "file") -> str:
    """The text of ``path`` (strict UTF-8); errors name the file (:func:`decode_utf8`).

    An unreadable file (missing, a folder, permission denied) is a
    :class:`DataFormatError` naming it and the reason.
    """
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise DataFormatError(f"{path}: cannot read {what} ({reason})") from exc
    return decode_utf8(data, path, what)
