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


SIGNATURE_KEY = "signature"
_SIGNATURE_DOMAIN = b"siege_mj signed file\0"


def canonical_json(payload: Any) -> bytes:
    """``payload`` as JSON with sorted keys and no spaces (no NaN): the bytes a signature covers.

    A JSON file read back with :func:`json.loads` gives the same bytes, whatever its indentation.
    """
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def file_signature(weights: str | Path, metadata: dict[str, Any]) -> str:
    """The signature of a policy file: the hex sha256 over the weights' bytes and the canonical
    JSON of every key of its sidecar ``metadata`` but ``"signature"`` itself.

    It is a checksum, not a secret key's signature: it tells a file edited or damaged after it was
    written (a hand-edited ``action_space``, a truncated ``.pt``) from the file that was written,
    so the loaders refuse the first by name; anyone can re-sign a file on purpose
    (``scripts/ship_checkpoint.py --resign``).
    """
    body = {key: value for key, value in metadata.items() if key != SIGNATURE_KEY}
    digest = hashlib.sha256(_SIGNATURE_DOMAIN)
    digest.update(bytes.fromhex(sha256_file(weights)))
    digest.update(canonical_json(body))
    return digest.hexdigest()


def sign(weights: str | Path, metadata: dict[str, Any]) -> dict[str, Any]:
    """``metadata`` with its ``"signature"`` (:func:`file_signature`) set last."""
    body = {key: value for key, value in metadata.items() if key != SIGNATURE_KEY}
    return {**body, SIGNATURE_KEY: file_signature(weights, body)}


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
