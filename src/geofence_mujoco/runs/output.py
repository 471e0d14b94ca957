"""Output folders that never cost a user a file: marked run folders, atomic commits, cleanup.

A run (or comparison, or map) folder is written into a staging folder next to it and
renamed into place only when it is complete. The tool recognises its own folders by a
marker file, :data:`MARKER_NAME`, a small JSON object it writes into every folder it
creates. The marker of a finished folder holds a manifest: every file the tool wrote
there, with its size and SHA-256. So:

* ``--out`` may fill a new or empty folder, or replace a previous run folder of this tool
  whose contents are exactly its manifest. A folder holding anything else (a file the user
  added, a product the user edited, a copied or forged marker) is refused before any work
  is done, with one line naming what is in the way; nothing a user keeps is ever deleted.
  A marker of the first format (no manifest) makes a folder replaceable only if the marker
  is all it holds.
* ``--out`` is refused up front where it cannot be or must not be replaced: a file, a
  symbolic link, a mount point, the current folder or one above it, the home folder or one
  above it, the filesystem root, a name longer than the file system allows. A ``..`` in the
  path is resolved first, so no folder is created on the way and then abandoned.
* one lock file beside the target (:func:`lock_path`) lets only one process write it.
* staging folders (``.<name>.geofence-mujoco-staging-<pid>-<random>``) and the previous
  folder during the swap (``.<name>.geofence-mujoco-old-<pid>-<random>``, which holds the
  previous folder as ``previous`` and the name to restore it to) are removed, or the
  previous run is restored, by the next run into the same parent folder, and only if the
  process that made them is gone and their marker binds them (it names the folder it lies
  in, or its manifest matches). ``<name>`` is shortened so that these names fit the file
  system's limit whatever the target's length.
* a video outside the run folder (``--video PATH``) replaces ``PATH`` atomically, and only
  if ``PATH`` is a regular file or does not exist.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path, PurePosixPath
from typing import NamedTuple

from geofence_mujoco.errors import OutputError

MARKER_NAME = ".geofence-mujoco-run"
TOOL = "geofence-mujoco"
FORMAT = 2
"""The marker format this version writes: a manifest of the folder's files."""
LEGACY_FORMAT = 1
"""The marker format of earlier versions: no manifest."""
MAX_MARKER_BYTES = 1 << 20
"""A marker file larger than this is not ours [bytes]."""
NAME_MAX_BYTES = 255
"""Longest file name where the file system does not say [bytes] (POSIX NAME_MAX on Linux, macOS)."""
NAME_MAX_BYTES_FLOOR = 14
"""Names this short fit every file system (POSIX _POSIX_NAME_MAX) [bytes]."""
TEMP_SUFFIX_CHARS = 8
"""Length of the random part :func:`tempfile.mkdtemp` appends [characters]."""
NAME_HASH_CHARS = 8
"""Hex digits of the name's SHA-256 kept when a name is shortened [characters]."""
MAX_SHOWN_ENTRIES = 3
"""Entries named in a refusal before the rest is counted [-]."""
PREVIOUS = "previous"
"""Name of the previous folder inside an ``old`` leftover."""
_LEFTOVER = re.compile(rf"^\.(?P<name>.+)\.{TOOL}-(?P<kind>staging|old)-(?P<pid>[0-9]+)-[A-Za-z0-9_]+$")
_HASH_CHUNK_BYTES = 1 << 20


RUNS_ROOT = Path("runs")
"""Where ``run`` and ``compare`` write by default (``runs/<name>/``, ``runs/<name>-compare/``)."""
SWEEPS_ROOT = RUNS_ROOT / "sweeps"
"""Where ``sweep`` writes by default (``runs/sweeps/<name>/``)."""
MAPS_ROOT = RUNS_ROOT / "maps"
"""Where ``map`` writes by default (``runs/maps/<name>/``)."""
COMPARE_SUFFIX = "-compare"
"""Appended to the scenario's name for the default folder of ``compare``."""
RESERVED_SUFFIX = "-run"
"""Appended to a default run folder whose name is that of the default sweep or map root."""


