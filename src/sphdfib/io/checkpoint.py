"""Restart checkpoints: atomic HDF5 files ``checkpoint_<step:09d>.h5``.

File layout::

    /                 attrs: format = "sphdfib-checkpoint", format_version = 1,
                             meta = JSON string
    /arrays/<name>    one dataset per array, dtype and shape preserved

A checkpoint is written to a hidden temporary file in the same directory,
``fsync``-ed and moved into place with :func:`os.replace`, so a file with the
final name is always complete; a process killed mid-write leaves only a
``.checkpoint_*.tmp`` file, which :func:`latest_checkpoint` ignores.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sphdfib.io.atomic import atomic_output

__all__ = [
    "CHECKPOINT_FORMAT_VERSION",
    "checkpoint_path",
    "latest_checkpoint",
    "list_checkpoints",
    "load_checkpoint",
    "prune_checkpoints",
    "save_checkpoint",
]

CHECKPOINT_FORMAT_VERSION = 1
_FORMAT = "sphdfib-checkpoint"
_NAME_RE = re.compile(r"^checkpoint_(\d{9,})\.h5$")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (set, frozenset, tuple)):
        return list(obj)
    raise TypeError(f"checkpoint meta value {obj!r} of type {type(obj).__name__} is not JSON serialisable")


def checkpoint_path(directory: str | os.PathLike[str], step: int) -> Path:
    """Path of the checkpoint of a given step.

    Parameters
    ----------
    directory : str or path-like
        Checkpoint directory.
    step : int
        Non-negative time-step number.

    Returns
    -------
    pathlib.Path
        ``directory / f"checkpoint_{step:09d}.h5"``.
    """
    if isinstance(step, bool) or int(step) != step or step < 0:
        raise ValueError(f"checkpoint step must be a non-negative integer, got {step!r}")
    return Path(directory) / f"checkpoint_{int(step):09d}.h5"


def save_checkpoint(
    path: str | os.PathLike[str],
    arrays: Mapping[str, ArrayLike],
    meta: Mapping[str, Any],
) -> Path:
    """Write a checkpoint atomically.

    Parameters
    ----------
    path : str or path-like
        Destination file (usually from :func:`checkpoint_path`). The directory
        is created if needed; an existing file is replaced atomically.
    arrays : mapping of str to array_like
        Arrays to store, dtype and shape preserved. Names may not contain
        ``'/'``.
    meta : mapping
        JSON-serialisable metadata (numpy scalars/arrays and paths are
        converted), e.g. ``{"step": 1200, "t": 0.6, "dt": 5e-4}``.

    Returns
    -------
    pathlib.Path
        The written path.
    """
    dest = Path(path)
    for name in arrays:
        if not isinstance(name, str) or not name or "/" in name:
            raise ValueError(f"checkpoint array name must be a non-empty string without '/', got {name!r}")
    meta_json = json.dumps(dict(meta), default=_json_default, allow_nan=True)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(dest) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = _FORMAT
            f.attrs["format_version"] = CHECKPOINT_FORMAT_VERSION
            f.attrs["meta"] = meta_json
            group = f.create_group("arrays")
            for name, values in arrays.items():
                group.create_dataset(name, data=np.asarray(values))
    return dest


def load_checkpoint(path: str | os.PathLike[str]) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Read a checkpoint written by :func:`save_checkpoint`.

    Parameters
    ----------
    path : str or path-like
        Checkpoint file.

    Returns
    -------
    arrays : dict of str to numpy.ndarray
        The stored arrays.
    meta : dict
        The stored metadata.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If the file is not a readable sphdfib checkpoint.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"checkpoint {p} does not exist")
    try:
        with h5py.File(p, "r") as f:
            if f.attrs.get("format") != _FORMAT or "arrays" not in f or "meta" not in f.attrs:
                raise ValueError(f"{p} is not a sphdfib checkpoint")
            version = int(f.attrs.get("format_version", 0))
            if version > CHECKPOINT_FORMAT_VERSION:
                raise ValueError(
                    f"checkpoint {p} has format version {version}, this code reads up to "
                    f"{CHECKPOINT_FORMAT_VERSION}"
                )
            meta_raw = f.attrs["meta"]
            arrays = {name: dset[()] for name, dset in f["arrays"].items()}
    except OSError as exc:
        raise ValueError(f"cannot read checkpoint {p}: {exc}") from exc
    if isinstance(meta_raw, bytes):
        meta_raw = meta_raw.decode("utf-8")
    try:
        meta = json.loads(meta_raw)
    except json.JSONDecodeError as exc:
        raise ValueError(f"checkpoint {p} has malformed meta data: {exc}") from exc
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    return arrays, meta


def list_checkpoints(directory: str | os.PathLike[str]) -> list[tuple[int, Path]]:
    """Checkpoint files of a directory, sorted by step.

    Only names matching ``checkpoint_<step:09d>.h5`` are listed (temporary
    files are not).

    Parameters
    ----------
    directory : str or path-like
        Checkpoint directory; a missing directory gives an empty list.

    Returns
    -------
    list of (int, pathlib.Path)
        ``(step, path)`` in increasing step order.
    """
    d = Path(directory)
    if not d.is_dir():
        return []
    found = []
    for p in d.iterdir():
        m = _NAME_RE.match(p.name)
        if m and p.is_file():
            found.append((int(m.group(1)), p))
    return sorted(found)


def latest_checkpoint(directory: str | os.PathLike[str]) -> Path | None:
    """The highest-step checkpoint of a directory that loads.

    Candidates are tried from the highest step down; unreadable files are
    skipped.

    Parameters
    ----------
    directory : str or path-like
        Checkpoint directory.

    Returns
    -------
    pathlib.Path or None
        Path of the checkpoint, ``None`` if there is no loadable one.
    """
    for _, p in reversed(list_checkpoints(directory)):
        try:
            load_checkpoint(p)
        except (OSError, ValueError, KeyError):
            continue
        return p
    return None


def prune_checkpoints(directory: str | os.PathLike[str], keep: int = 2) -> list[Path]:
    """Delete all but the ``keep`` highest-step checkpoints.

    Parameters
    ----------
    directory : str or path-like
        Checkpoint directory.
    keep : int, optional
        Number of newest checkpoints to keep (default 2, must be >= 0).

    Returns
    -------
    list of pathlib.Path
        The deleted files.
    """
    if isinstance(keep, bool) or int(keep) != keep or keep < 0:
        raise ValueError(f"keep must be a non-negative integer, got {keep!r}")
    found = list_checkpoints(directory)
    doomed = [p for _, p in found[: max(len(found) - int(keep), 0)]]
    removed = []
    for p in doomed:
        try:
            p.unlink()
        except FileNotFoundError:
            continue
        removed.append(p)
    return removed
