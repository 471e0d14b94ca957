"""Output folders that never cost a user a file: marked run folders, atomic commits, cleanup.

A run (or comparison) folder is written into a staging folder next to it and renamed into
place only when it is complete. The tool recognises its own folders by a marker file,
:data:`MARKER_NAME`, a small JSON object it writes into every folder it creates, so that:

* ``--out`` may replace a previous run folder of this tool, or fill a new or empty folder;
  any other existing path (a folder without the marker, a file, a symbolic link, ``.``,
  ``..``, an empty name) is refused before any work is done;
* staging folders (``.<name>.geofence-mujoco-staging-<pid>-<random>``) and the previous
  folder during the swap (``.<name>.geofence-mujoco-old-<pid>-<random>``) are recognisable
  by name and marker; those left behind by a killed run are removed, or the previous run is
  restored, by the next run into the same parent folder, and only if the process that made
  them is gone;
* a video outside the run folder (``--video PATH``) replaces ``PATH`` atomically, and only
  if ``PATH`` is a regular file or does not exist.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from geofence_mujoco.errors import OutputError

MARKER_NAME = ".geofence-mujoco-run"
TOOL = "geofence-mujoco"
MARKER = {"tool": TOOL, "format": 1}
MAX_MARKER_BYTES = 4096
"""A marker file larger than this is not ours [bytes]."""
_LEFTOVER = re.compile(rf"^\.(?P<name>.+)\.{TOOL}-(?P<kind>staging|old)-(?P<pid>[0-9]+)-[A-Za-z0-9_]+$")


def unwritable(flag: str, shown: object, err: OSError) -> OutputError:
    """The error for an output that failed to be written (exit 2, like any invalid input)."""
    return OutputError(flag, str(shown), f"cannot be written ({err.strerror or err})")


def is_run_folder(path: Path) -> bool:
    """True if ``path`` is a real folder (not a link) holding this tool's marker."""
    path = Path(path)
    marker = path / MARKER_NAME
    if path.is_symlink() or not path.is_dir() or marker.is_symlink() or not marker.is_file():
        return False
    try:
        with marker.open("rb") as fh:
            data = json.loads(fh.read(MAX_MARKER_BYTES + 1))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(data, dict) and data.get("tool") == TOOL


def check_out_dir(out: str | os.PathLike[str], flag: str = "--out") -> Path:
    """The output folder ``out`` if this tool may write it; refuses anything else.

    Raises:
        OutputError: ``out`` is empty, ``.`` or ``..``; exists and is not a run folder of
            this tool (nor an empty folder); or lies where nothing can be created.
    """
    text = os.fspath(out)
    path = Path(text)
    if not text.strip() or path.name in ("", "..") or "\0" in text:
        raise OutputError(flag, text, "must name a new folder or a previous run folder of this tool")
    if path.is_symlink():
        raise OutputError(flag, text, "is a symbolic link; give the real folder or a new name")
    if path.exists():
        if not path.is_dir():
            raise OutputError(flag, text, "is an existing file; give a new folder name")
        if not is_run_folder(path) and any(path.iterdir()):
            raise OutputError(
                flag,
                text,
                f"is a folder that this tool did not create (no {MARKER_NAME} marker); it is never "
                "replaced: give a new folder name, or remove it yourself",
            )
    check_creatable(path.parent, flag, text)
    return path


def check_creatable(folder: Path, flag: str, shown: str) -> None:
    """Refuse if ``folder`` can neither be written nor created (below a file, no permission)."""
    probe = Path(os.path.abspath(folder))
    while not probe.exists():
        if probe.is_symlink():
            raise OutputError(flag, shown, f"lies below a broken symbolic link ({probe})")
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(flag, shown, f"lies below {probe}, which is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(flag, shown, f"cannot be written: no write permission in {probe}")


def check_video_path(video: str | os.PathLike[str]) -> Path:
    """A ``--video`` path that may be written: ends in .mp4, is a regular file or new.

    Raises:
        OutputError: another suffix, an existing folder or link, or an unwritable place.
    """
    text = os.fspath(video)
    path = Path(text)
    if path.suffix != ".mp4" or "\0" in text:
        raise OutputError("--video", text, "must be a file path ending in .mp4")
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise OutputError("--video", text, "exists and is not a regular file; give a file name")
    check_creatable(path.parent, "--video", text)
    return path


def inside(path: Path, folder: Path) -> Path | None:
    """``path`` relative to ``folder`` if it lies inside it (lexically), else None."""
    p, f = os.path.abspath(path), os.path.abspath(folder)
    if p != f and os.path.commonpath([p, f]) == f:
        return Path(os.path.relpath(p, f))
    return None


def video_destination(
    flag: Path | None, scenario_path: str, out_dir: Path, default_name: str
) -> tuple[Path, Path | None]:
    """Where a video goes: (path inside the run folder, external path or None).

    ``flag`` (``--video``) may point anywhere; a scenario's ``video.path`` is relative to the
    run folder (validated in :mod:`geofence_mujoco.scenario`). A video inside the run
    folder is rendered into the staging folder, so it is committed with it.
    """
    if flag is not None:
        rel = inside(flag, out_dir)
        return (rel, None) if rel is not None else (Path(default_name), flag)
    return Path(scenario_path or default_name), None


def place_file(source: Path, target: Path) -> None:
    """Move ``source`` to ``target`` atomically (copy beside it, then rename over it).

    Raises:
        OutputError: the copy or rename failed (``target`` is left as it was).
    """
    tmp = target.with_name(f".{target.name}.{TOOL}-tmp-{os.getpid()}")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, tmp)
        os.replace(tmp, target)
        source.unlink()
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise unwritable("--video", target, err) from None