def default_out(name: str, suffix: str = "") -> Path:
    """The default folder of ``run`` (``suffix`` empty) or ``compare`` (:data:`COMPARE_SUFFIX`).

    ``runs/<name><suffix>``, except where that is the default sweep root (:data:`SWEEPS_ROOT`),
    the map root (:data:`MAPS_ROOT`), or, for a run, a name ending in :data:`COMPARE_SUFFIX`
    (the default folder of another scenario's comparison), compared the way a case-insensitive
    file system would; then :data:`RESERVED_SUFFIX` is appended, so that the default folders of
    runs, comparisons, sweeps and maps never land in each other.
    """
    folder = f"{name}{suffix}"
    reserved = _fold(folder) in {_fold(SWEEPS_ROOT.name), _fold(MAPS_ROOT.name)}
    if reserved or (not suffix and _fold(folder).endswith(COMPARE_SUFFIX)):
        folder += RESERVED_SUFFIX
    return RUNS_ROOT / folder


def _fold(name: str) -> str:
    """``name`` as a case-insensitive file system compares it (trailing dots and spaces dropped)."""
    return name.rstrip(" .").casefold()


def unwritable(flag: str, shown: object, err: OSError) -> OutputError:
    """The error for an output that failed to be written (exit 2, like any invalid input)."""
    return OutputError(flag, str(shown), f"cannot be written ({err.strerror or err})")


# --- markers and manifests -------------------------------------------------------------------


def read_marker(folder: Path) -> dict | None:
    """The marker of ``folder`` (a real folder, not a link), or None if it has none of ours."""
    folder = Path(folder)
    marker = folder / MARKER_NAME
    if folder.is_symlink() or not folder.is_dir() or marker.is_symlink() or not marker.is_file():
        return None
    try:
        with marker.open("rb") as fh:
            data = json.loads(fh.read(MAX_MARKER_BYTES + 1))
    except (OSError, ValueError, RecursionError):
        return None
    return data if isinstance(data, dict) and data.get("tool") == TOOL else None


def is_run_folder(path: Path) -> bool:
    """True if ``path`` is a real folder (not a link) holding this tool's marker (any format)."""
    return read_marker(path) is not None


def write_marker(folder: Path, **fields: object) -> None:
    """Write this tool's marker (format :data:`FORMAT`, plus ``fields``) into ``folder``."""
    text = json.dumps({"tool": TOOL, "format": FORMAT, **fields}, sort_keys=True)
    (Path(folder) / MARKER_NAME).write_text(text + "\n", encoding="utf-8")


