"""Particle snapshots as one ``.vtu`` file per step plus a ``.pvd`` collection.

Fallback/alternative to :mod:`sphdfib.io.vtkhdf` readable by any VTK/ParaView
version. Each step is written to ``<directory>/<basename>/<basename>_NNNNNN.vtu``
(VTK XML UnstructuredGrid, raw binary appended data, ``header_type="UInt64"``,
one ``VTK_VERTEX`` cell per particle, little endian) and the collection
``<directory>/<basename>.pvd`` is rewritten atomically after every step, so it
only ever references complete ``.vtu`` files (which are also written
atomically). No VTK installation is needed to write.
"""

from __future__ import annotations

import contextlib
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sphdfib.io.atomic import RESUME_TIME_TOLERANCE, atomic_write_bytes, atomic_write_text

__all__ = ["PVDWriter"]

_VTK_VERTEX = 1
_VTK_TYPES = {
    "f4": "Float32",
    "f8": "Float64",
    "i1": "Int8",
    "u1": "UInt8",
    "i2": "Int16",
    "u2": "UInt16",
    "i4": "Int32",
    "u4": "UInt32",
    "i8": "Int64",
    "u8": "UInt64",
}


def _le(arr: NDArray[Any]) -> NDArray[Any]:
    """Contiguous little-endian copy/view of ``arr`` with a VTK-supported dtype."""
    if arr.dtype == np.bool_:
        arr = arr.astype(np.uint8)
    if arr.dtype.kind == "f" and arr.dtype.itemsize not in (4, 8):
        arr = arr.astype(np.float64)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"unsupported dtype {arr.dtype} for VTK output")
    return np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("<"))


def _prepare(name: str, values: ArrayLike, n: int) -> NDArray[Any]:
    arr = np.asarray(values)
    if arr.ndim == 0 or arr.ndim > 2:
        raise ValueError(f"point-data {name!r} must have shape (N,) or (N, k), got {arr.shape}")
    if arr.shape[0] != n:
        raise ValueError(f"point-data {name!r} has {arr.shape[0]} rows but there are {n} points")
    if arr.dtype.kind not in "iufb":
        raise TypeError(f"point-data {name!r} must be numeric, got dtype {arr.dtype}")
    if arr.ndim == 2 and arr.shape[1] == 2:
        arr = np.concatenate([arr, np.zeros((n, 1), dtype=arr.dtype)], axis=1)
    return _le(arr)


def _encode_vtu(t: float, points: NDArray[np.float64], point_data: Mapping[str, NDArray[Any]]) -> bytes:
    """Serialise one snapshot as a VTK XML UnstructuredGrid with raw appended data."""
    n = points.shape[0]
    blocks: list[bytes] = []
    offset = 0

    def data_array(name: str, arr: NDArray[Any], ncomp: int) -> str:
        nonlocal offset
        raw = arr.tobytes()
        vtk_type = _VTK_TYPES[f"{arr.dtype.kind}{arr.dtype.itemsize}"]
        blocks.append(np.uint64(len(raw)).astype("<u8").tobytes() + raw)
        tag = (
            f'<DataArray type="{vtk_type}" Name={quoteattr(name)} '
            f'NumberOfComponents="{ncomp}" format="appended" offset="{offset}"/>'
        )
        offset += 8 + len(raw)
        return tag

    pd_tags = []
    for name, arr in point_data.items():
        ncomp = 1 if arr.ndim == 1 else arr.shape[1]
        pd_tags.append("        " + data_array(name, arr, ncomp))
    time_tag = data_array("TimeValue", np.array([t], dtype="<f8"), 1).replace(
        "<DataArray ", '<DataArray NumberOfTuples="1" ', 1
    )
    points_tag = data_array("Points", _le(points), 3)
    conn_tag = data_array("connectivity", np.arange(n, dtype="<i8"), 1)
    offs_tag = data_array("offsets", np.arange(1, n + 1, dtype="<i8"), 1)
    types_tag = data_array("types", np.full(n, _VTK_VERTEX, dtype="u1"), 1)

    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
        "  <UnstructuredGrid>",
        "    <FieldData>",
        f"      {time_tag}",
        "    </FieldData>",
        f'    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">',
        "      <PointData>",
        *pd_tags,
        "      </PointData>",
        "      <Points>",
        f"        {points_tag}",
        "      </Points>",
        "      <Cells>",
        f"        {conn_tag}",
        f"        {offs_tag}",
        f"        {types_tag}",
        "      </Cells>",
        "    </Piece>",
        "  </UnstructuredGrid>",
        '  <AppendedData encoding="raw">',
    ]
    header = ("\n".join(lines) + "\n   _").encode("utf-8")
    footer = b"\n  </AppendedData>\n</VTKFile>\n"
    return header + b"".join(blocks) + footer


