"""Small file helpers shared by the harness: atomic text writes and reading a user's file with
one clear error message (naming the file) for each way it can fail."""

from __future__ import annotations

import os
import secrets
from pathlib import Path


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
    missing ("no such <noun>"), a folder ("is a folder, expected <expected>") or unreadable."""
    p = Path(path)
    if not p.exists():
        raise error(f"{p}: no such {noun}")
    if p.is_dir():
        raise error(f"{p}: is a folder, expected {expected}")
    try:
        return p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{p}: cannot be read: {exc}") from None