def file_digest(path: Path) -> str:
    """SHA-256 of the bytes of ``path`` (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_HASH_CHUNK_BYTES):
            digest.update(chunk)
    return digest.hexdigest()


def manifest(folder: Path) -> dict[str, list]:
    """Every regular file below ``folder`` but its marker: ``{posix path: [size, sha256]}``."""
    files = {}
    for dirpath, _dirs, names in os.walk(folder):
        for name in names:
            path = Path(dirpath) / name
            rel = path.relative_to(folder).as_posix()
            if rel != MARKER_NAME and path.is_file() and not path.is_symlink():
                files[rel] = [path.stat().st_size, file_digest(path)]
    return files


def _valid_manifest(files: object) -> bool:
    if not isinstance(files, dict):
        return False
    for rel, entry in files.items():
        parts = PurePosixPath(rel).parts if isinstance(rel, str) else ()
        if not parts or rel.startswith("/") or ".." in parts or rel == MARKER_NAME:
            return False
        if not (isinstance(entry, list) and len(entry) == 2 and isinstance(entry[0], int)):
            return False
        if not isinstance(entry[1], str):
            return False
    return True


def foreign_entries(folder: Path, files: dict[str, list]) -> list[str]:
    """What in ``folder`` the manifest ``files`` does not account for, as posix paths.

    A file that is not listed, or whose size or SHA-256 differs (the user edited it), a
    folder that holds no listed file, a link or anything else is foreign; a listed file
    that is missing is not (nothing of the user's is at stake).
    """
    folders = {str(p) for rel in files for p in PurePosixPath(rel).parents if str(p) != "."}
    foreign = []
    stack = [(Path(folder), "")]
    while stack:
        here, prefix = stack.pop()
        try:
            entries = sorted(os.scandir(here), key=lambda e: e.name)
        except OSError:
            foreign.append(prefix.rstrip("/") or ".")
            continue
        for entry in entries:
            rel = prefix + entry.name
            if rel == MARKER_NAME:
                continue
            if entry.is_dir(follow_symlinks=False) and rel in folders:
                stack.append((Path(entry.path), rel + "/"))
            elif not (entry.is_file(follow_symlinks=False) and _unchanged(Path(entry.path), files.get(rel))):
                foreign.append(rel)
    return sorted(foreign)


def _unchanged(path: Path, entry: list | None) -> bool:
    if entry is None:
        return False
    try:
        return path.stat().st_size == entry[0] and file_digest(path) == entry[1]
    except OSError:
        return False


def replace_refusal(folder: Path) -> str | None:
    """Why the existing folder ``folder`` may not be replaced, or None if it may.

    It may be replaced if it is empty, or if its marker's manifest accounts for everything
    in it (:func:`foreign_entries`), or if a marker without manifest (format 1) is all it holds.
    """
    marker = read_marker(folder)
    try:
        content = sorted(entry.name for entry in os.scandir(folder))
    except OSError as err:
        return f"cannot be read ({err.strerror or err})"
    if not content:
        return None
    if marker is None:
        return (
            f"is a folder that this tool did not create (no {MARKER_NAME} marker); it is never "
            "replaced: give a new folder name, or remove it yourself"
        )
    if content == [MARKER_NAME]:
        return None
    files = marker.get("files")
    if marker.get("format") != FORMAT or not _valid_manifest(files):
        return (
            f"has a marker of an older geofence-mujoco (format {marker.get('format')!s:.10}) that does not "
            "list the files it wrote, so the folder is never replaced: move what you keep out of it "
            "and remove it yourself, or give a new folder name"
        )
    foreign = foreign_entries(folder, files)
    if not foreign:
        return None
    shown = ", ".join(foreign[:MAX_SHOWN_ENTRIES])
    more = f" and {len(foreign) - MAX_SHOWN_ENTRIES} more" if len(foreign) > MAX_SHOWN_ENTRIES else ""
    return (
        f"holds what this tool did not write there or what was changed since ({shown}{more}); it is "
        "never deleted, so the folder is not replaced: move those out, or give a new folder name"
    )


# --- checks before any work ------------------------------------------------------------------


def resolve_dots(path: Path) -> Path:
    """``path`` with ``..`` components resolved the way the OS would (symbolic links first)."""
    if ".." not in path.parts:
        return path
    return Path(os.path.realpath(path.parent)) / path.name


def check_out_dir(out: str | os.PathLike[str], flag: str = "--out") -> Path:
    """The output folder ``out`` if this tool may write it; refuses anything else.

    Returns:
        ``out`` as a path, its ``..`` components resolved (:func:`resolve_dots`).

    Raises:
        OutputError: ``out`` is empty, ``.`` or ``..``; a link, a file, a mount point, the
            current or home folder or one above them; an existing folder that may not be
            replaced (:func:`replace_refusal`); a name too long; or lies where nothing can be
            created.
    """
    text = os.fspath(out)
    path = Path(text)
    if not text.strip() or path.name in ("", "..") or "\0" in text:
        raise OutputError(flag, text, "must name a new folder or a previous run folder of this tool")
    try:
        return _check_out_path(path, flag, text)
    except OSError as err:
        raise unwritable(flag, text, err) from None


def _check_out_path(path: Path, flag: str, text: str) -> Path:
    for part in path.parts:
        check_name_length(Path(part), flag, text)
    path = resolve_dots(path)
    if path.is_symlink():
        raise OutputError(flag, text, "is a symbolic link; give the real folder or a new name")
    _check_not_home(path, flag, text)
    check_creatable(path.parent, flag, text)
    if path.exists():
        if not path.is_dir():
            raise OutputError(flag, text, "is an existing file; give a new folder name")
        if os.path.ismount(path):
            raise OutputError(flag, text, "is a mount point, which cannot be replaced; give a folder in it")
        reason = replace_refusal(path)
        if reason is not None:
            raise OutputError(flag, text, reason)
    return path


def _check_not_home(path: Path, flag: str, shown: str) -> None:
    real = Path(os.path.realpath(path))
    if real == Path(real.anchor):
        raise OutputError(flag, shown, "is the filesystem root; give a new folder name")
    places = {"the current folder": os.getcwd(), "your home folder": os.path.expanduser("~")}
    for what, place in places.items():
        if not os.path.isabs(place):
            continue
        place = Path(os.path.realpath(place))
        if real == place or real in place.parents:
            raise OutputError(flag, shown, f"is {what} or a folder above it; give a new folder name")


def name_max(folder: Path) -> int:
    """Longest file name in ``folder`` (or its nearest existing ancestor) [bytes]."""
    probe = Path(os.path.abspath(folder))
    try:
        while not os.path.exists(probe) and probe != probe.parent:
            probe = probe.parent
        return int(os.pathconf(probe, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return NAME_MAX_BYTES


def check_name_length(path: Path, flag: str, shown: str) -> None:
    """Refuse a name longer than the file system allows (checked before any work)."""
    size = len(os.fsencode(path.name))
    if size <= NAME_MAX_BYTES_FLOOR:
        return
    top = name_max(path.parent)
    if size > top:
        raise OutputError(flag, shown, f"has a name of {size} bytes; this file system allows at most {top}")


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
    """A ``--video`` path that may be written: ends in .mp4, and is new or a video this tool wrote.

    An existing file is replaced only if it carries this tool's MP4 tag
    (:func:`geofence_mujoco.video.encode.written_by_this_tool`): a file of the user's is never
    overwritten.

    Raises:
        OutputError: another suffix, an existing folder, link or file of the user's, or an
            unwritable place.
    """
    text = os.fspath(video)
    path = Path(text)
    if path.suffix != ".mp4" or "\0" in text:
        raise OutputError("--video", text, "must be a file path ending in .mp4")
    path = resolve_dots(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise OutputError("--video", text, "exists and is not a regular file; give a file name")
    from geofence_mujoco.video.encode import written_by_this_tool

    if path.exists() and not written_by_this_tool(path):
        raise OutputError(
            "--video",
            text,
            "is an existing file this tool did not write; it is never replaced: give a new name",
        )
    check_creatable(path.parent, "--video", text)
    check_name_length(path, "--video", text)
    return path


def check_beside_products(rel: Path, products: list[str], flag: str, shown: object) -> None:
    """Refuse a file ``rel`` inside the output folder that is, or lies below, one of its products.

    Args:
        rel: the path relative to the output folder.
        products: posix paths of the files the folder's writer writes (the marker is added).
    """
    taken = {*products, MARKER_NAME}
    rel_posix = PurePosixPath(rel.as_posix())
    for part in (rel_posix, *rel_posix.parents):
        if str(part) in taken:
            raise OutputError(
                flag,
                str(shown),
                f"would pass through {part}, a file this tool writes into the output folder; "
                "choose another name",
            )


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
    run folder (validated in :mod:`geofence_mujoco.config.schema`). A video inside the run
    folder is rendered into the staging folder, so it is committed with it.
    """
    if flag is not None:
        rel = inside(flag, out_dir)
        return (rel, None) if rel is not None else (Path(default_name), flag)
    return Path(scenario_path or default_name), None


class OutputPlan(NamedTuple):
    """Where a run's or comparison's products go, checked before anything is simulated."""

    out_dir: Path
    rel_video: Path
    """The video's path inside the output folder (where it is staged)."""
    external_video: Path | None
    """Where ``--video`` sends it outside the folder, or None."""

    @property
    def video_shown(self) -> str:
        """The video's final path, as the summary reports it."""
        return str(self.external_video or self.out_dir / self.rel_video)


def plan_output(
    out_dir: str | os.PathLike[str],
    video_flag: str | os.PathLike[str] | None,
    scenario_video_path: str,
    default_video: str,
    products: list[str],
    *,
    video: bool,
) -> OutputPlan:
    """Check ``out_dir`` (:func:`check_out_dir`) and, when a video is rendered, its path: the
    ``--video`` flag (:func:`check_video_path`) or the scenario's ``video.path``, which must not
    lie through one of the folder's ``products`` (:func:`check_beside_products`).

    Raises:
        OutputError: any of them may not or cannot be written.
    """
    folder = check_out_dir(out_dir)
    flag = None if video_flag is None else check_video_path(video_flag)
    rel_video, external_video = video_destination(flag, scenario_video_path, folder, default_video)
    if video:
        named, shown = ("video.path", scenario_video_path) if flag is None else ("--video", flag)
        check_beside_products(rel_video, products, named, shown)
    return OutputPlan(folder, rel_video, external_video)


def short_tag(name: str, reserve_bytes: int, limit_bytes: int = NAME_MAX_BYTES) -> str:
    """``name``, or its head and a hash of it, so that ``reserve_bytes`` more still fit ``limit_bytes``."""
    raw = os.fsencode(name)
    room = limit_bytes - reserve_bytes
    if len(raw) <= room:
        return name
    tag = "~" + hashlib.sha256(raw).hexdigest()[:NAME_HASH_CHARS]
    head = raw[: max(room - len(tag), 1)].decode("utf-8", errors="ignore")
    return head + tag


def place_file(source: Path, target: Path) -> None:
    """Move ``source`` to ``target`` atomically (copy beside it, then rename over it).

    Raises:
        OutputError: the copy or rename failed (``target`` is left as it was).
    """
    tail = f".{TOOL}-tmp-{os.getpid()}"
    tmp = target.with_name(f".{short_tag(target.name, len(tail) + 1)}{tail}")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, tmp)
        os.replace(tmp, target)
        source.unlink()
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise unwritable("--video", target, err) from None