class PVDWriter:
    """Write particle snapshots as ``.vtu`` files collected in a ``.pvd`` file.

    Parameters
    ----------
    directory : str or path-like
        Output directory (created if needed).
    basename : str, optional
        Name of the collection ``<directory>/<basename>.pvd`` and of the
        sub-directory ``<directory>/<basename>/`` holding the ``.vtu`` files.
    resume_time : float, optional
        If ``None`` a new series is started: an existing collection of the same
        name is replaced and its ``.vtu`` files are deleted. Otherwise the
        existing ``.pvd`` is read, entries with ``t > resume_time + 1e-12`` and
        their files (and any unreferenced ``<basename>_NNNNNN.vtu`` left by an
        interrupted step) are deleted, and new steps are appended. Raises
        :class:`FileNotFoundError` if the ``.pvd`` file does not exist.

    Notes
    -----
    Same ``write``/``close`` API as :class:`sphdfib.io.vtkhdf.ParticleWriter`.
    Point data with two components are padded to three.
    """

    def __init__(
        self,
        directory: str | os.PathLike[str],
        basename: str = "particles",
        resume_time: float | None = None,
    ) -> None:
        if not basename or "/" in basename or "\\" in basename or basename in (".", ".."):
            raise ValueError(f"basename must be a plain file name, got {basename!r}")
        self.directory = Path(directory)
        self.basename = basename
        self.pvd_path = self.directory / f"{basename}.pvd"
        self.data_dir = self.directory / basename
        self._pattern = re.compile(rf"^{re.escape(basename)}_(\d+)\.vtu$")
        self._entries: list[tuple[float, str]] = []
        self._closed = False
        if resume_time is None:
            self.data_dir.mkdir(parents=True, exist_ok=True)
            self._remove_unreferenced()
            self._write_pvd()
        else:
            if not self.pvd_path.is_file():
                raise FileNotFoundError(f"cannot resume: collection {self.pvd_path} does not exist")
            self.data_dir.mkdir(parents=True, exist_ok=True)
            threshold = float(resume_time) + RESUME_TIME_TOLERANCE
            self._entries = [(t, f) for t, f in self._read_pvd() if t <= threshold]
            self._write_pvd()
            self._remove_unreferenced()

    # ------------------------------------------------------------------ helpers
    def _read_pvd(self) -> list[tuple[float, str]]:
        try:
            tree = ET.parse(self.pvd_path)
        except ET.ParseError as exc:
            raise ValueError(f"cannot parse collection {self.pvd_path}: {exc}") from exc
        entries = []
        for ds in tree.getroot().iter("DataSet"):
            try:
                entries.append((float(ds.attrib["timestep"]), ds.attrib["file"]))
            except (KeyError, ValueError) as exc:
                raise ValueError(f"malformed DataSet entry in {self.pvd_path}: {ds.attrib}") from exc
        return entries

    def _remove_unreferenced(self) -> None:
        referenced = {Path(f).name for _, f in self._entries}
        for p in self.data_dir.iterdir():
            if self._pattern.match(p.name) and p.name not in referenced:
                with contextlib.suppress(FileNotFoundError):
                    p.unlink()

    def _write_pvd(self) -> None:
        lines = [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
            "  <Collection>",
        ]
        for t, f in self._entries:
            lines.append(f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write_text(self.pvd_path, "\n".join(lines))

    def _next_index(self) -> int:
        indices = [-1]
        for _, f in self._entries:
            m = self._pattern.match(Path(f).name)
            if m:
                indices.append(int(m.group(1)))
        return max(indices) + 1

    # ------------------------------------------------------------------ API
    @property
    def closed(self) -> bool:
        """``True`` once :meth:`close` has been called."""
        return self._closed

    @property
    def entries(self) -> list[tuple[float, str]]:
        """``(time, relative file name)`` of every step in the collection."""
        return list(self._entries)

    def write(self, t: float, points: ArrayLike, point_data: Mapping[str, ArrayLike] | None = None) -> Path:
        """Write one snapshot and update the collection.

        Parameters
        ----------
        t : float
            Physical time of the snapshot.
        points : array_like, shape (N, 2) or (N, 3)
            Particle positions; 2D positions get ``z = 0``.
        point_data : mapping of str to array_like, optional
            Per-particle arrays of shape ``(N,)`` or ``(N, k)``.

        Returns
        -------
        pathlib.Path
            The ``.vtu`` file written.
        """
        if self._closed:
            raise ValueError(f"PVDWriter for {self.pvd_path} is closed")
        t = float(t)
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise ValueError(f"points must have shape (N, 2) or (N, 3), got {pts.shape}")
        n = pts.shape[0]
        if pts.shape[1] == 2:
            pts = np.concatenate([pts, np.zeros((n, 1))], axis=1)
        data = {}
        for name, values in (point_data or {}).items():
            if not isinstance(name, str) or not name:
                raise ValueError(f"point-data name must be a non-empty string, got {name!r}")
            data[name] = _prepare(name, values, n)
        fname = f"{self.basename}_{self._next_index():06d}.vtu"
        vtu = self.data_dir / fname
        atomic_write_bytes(vtu, _encode_vtu(t, pts, data))
        self._entries.append((t, f"{self.basename}/{fname}"))
        self._write_pvd()
        return vtu

    def close(self) -> None:
        """Mark the writer closed (every step is already on disk; idempotent)."""
        self._closed = True

    def __enter__(self) -> PVDWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
