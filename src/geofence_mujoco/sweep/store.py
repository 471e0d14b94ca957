"""The results folder of a sweep: rows saved in batches, resumable, one Parquet file at the end.

Layout of ``runs/sweeps/<name>/``:

* ``sweep.json``: the manifest: sweep name, file, number of runs, the plan digest, and every
  file the tool wrote into the folder with its size and SHA-256 (``files``); a folder whose
  digest differs from the sweep being started is never mixed with it;
* ``parts/part-NNNNNN.parquet``: rows as they finish, one file per batch (at most
  :data:`FLUSH_ROWS` rows or :data:`FLUSH_SECONDS` apart), each written to a temporary name,
  listed in the manifest, then renamed, so a killed sweep loses at most the batch in progress
  and never leaves a torn file;
* ``results.parquet``: every row sorted by run index, written when the sweep completes
  (the parts are then removed);
* ``report.json``, ``report.md`` and the figures.

A file is the tool's own only if the manifest lists it with its present size and hash: only
those are read as rows, replaced or deleted. Every row file also carries the plan digest in
its Parquet metadata, and its run indices must lie in the plan, each once. Resuming refuses a
row file in ``parts/`` that is not the tool's own (one from another sweep, a damaged one);
``--restart`` deletes the tool's own row files and keeps any other file, listing it under
``kept`` so that later resumes leave it alone. A product name (``report.md``...) taken by a
file the tool did not write is refused in both cases: it would be overwritten.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import time
from collections.abc import Iterable
from contextlib import suppress
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from geofence_mujoco.errors import ConfigError, OutputError, one_line
from geofence_mujoco.runs.output import TOOL, check_creatable, unwritable

MANIFEST_NAME = "sweep.json"
PARTS_DIR = "parts"
RESULTS_NAME = "results.parquet"
REPORT_NAMES = ("report.json", "report.md", "margin_hist.png", "start_map.png")
"""Products besides the rows, written at the end of every invocation that runs or reports."""
MANIFEST_FORMAT = 2
"""Format 2 lists the files written (format 1 did not, so its folders cannot be resumed)."""
DIGEST_METADATA_KEY = b"geofence_mujoco.plan_digest"
"""Parquet key-value metadata of every row file: the digest of the plan its rows belong to."""
FLUSH_ROWS = 50
"""Rows per part file, at most [-]."""
FLUSH_SECONDS = 10.0
"""Longest time a finished row waits in memory before it is written [s]."""
TMP_SUFFIX = ".tmp"
HASH_BLOCK_BYTES = 1 << 20
"""Read size while hashing a file [bytes]."""
PART_PATTERN = re.compile(r"^part-(?P<number>[0-9]{6,})\.parquet$")
PART_NUMBER = re.compile(r"^part-(?P<number>[0-9]{6,})\.")


def file_entry(path: Path) -> dict[str, Any]:
    """``{"bytes": size, "sha256": hex}`` of ``path``: what binds a file to the manifest."""
    digest = hashlib.sha256()
    size = 0
    with open(path, "rb") as fh:
        while block := fh.read(HASH_BLOCK_BYTES):
            digest.update(block)
            size += len(block)
    return {"bytes": size, "sha256": digest.hexdigest()}


class ResultStore:
    """Reads and appends the rows of one sweep's output folder.

    Args:
        out_dir: the sweep's output folder (created by :meth:`open`, not before).
        flush_rows: rows per part file (default :data:`FLUSH_ROWS`); the batch executor,
            whose rows come a chunk at a time, saves about one part per chunk.
    """

    def __init__(self, out_dir: Path, flush_rows: int | None = None) -> None:
        self.out_dir = Path(out_dir)
        self._flush_rows = flush_rows or FLUSH_ROWS
        self._pending: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()
        self._next_part = 0
        self._record: dict[str, Any] | None = None

    @property
    def manifest_path(self) -> Path:
        """``sweep.json``."""
        return self.out_dir / MANIFEST_NAME

    @property
    def results_path(self) -> Path:
        """``results.parquet``."""
        return self.out_dir / RESULTS_NAME

    # --- checks (read only) -------------------------------------------------------------

    def check(self, digest: str, restart: bool) -> int:
        """Whether the folder can take this sweep; returns how many rows it already holds.

        Writes nothing. A folder is this tool's sweep folder if it holds a ``sweep.json`` of
        :data:`MANIFEST_FORMAT` that lists the files written; any other non-empty folder, a
        file or a link is refused, even with ``restart`` (which only discards the tool's own
        files).

        Raises:
            ConfigError: the path may not be used, the folder holds rows of a different
                sweep definition or row files that are not this sweep's (and ``restart`` is
                off), a product name is taken by a file the tool did not write, or the
                manifest or a row file is unreadable.
        """
        check_creatable(self.out_dir.parent, "--out", str(self.out_dir))
        if self.out_dir.is_symlink() or (self.out_dir.exists() and not self.out_dir.is_dir()):
            raise OutputError("--out", str(self.out_dir), "exists and is not a folder; give a new name")
        if not self.out_dir.exists() or not any(self.out_dir.iterdir()):
            return 0
        manifest = self._manifest()
        self._check_products(manifest)
        if restart:
            return 0
        if manifest["digest"] != digest:
            raise ConfigError(
                "--out",
                str(self.out_dir),
                "holds results of a different sweep definition (the sweep file, its base scenario or "
                "the --set values changed); use another --out, or --restart to discard them",
            )
        foreign = self._foreign_parts(manifest)
        if foreign:
            raise ConfigError(
                "--out",
                str(self.out_dir),
                f"holds {PARTS_DIR}/{foreign[0]}, which is not a part this sweep saved (sweep.json does "
                "not list it with this size and hash: another sweep's, or changed); move it out of "
                f"{PARTS_DIR}/, or rerun with --restart, which keeps it unread and starts over",
            )
        return len(self.done())

    def _manifest(self) -> dict[str, Any]:
        """The folder's ``sweep.json``; refuses a folder that is not a sweep folder of this tool."""
        where = ("--out", str(self.out_dir))
        if self.manifest_path.is_symlink() or not self.manifest_path.is_file():
            raise OutputError(
                *where,
                f"is a folder that this tool did not create (no {MANIFEST_NAME}); it is never written "
                "into: give a new folder name, or remove it yourself",
            )
        try:
            manifest = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as err:
            raise OutputError(*where, f"has an unreadable {MANIFEST_NAME} ({type(err).__name__})") from None
        if not isinstance(manifest, dict) or not isinstance(manifest.get("digest"), str):
            raise OutputError(
                *where,
                f"has a {MANIFEST_NAME} that is not a sweep manifest (a JSON object with a digest); "
                "it was not written by this tool: give a new folder name, or remove it yourself",
            )
        if manifest.get("format") != MANIFEST_FORMAT or manifest.get("tool") != TOOL:
            raise OutputError(
                *where,
                f"has a {MANIFEST_NAME} of an older format that does not list the files it wrote, so "
                "they cannot be told from yours; give a new --out, or remove the folder yourself",
            )
        if not _valid_listing(manifest):
            raise OutputError(*where, f"has a {MANIFEST_NAME} whose file list is damaged; give a new --out")
        return manifest

    def _check_products(self, manifest: dict[str, Any]) -> None:
        for name in (RESULTS_NAME, *REPORT_NAMES):
            path = self.out_dir / name
            if os.path.lexists(path) and not self._owned(manifest, name):
                raise OutputError(
                    "--out",
                    str(self.out_dir),
                    f"holds {name}, which this tool did not write or which changed since; a sweep would "
                    "overwrite it: move it out of the folder",
                )

    def _owned(self, manifest: dict[str, Any], rel: str) -> bool:
        """True if ``rel`` is listed in ``manifest`` and the file there still matches it."""
        entry = manifest["files"].get(rel)
        path = self.out_dir / rel
        if entry is None or path.is_symlink() or not path.is_file():
            return False
        try:
            return path.stat().st_size == entry["bytes"] and file_entry(path) == entry
        except OSError:
            return False

    def _foreign_parts(self, manifest: dict[str, Any]) -> list[str]:
        """Names of row-like files in ``parts/`` that are neither the tool's own nor kept."""
        kept = set(manifest.get("kept", ()))
        rels = [f"{PARTS_DIR}/{name}" for name in self._part_names()]
        return [rel.split("/", 1)[1] for rel in rels if rel not in kept and not self._owned(manifest, rel)]

    def _part_names(self) -> list[str]:
        parts = self.out_dir / PARTS_DIR
        if parts.is_symlink() or not parts.is_dir():
            return []
        return sorted(name for name in os.listdir(parts) if PART_PATTERN.match(name))

    # --- rows ----------------------------------------------------------------------------

    def done(self) -> set[int]:
        """Run indices already saved."""
        return {row["run"] for row in self._rows(columns=["run"])}

    def load(self) -> list[dict[str, Any]]:
        """Every saved row, sorted by run index."""
        return sorted(self._rows(), key=lambda row: row["run"])

    def _rows(self, columns: list[str] | None = None) -> list[dict[str, Any]]:
        """The rows of the tool's own row files, checked against the plan (digest, index range, once)."""
        import pyarrow as pa

        if self._record is None and not os.path.lexists(self.manifest_path):
            return []
        manifest = self._record or self._manifest()
        tables = [self._read(rel, manifest, columns) for rel in self._row_files(manifest)]
        if not tables:
            return []
        rows = pa.concat_tables(tables, promote_options="permissive").to_pylist()
        seen: set[int] = set()
        for row in rows:
            index = row["run"]
            if not isinstance(index, int) or not 0 <= index < manifest.get("n_runs", 0) or index in seen:
                raise ConfigError(
                    "--out",
                    str(self.out_dir),
                    f"holds a row of run {index!r}, which is outside this sweep's {manifest.get('n_runs')} "
                    "runs or saved twice; rerun with --restart to discard the saved results",
                )
            seen.add(index)
        return rows

    def _read(self, rel: str, manifest: dict[str, Any], columns: list[str] | None):
        """One row file as a pyarrow table; ConfigError with a ``--restart`` hint if not this sweep's."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = self.out_dir / rel
        try:
            table = pq.read_table(path, columns=columns)
            if "run" not in table.column_names:
                raise pa.ArrowInvalid("no 'run' column")
            saved = (table.schema.metadata or {}).get(DIGEST_METADATA_KEY, b"").decode("ascii", "replace")
        except (pa.ArrowException, OSError) as err:
            raise ConfigError(
                "--out",
                str(self.out_dir),
                f"holds an unreadable result file {rel}; rerun with --restart to discard the saved "
                f"results ({type(err).__name__}: {one_line(str(err), 80)})",
            ) from None
        if saved != manifest["digest"]:
            raise ConfigError(
                "--out",
                str(self.out_dir),
                f"holds {rel}, whose rows belong to another sweep (plan digest {saved[:16] or 'missing'}, "
                f"not {manifest['digest'][:16]}); rerun with --restart to discard the saved results",
            )
        return table

    def _row_files(self, manifest: dict[str, Any]) -> list[str]:
        listed = manifest["files"]
        parts = sorted(rel for rel in listed if rel.startswith(f"{PARTS_DIR}/"))
        main = [RESULTS_NAME] if RESULTS_NAME in listed else []
        return [rel for rel in main + parts if (self.out_dir / rel).is_file()]

    # --- writing -------------------------------------------------------------------------

    def open(self, manifest: dict[str, Any], restart: bool) -> list[str]:
        """Create the folder, discard the tool's own results if ``restart``, write the manifest first.

        Returns:
            Files in ``parts/`` that ``restart`` kept because they are not the tool's own.

        Raises:
            OutputError: the folder cannot be written.
        """
        try:
            return self._open(manifest, restart)
        except OSError as err:
            raise unwritable("--out", self.out_dir, err) from None

    def _open(self, fields: dict[str, Any], restart: bool) -> list[str]:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        record = self._manifest() if self.manifest_path.exists() else None
        kept: list[str] = []
        if record is not None:
            self._record = record
            self._recover()
        if record is not None and restart:
            kept = [f"{PARTS_DIR}/{name}" for name in self._foreign_parts(record)]
            for rel in self._row_files(record):
                self._remove_owned(rel)
            kept = sorted({*kept, *record.get("kept", ())} & {f"{PARTS_DIR}/{n}" for n in self._part_names()})
        if record is None or restart:
            self._record = {
                "tool": TOOL,
                "format": MANIFEST_FORMAT,
                "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                **fields,
                "files": {
                    rel: entry
                    for rel, entry in (record or {}).get("files", {}).items()
                    if rel in REPORT_NAMES
                },
                "kept": kept,
            }
            self._save_manifest()
        (self.out_dir / PARTS_DIR).mkdir(exist_ok=True)
        numbers = [
            int(m["number"]) for n in os.listdir(self.out_dir / PARTS_DIR) if (m := PART_NUMBER.match(n))
        ]
        self._next_part = max(numbers, default=-1) + 1
        return [rel.split("/", 1)[1] for rel in kept]

    def _recover(self) -> None:
        """Finish what a killed invocation left half done (with the tool's own files only).

        A part listed but missing is renamed from its temporary file when that matches the
        listing, else dropped (its runs run again); listed parts beside a listed
        ``results.parquet`` are the remains of an interrupted merge and are removed.
        """
        record = self._record
        changed = False
        for rel, entry in list(record["files"].items()):
            path = self.out_dir / rel
            if os.path.lexists(path):
                continue
            tmp = path.with_name(path.name + TMP_SUFFIX)
            if tmp.is_file() and not tmp.is_symlink() and file_entry(tmp) == entry:
                os.replace(tmp, path)
            else:
                del record["files"][rel]
                changed = True
        if RESULTS_NAME in record["files"]:
            for rel in [r for r in record["files"] if r.startswith(f"{PARTS_DIR}/")]:
                self._remove_owned(rel)
                changed = True
        if changed:
            self._save_manifest()

    def _remove_owned(self, rel: str) -> None:
        """Delete ``rel`` if it is the tool's own (listed, same size and hash) and drop its entry."""
        if self._owned(self._record, rel):
            (self.out_dir / rel).unlink()
        self._record["files"].pop(rel, None)

    def append(self, row: dict[str, Any]) -> None:
        """Queue one row; writes a part file when the batch is full or old enough."""
        self._pending.append(row)
        if len(self._pending) >= self._flush_rows or time.monotonic() - self._last_flush >= FLUSH_SECONDS:
            self.flush()

    def flush(self) -> None:
        """Write the queued rows as one part file (atomically, listed in the manifest first).

        Raises:
            OutputError: the part cannot be written (a full disk): the rows stay queued.
        """
        self._last_flush = time.monotonic()
        if not self._pending:
            return
        rel = f"{PARTS_DIR}/part-{self._next_part:06d}.parquet"
        try:
            self._write_rows(rel, self._pending)
        except OSError as err:
            raise unwritable("--out", self.out_dir, err) from None
        self._next_part += 1
        self._pending = []

    def _write_rows(self, rel: str, rows: list[dict[str, Any]]) -> None:
        """Write ``rows`` to ``rel`` through a temporary file, listed in the manifest before the rename."""
        import pyarrow.parquet as pq

        target = self.out_dir / rel
        tmp = target.with_name(target.name + TMP_SUFFIX)
        table = _table(rows)
        table = table.replace_schema_metadata({DIGEST_METADATA_KEY: self._record["digest"].encode("ascii")})
        try:
            pq.write_table(table, tmp)
            self._record["files"][rel] = file_entry(tmp)
            self._save_manifest()
            os.replace(tmp, target)
        except BaseException:
            with suppress(OSError):
                tmp.unlink()
            raise

    def consolidate(self, rows: list[dict[str, Any]]) -> Path:
        """Write ``results.parquet`` from ``rows`` (see :meth:`load`) and remove the parts.

        Raises:
            OutputError: the file cannot be written.
        """
        try:
            self._write_rows(RESULTS_NAME, rows)
            for rel in [r for r in self._record["files"] if r.startswith(f"{PARTS_DIR}/")]:
                self._remove_owned(rel)
            self._save_manifest()
        except OSError as err:
            raise unwritable("--out", self.out_dir, err) from None
        with suppress(OSError):
            (self.out_dir / PARTS_DIR).rmdir()
        return self.results_path

    def record(self, paths: Iterable[Path]) -> None:
        """List products the caller wrote into the folder (the report, the figures) as the tool's own."""
        if self._record is None:
            self._record = self._manifest()
        try:
            for path in paths:
                self._record["files"][Path(path).name] = file_entry(Path(path))
            self._save_manifest()
        except OSError as err:
            raise unwritable("--out", self.out_dir, err) from None

    def _save_manifest(self) -> None:
        _atomic_write_text(self.manifest_path, json.dumps(self._record, indent=2) + "\n")


def _valid_listing(manifest: dict[str, Any]) -> bool:
    files, kept = manifest.get("files"), manifest.get("kept", [])
    if not isinstance(files, dict) or not isinstance(kept, list) or not all(isinstance(k, str) for k in kept):
        return False
    allowed = {RESULTS_NAME, *REPORT_NAMES}
    return all(
        (
            rel in allowed
            or (rel.startswith(f"{PARTS_DIR}/") and PART_PATTERN.match(rel[len(PARTS_DIR) + 1 :]))
        )
        and isinstance(entry, dict)
        and isinstance(entry.get("bytes"), int)
        and isinstance(entry.get("sha256"), str)
        for rel, entry in files.items()
    )


def _table(rows: list[dict[str, Any]]):
    """A pyarrow table from rows that may lack some keys (missing values become null)."""
    import pyarrow as pa

    columns = list(dict.fromkeys(key for row in rows for key in row))
    return pa.table({c: pa.array([row.get(c) for row in rows]) for c in columns})


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + TMP_SUFFIX)
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
