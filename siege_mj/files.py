"""File helpers shared by every layer: checksums, atomic writes, saved figures."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def make_folder(path: str | Path) -> Path:
    """``path`` as a folder, created with its parents if missing.

    A regular file where the folder should be is ``NotADirectoryError`` naming ``path``, rather
    than pathlib's misleading "File exists".
    """
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(path)) from None
    return path


def prepare_output(path: str | Path) -> Path:
    """``path`` with its folder created, for a file about to be written there.

    Raises an ``OSError`` naming ``path`` where the writing would otherwise fail later, on a
    temporary file's name, or with pathlib's misleading "File exists": ``path`` is a folder
    (``IsADirectoryError``) or its folder is a regular file (``NotADirectoryError``).
    """
    path = Path(path)
    try:
        make_folder(path.parent)
    except NotADirectoryError:
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(path)) from None
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
    return path


def write_json_atomic(path: str | Path, payload: Any) -> Path:
    """Write ``payload`` as JSON to ``path`` via a temporary file and ``os.replace`` (no NaN)."""
    path = prepare_output(path)
    text = json.dumps(payload, indent=1, allow_nan=False) + "\n"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; results files are for everyone to read
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def save_figure(figure: Any, path: str | Path, dpi: int = 90) -> Path:
    """Save a matplotlib figure (PNG, or any format by suffix), creating the folder."""
    path = prepare_output(path)
    figure.savefig(path, dpi=dpi)
    return path
