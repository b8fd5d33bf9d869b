"""Atomic output files, output directories and Parquet tables.

Every output is written under a temporary name in its target directory and renamed
into place only when *all* outputs of a command are complete, so a failed or
interrupted command leaves nothing half-written.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq


class OutputSet:
    """Temporary paths for a command's outputs, committed together."""

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path]] = []

    def path(self, final: str | Path) -> Path:
        """A temporary path to write ``final``'s content to (same directory)."""
        final = Path(final)
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp" + final.suffix,
                                   dir=final.parent)
        os.close(fd)
        self._pending.append((Path(tmp), final))
        return Path(tmp)

    def _commit(self) -> None:
        for tmp, final in self._pending:
            os.replace(tmp, final)
        self._pending.clear()

    def _abort(self) -> None:
        for tmp, _ in self._pending:
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass
        self._pending.clear()


@contextmanager
def atomic_outputs() -> Iterator[OutputSet]:
    """Context manager: write to ``outs.path(final)``; all renamed on success only."""
    outs = OutputSet()
    try:
        yield outs
    except BaseException:
        outs._abort()
        raise
    outs._commit()


@contextmanager
def new_directory(path: str | Path) -> Iterator[Path]:
    """A block that writes into directory ``path``: if the block fails and ``path``
    did not exist before it, an empty ``path`` left behind is removed (the outputs
    themselves are all-or-nothing through :func:`atomic_outputs`)."""
    out = Path(path)
    created = not out.exists()
    try:
        yield out
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise


def write_table(path: str | Path, columns: Mapping[str, np.ndarray],
                metadata: Mapping[str, str] | None = None) -> None:
    """Write columns (equal-length 1-D arrays) to a Parquet file with key/value metadata."""
    table = pa.table({k: pa.array(np.asarray(v)) for k, v in columns.items()})
    if metadata:
        table = table.replace_schema_metadata({k.encode(): v.encode() for k, v in metadata.items()})
    pq.write_table(table, path, compression="zstd")


def read_table(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Columns and metadata of a Parquet file written by :func:`write_table`."""
    table = pq.read_table(path)
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    return {name: table.column(name).to_numpy() for name in table.column_names}, meta


def table_metadata(path: str | Path, key: str) -> str | None:
    """One metadata value of a Parquet file (``""`` if absent), or None when the file
    cannot be read as Parquet (a truncated write, another file): how a resumed command
    tells a complete shard of its own from anything else."""
    try:
        meta = pq.read_metadata(path).metadata or {}
    except Exception:  # noqa: BLE001 - any unreadable file is no table
        return None
    return meta.get(key.encode(), b"").decode()


def remove_temporaries(directory: str | Path) -> int:
    """Remove the temporaries of interrupted writes (``OutputSet``'s and the campaign's
    ``.NAME.*.tmp*``) in ``directory``; returns how many."""
    d = Path(directory)
    n = 0
    if not d.is_dir():
        return 0
    for p in d.iterdir():
        if p.name.startswith(".") and ".tmp" in p.name and p.is_file():
            try:
                p.unlink()
                n += 1
            except FileNotFoundError:
                pass
    return n


def remove_stale_directories(final: str | Path) -> None:
    """Remove the ``.<name>.partial-*`` and ``.<name>.old-*`` siblings of directory
    ``final`` that killed runs of :func:`commit_directory`'s callers left."""
    final = Path(final)
    for what in ("partial", "old"):
        for p in final.parent.glob(f".{final.name}.{what}-*"):
            shutil.rmtree(p, ignore_errors=True)


def commit_directory(tmp: str | Path, final: str | Path) -> None:
    """Rename directory ``tmp`` to ``final``, replacing a previous ``final`` only once
    ``tmp`` is whole (the previous one is moved aside first and restored on failure)."""
    tmp, final = Path(tmp), Path(final)
    old = None
    if final.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{final.name}.old-", dir=final.parent))
        os.rmdir(old)
        os.replace(final, old)
    try:
        os.replace(tmp, final)
    except BaseException:
        if old is not None and not final.exists():
            os.replace(old, final)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
