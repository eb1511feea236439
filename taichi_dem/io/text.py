"""Reading a user's text file (case file, particle CSV) with one-line errors."""
from __future__ import annotations

from pathlib import Path

from ..errors import CaseError


def read_text(path: Path, what: str, fix: str, encoding: str = "utf-8") -> str:
    """The file's text; an unreadable or non-UTF-8 file is a CaseError that starts
    with ``what`` (e.g. "the case file") and ends with ``fix``."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise CaseError(f"cannot read {what} {path}: {exc.strerror}") from None
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        raise CaseError(f"{what} {path} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                        f"{fix}") from None