def clean_leftovers(parent: Path) -> list[Path]:
    """Remove staging folders of dead runs in ``parent``; restore a previous run if it is missing.

    Only entries whose name matches this tool's staging pattern, that are real folders with
    the marker, and whose process id is not alive are touched.

    Returns:
        The entries removed or restored.
    """
    touched = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return touched
    for entry in entries:
        match = _LEFTOVER.match(entry.name)
        if match is None or not is_run_folder(Path(entry.path)) or _alive(int(match["pid"])):
            continue
        original = Path(parent) / match["name"]
        try:
            if match["kind"] == "old" and not os.path.lexists(original):
                os.replace(entry.path, original)
            else:
                shutil.rmtree(entry.path)
        except OSError:
            continue
        touched.append(Path(entry.path))
    return touched


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def write_marker(folder: Path) -> None:
    """Write this tool's marker into ``folder``."""
    (Path(folder) / MARKER_NAME).write_text(json.dumps(MARKER) + "\n", encoding="utf-8")


@contextmanager
def atomic_directory(target: Path, flag: str = "--out") -> Iterator[Path]:
    """Yield a marked staging folder that replaces ``target`` only if the block succeeds.

    A failed run leaves no half-written folder, an older complete run at ``target`` is kept
    until the new one is ready, and nothing but a run folder of this tool (or an empty
    folder) is ever replaced.

    Raises:
        OutputError: ``target`` may not be replaced (see :func:`check_out_dir`) or the
            folder cannot be written.
    """
    target = check_out_dir(target, flag)
    parent = target.parent
    prefix = f".{target.name}.{TOOL}-"
    try:
        parent.mkdir(parents=True, exist_ok=True)
        clean_leftovers(parent)
        staging = Path(tempfile.mkdtemp(prefix=f"{prefix}staging-{os.getpid()}-", dir=parent))
        write_marker(staging)
        umask = os.umask(0)
        os.umask(umask)
        staging.chmod(0o777 & ~umask)
    except OSError as err:
        raise unwritable(flag, target, err) from None
    try:
        yield staging
        check_out_dir(target, flag)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    old = None
    try:
        if os.path.lexists(target):
            old = Path(tempfile.mkdtemp(prefix=f"{prefix}old-{os.getpid()}-", dir=parent))
            os.replace(target, old)
        os.replace(staging, target)
    except OSError as err:
        if old is not None and not os.path.lexists(target):
            os.replace(old, target)
        shutil.rmtree(staging, ignore_errors=True)
        raise unwritable(flag, target, err) from None
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def lock_path(target: Path) -> Path:
    """The lock file that guards ``target``: beside it, so it outlives an atomic swap of ``target``."""
    target = Path(target)
    return target.parent / f".{target.name}.{TOOL}-lock"


@contextmanager
def folder_lock(lock_file: Path, flag: str, shown: object) -> Iterator[None]:
    """Hold an exclusive, non-blocking lock on ``lock_file`` for the block; refuse a second holder.

    Two processes writing one output folder would overwrite each other's files, so the second
    is refused at once with one line. The lock is ``fcntl.flock`` on a small file this tool
    creates and removes; the kernel drops it when the process dies, so a killed run never
    leaves a folder locked. The file is unlinked on release while still held, and an acquirer
    checks that the file it locked is still the one at ``lock_file`` (else it retries), so a
    release racing an acquire never lets two holders in.

    Raises:
        OutputError: another process holds the lock, or the lock file cannot be created.
    """
    lock_file = Path(lock_file)
    while True:
        try:
            fd = os.open(lock_file, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o644)
        except OSError as err:
            raise unwritable(flag, shown, err) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            os.close(fd)
            if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise OutputError(
                    flag, str(shown), "is being written by another geofence-mujoco process; wait for it"
                ) from None
            raise unwritable(flag, shown, err) from None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock_file, follow_symlinks=False))
        except OSError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with suppress(OSError):
            os.unlink(lock_file)
        os.close(fd)