# --- leftovers of killed runs ----------------------------------------------------------------


def clean_leftovers(parent: Path) -> list[Path]:
    """Remove staging folders of dead runs in ``parent``; restore a previous run if it is missing.

    Only entries whose name matches this tool's staging pattern, whose process id is not
    alive and whose marker binds them are touched: a staging folder whose marker names
    it, or whose manifest accounts for all it holds; an ``old`` folder whose marker names
    it (its ``previous`` goes back to the recorded name, or is removed if that name is taken
    again and :func:`replace_refusal` allows). An ``old`` folder of the first marker format
    is only renamed back to a missing original; nothing else of that format is touched.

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
        marker = read_marker(Path(entry.path)) if match is not None else None
        if marker is None or _alive(int(match["pid"])):
            continue
        with suppress(OSError):
            if _clean_one(Path(entry.path), match, marker):
                touched.append(Path(entry.path))
    return touched


def _clean_one(path: Path, match: re.Match, marker: dict) -> bool:
    parent = path.parent
    if marker.get("format") != FORMAT:
        original = parent / match["name"]
        if match["kind"] == "old" and not os.path.lexists(original):
            os.replace(path, original)
            return True
        return False
    if marker.get("self") != path.name and not (
        "files" in marker and _valid_manifest(marker["files"]) and not foreign_entries(path, marker["files"])
    ):
        return False
    if match["kind"] == "staging" or marker.get("kind") != "old":
        shutil.rmtree(path)
        return True
    previous, name = path / PREVIOUS, marker.get("name")
    if os.path.lexists(previous):
        if not isinstance(name, str) or not name or "/" in name or name in (".", ".."):
            return False
        if not os.path.lexists(parent / name):
            os.replace(previous, parent / name)
        elif replace_refusal(previous) is None:
            shutil.rmtree(previous)
        else:
            return False
    if sorted(os.listdir(path)) != [MARKER_NAME]:
        return False
    shutil.rmtree(path)
    return True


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


# --- the atomic folder -----------------------------------------------------------------------


def _leftover_prefix(target: Path, kind: str) -> str:
    tail = f".{TOOL}-{kind}-{os.getpid()}-"
    room = name_max(target.parent)
    return f".{short_tag(target.name, 1 + len(tail) + TEMP_SUFFIX_CHARS, room)}{tail}"


def _make_parents(folder: Path, flag: str, shown: object) -> list[Path]:
    """Create ``folder`` and its missing ancestors; return those created, deepest first."""
    missing = []
    probe = Path(os.path.abspath(folder))
    while not probe.exists():
        missing.append(probe)
        probe = probe.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        _remove_empty(missing)
        raise unwritable(flag, shown, err) from None
    return missing


def _remove_empty(folders: list[Path]) -> None:
    for folder in folders:
        with suppress(OSError):
            folder.rmdir()


@contextmanager
def atomic_directory(target: Path, flag: str = "--out") -> Iterator[Path]:
    """Yield a marked staging folder that replaces ``target`` only if the block succeeds.

    The whole block runs under :func:`folder_lock` on :func:`lock_path` of ``target``, so a
    second process writing the same folder is refused at once. A failed run leaves no
    half-written folder and none of the parent folders it created; an older complete run at
    ``target`` is kept until the new one is ready, and nothing but a folder that
    :func:`replace_refusal` allows (checked again just before the swap) is ever replaced. An
    OS error while the block writes into the staging folder (a full disk) is an
    :class:`OutputError`.

    Raises:
        OutputError: ``target`` may not be replaced (see :func:`check_out_dir`), is being
            written by another process, or cannot be written.
    """
    target = check_out_dir(target, flag)
    created = _make_parents(target.parent, flag, target)
    committed = False
    try:
        with folder_lock(lock_path(target), flag, target):
            with _staged(target, flag) as staging:
                yield staging
            committed = True
    finally:
        if not committed:
            _remove_empty(created)


@contextmanager
def _staged(target: Path, flag: str) -> Iterator[Path]:
    parent = target.parent
    try:
        clean_leftovers(parent)
        staging = Path(tempfile.mkdtemp(prefix=_leftover_prefix(target, "staging"), dir=parent))
    except OSError as err:
        raise unwritable(flag, target, err) from None
    try:
        write_marker(staging, kind="staging", self=staging.name)
        umask = os.umask(0)
        os.umask(umask)
        staging.chmod(0o777 & ~umask)
        yield staging
        write_marker(staging, files=manifest(staging))
        check_out_dir(target, flag)
        _swap(staging, target)
    except OSError as err:
        shutil.rmtree(staging, ignore_errors=True)
        raise unwritable(flag, target, err) from None
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _swap(staging: Path, target: Path) -> None:
    """Rename ``staging`` to ``target``; a previous ``target`` waits in an ``old`` folder until then."""
    if not os.path.lexists(target):
        os.replace(staging, target)
        return
    old = Path(tempfile.mkdtemp(prefix=_leftover_prefix(target, "old"), dir=target.parent))
    try:
        write_marker(old, kind="old", self=old.name, name=target.name)
        os.replace(target, old / PREVIOUS)
    except OSError:
        shutil.rmtree(old, ignore_errors=True)
        raise
    try:
        os.replace(staging, target)
    except OSError:
        os.replace(old / PREVIOUS, target)
        shutil.rmtree(old, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)


def lock_path(target: Path) -> Path:
    """The lock file that guards ``target``: beside it, so it outlives an atomic swap of ``target``."""
    target = Path(target)
    tail = f".{TOOL}-lock"
    return target.parent / f".{short_tag(target.name, 1 + len(tail), name_max(target.parent))}{tail}"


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
