"""File helpers shared by every layer: checksums, atomic writes, saved figures."""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import shutil
import socket
import tempfile
from collections.abc import Callable, Iterator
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


LOCK_NAME = "run.lock"


class FolderLockedError(OSError):
    """Another live process holds the folder's lock file; the message names the file and pid."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


@contextlib.contextmanager
def folder_lock(folder: str | Path, what: str, log: Callable[[str], Any] = print) -> Iterator[Path]:
    """Hold ``folder/run.lock`` (this pid and host, written with ``O_EXCL``) while the block runs,
    so that two runs never write into one folder; removed on the way out.

    A lock of a live process is :class:`FolderLockedError` naming the file, pid and ``what`` was
    running; a lock whose pid is not running on this host (a killed run) is stale: it is taken over,
    with a line to ``log``. A lock of another host cannot be checked and counts as live.
    """
    lock = Path(folder) / LOCK_NAME
    mine = f"{os.getpid()} {socket.gethostname()}\n"
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            try:
                text = lock.read_text()
            except FileNotFoundError:
                continue  # released meanwhile: try again
            fields = text.split()
            pid = int(fields[0]) if fields and fields[0].isdigit() else None
            host = fields[1] if len(fields) > 1 else ""
            here = host == socket.gethostname()
            if pid is not None and (not here or _pid_alive(pid)):
                where = "" if here else f" on host {host}"
                raise FolderLockedError(
                    errno.EBUSY,
                    f"locked by {what} (pid {pid}{where}, still running); wait for it to end or "
                    f"choose another folder (remove the lock only if no such process runs)",
                    str(lock),
                ) from None
            log(
                f"{lock}: stale lock of pid {fields[0] if fields else '?'} (not running): taken over"
            )
            lock.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w") as handle:
            handle.write(mine)
        break
    else:
        raise FolderLockedError(errno.EBUSY, "could not take the lock", str(lock))
    try:
        yield lock
    finally:
        with contextlib.suppress(OSError):
            if lock.read_text() == mine:
                lock.unlink()


def staging_folder(folder: str | Path) -> Path:
    """A new empty hidden sibling of ``folder`` (``.NAME.<pid>.<random>.tmp``) to write an output
    folder into before :func:`commit_folder` puts it in place. Siblings that earlier runs left
    (killed before they could clean up: their pid is not running) are removed here."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(folder))
    make_folder(folder.parent)
    for stale in folder.parent.glob(f".{folder.name}.*.tmp"):
        pid = stale.name.removeprefix(f".{folder.name}.").split(".")[0]
        if pid.isdigit() and not _pid_alive(int(pid)):
            shutil.rmtree(stale, ignore_errors=True)
    prefix = f".{folder.name}.{os.getpid()}."
    return Path(tempfile.mkdtemp(prefix=prefix, suffix=".tmp", dir=folder.parent))


def commit_folder(
    staged: Path, folder: str | Path, own: Callable[[str], bool] = lambda _: False
) -> Path:
    """Put the :func:`staging_folder` ``staged`` in the place of ``folder``.

    Entries of the old folder that ``staged`` does not hold are carried over, unless ``own(name)``
    says they are the command's own outputs (an old run's video, which a ``--no-video`` run does
    not write): files a user keeps in the folder are never deleted, and no old output stays beside
    the new ones. Two renames, not one (``os.replace`` cannot put a folder over a non-empty one):
    between them ``folder`` is missing for an instant, never mixed; an interruption puts the old
    folder back.
    """
    folder = Path(folder)
    old: Path | None = None
    carried: list[str] = []
    try:
        os.chmod(staged, 0o755)  # mkdtemp makes it 0700; reports are for everyone to read
        if folder.exists():
            written = {entry.name for entry in staged.iterdir()}
            for entry in sorted(folder.iterdir()):
                if entry.name not in written and not own(entry.name):
                    os.replace(entry, staged / entry.name)
                    carried.append(entry.name)
            old = Path(
                tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".old", dir=folder.parent)
            )
            os.replace(folder, old / folder.name)
        os.replace(staged, folder)
    except BaseException:
        if old is not None and not folder.exists():  # interrupted between the two renames
            os.replace(old / folder.name, folder)
        for name in carried:  # back where they were
            if (staged / name).exists() or (staged / name).is_symlink():
                os.replace(staged / name, folder / name)
        shutil.rmtree(staged, ignore_errors=True)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return folder


def replace_folder(
    build: Callable[[Path], Any], folder: str | Path, own: Callable[[str], bool] = lambda _: False
) -> Any:
    """Write a whole output folder at once: ``build(tmp)`` fills a :func:`staging_folder`, which
    :func:`commit_folder` then puts in the place of ``folder``. An interrupted or failed ``build``
    leaves ``folder`` as it was (the old report, or none), never a mix of two runs' files.
    Returns what ``build`` returned."""
    staged = staging_folder(folder)
    try:
        result = build(staged)
    except BaseException:
        shutil.rmtree(staged, ignore_errors=True)
        raise
    commit_folder(staged, folder, own)
    return result
