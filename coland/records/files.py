"""Small file helpers shared by the harness: atomic text writes and reading a user's file with
one clear error message (naming the file) for each way it can fail."""

from __future__ import annotations

import json
import os
import secrets
from pathlib import Path
from typing import Any


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a hidden temporary file in the same folder,
    flushed to disk, then ``os.replace`` (a reader never sees half a file)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # umask applies
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: Path, text: str) -> None:
    """:func:`write_bytes_atomic` of ``text`` in UTF-8 (line endings kept as given)."""
    write_bytes_atomic(path, text.encode("utf-8"))


def read_user_file(path: Path, noun: str, expected: str, error: type[Exception]) -> str:
    """The text of a file the user named; ``error(message)`` naming the file when it is
    missing ("no such <noun>"), a folder ("is a folder, expected <expected>"), unreadable, or
    not UTF-8 text (the line of the first bad byte)."""
    p = Path(path)
    if not p.exists():
        raise error(f"{p}: no such {noun}")
    if p.is_dir():
        raise error(f"{p}: is a folder, expected {expected}")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise error(f"{p}: cannot be read: {exc.strerror or exc}") from None
    return decode_utf8(data, str(p), expected, error)


def decode_utf8(data: bytes, source: str, expected: str, error: type[Exception]) -> str:
    """``data`` as UTF-8 text, or ``error("<source>: not UTF-8 text (byte 0x.. at line N,
    column C), expected <expected>")``."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = line_col(data, exc.start)
        raise error(f"{source}: not UTF-8 text (byte 0x{data[exc.start]:02x} at line {line}, "
                    f"column {col}), expected {expected}") from None


def line_col(data: bytes | str, pos: int) -> tuple[int, int]:
    """1-based line and column of offset ``pos`` in ``data``."""
    nl = b"\n" if isinstance(data, bytes) else "\n"
    line = data.count(nl, 0, pos) + 1  # type: ignore[arg-type]
    return line, pos - (data.rfind(nl, 0, pos) + 1) + 1  # type: ignore[arg-type]


def read_json_file(path: Path, noun: str, expected: str, error: type[Exception]) -> Any:
    """The JSON document in a file the user named, with :func:`read_user_file`'s messages and
    one for an empty file and for text that is not JSON (its line and column; "truncated" when
    the text ends inside a value)."""
    text = read_user_file(path, noun, expected, error)
    return parse_json(text, str(path), expected, error)


def parse_json(text: str, source: str, expected: str, error: type[Exception]) -> Any:
    """``json.loads(text)`` with one-line errors naming ``source`` (see :func:`read_json_file`)."""
    if not text.strip():
        raise error(f"{source}: empty file, expected {expected}")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        if exc.pos >= len(text.rstrip()):
            raise error(f"{source}: not valid JSON: it ends in the middle of a value at line "
                        f"{exc.lineno}, column {exc.colno} (truncated?)") from None
        raise error(f"{source}: not valid JSON at line {exc.lineno}, column {exc.colno}: "
                    f"{exc.msg}") from None
