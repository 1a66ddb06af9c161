"""Particle snapshots as a temporal VTKHDF file (ParaView >= 5.12, VTK >= 9.3).

Layout
------
The file follows the VTKHDF specification version 2 ("VTK File Formats >
VTKHDF", sections *Unstructured grid* and *Temporal Data*), ``Type =
"UnstructuredGrid"``, one partition per time step and one ``VTK_VERTEX`` cell
per particle::

    /VTKHDF                      attrs: Version = [2, 1], Type = "UnstructuredGrid"
        NumberOfPoints           (NSteps,)   int64   particles of each step
        NumberOfCells            (NSteps,)   int64   = NumberOfPoints
        NumberOfConnectivityIds  (NSteps,)   int64   = NumberOfPoints
        Points                   (sum N, 3)  float64
        Types                    (sum N,)    uint8   all VTK_VERTEX (1)
        Connectivity             (sum N,)    int64   0..N-1 for each step
        Offsets                  (sum (N+1),) int64  0..N for each step
        PointData/<name>         (sum N[, k]) array of each step, concatenated
        Steps                    attrs: NSteps
            Values               (NSteps,)   float64 time of each step
            PartOffsets          (NSteps,)   int64   = step index
            NumberOfParts        (NSteps,)   int64   = 1
            PointOffsets         (NSteps,)   int64   first row in Points
            CellOffsets          (NSteps,)   int64   first cell of the step
            ConnectivityIdOffsets (NSteps,)  int64   first row in Connectivity
            PointDataOffsets/<name> (NSteps,) int64  first row in PointData/<name>

Steps are appended to resizable chunked datasets; the ``NSteps`` attribute is
updated last and the file is flushed after every step, so readers see only
completed steps. Readers of this module trust ``NSteps`` and ignore any rows
written past it by an interrupted step, and a resumed writer truncates them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import h5py
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sphdfib.io.atomic import RESUME_TIME_TOLERANCE

__all__ = ["VTKHDF_VERSION", "ParticleWriter", "read_step", "read_times"]

#: VTKHDF format version written in ``/VTKHDF@Version``.
VTKHDF_VERSION = (2, 1)

_VTK_VERTEX = 1
_ROOT = "VTKHDF"
_BULK_CHUNK = 8192
_STEP_CHUNK = 256
_STEP_INT_DATASETS = (
    "PartOffsets",
    "NumberOfParts",
    "PointOffsets",
    "CellOffsets",
    "ConnectivityIdOffsets",
)


def _h5_open(path: Path, mode: str, locking: bool | None) -> h5py.File:
    if locking is None:
        return h5py.File(path, mode)
    return h5py.File(path, mode, locking=locking)


def _check_name(name: str) -> None:
    if not isinstance(name, str) or not name:
        raise ValueError(f"point-data name must be a non-empty string, got {name!r}")
    if "/" in name or "." in name:
        raise ValueError(f"point-data name {name!r} may not contain '/' or '.' (VTKHDF limitation)")


def _prepare_points(points: ArrayLike) -> NDArray[np.float64]:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (N, 2) or (N, 3), got {pts.shape}")
    if pts.shape[1] == 2:
        pts = np.concatenate([pts, np.zeros((pts.shape[0], 1))], axis=1)
    return np.ascontiguousarray(pts)


def _prepare_array(name: str, values: ArrayLike, n: int) -> NDArray[Any]:
    arr = np.asarray(values)
    if arr.dtype == np.bool_:
        arr = arr.astype(np.uint8)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"point-data {name!r} must be numeric, got dtype {arr.dtype}")
    if arr.dtype.kind == "f" and arr.dtype.itemsize not in (4, 8):
        arr = arr.astype(np.float64)  # no half/long double in VTK readers
    if arr.ndim == 0 or arr.ndim > 2:
        raise ValueError(f"point-data {name!r} must have shape (N,) or (N, k), got {arr.shape}")
    if arr.shape[0] != n:
        raise ValueError(f"point-data {name!r} has {arr.shape[0]} rows but there are {n} points")
    if arr.ndim == 2:
        if arr.shape[1] == 1:
            arr = arr[:, 0]
        elif arr.shape[1] == 2:
            arr = np.concatenate([arr, np.zeros((n, 1), dtype=arr.dtype)], axis=1)
    return np.ascontiguousarray(arr)


def _append(dset: h5py.Dataset, data: NDArray[Any]) -> None:
    start = dset.shape[0]
    dset.resize(start + data.shape[0], axis=0)
    if data.shape[0]:
        dset[start:] = data


def _resizable(group: h5py.Group, name: str, dtype: Any, row_shape: tuple[int, ...], chunk: int) -> h5py.Dataset:
    return group.create_dataset(
        name,
        shape=(0, *row_shape),
        maxshape=(None, *row_shape),
        dtype=dtype,
        chunks=(chunk, *row_shape),
    )


class ParticleWriter:
    """Append particle snapshots to a temporal VTKHDF file.

    Parameters
    ----------
    path : str or path-like
        Output file (conventionally ``*.vtkhdf``; ParaView also accepts ``*.hdf``).
    resume_time : float, optional
        If ``None`` (default) a new file is created, replacing any existing one.
        Otherwise the existing file is reopened, every step with
        ``t > resume_time + 1e-12`` (and any partially written step) is removed,
        and new steps are appended after the kept ones. Raises
        :class:`FileNotFoundError` if the file does not exist.
    locking : bool or None, optional, keyword-only
        HDF5 file locking of the writer. ``False`` (default) lets ParaView or
        :func:`read_step` open the file while the run is appending to it; ``None``
        uses the HDF5 library default (``HDF5_USE_FILE_LOCKING``). Only one
        writer may ever have the file open.

    Notes
    -----
    All steps must carry the same point-data names, with the same number of
    components; the dtype of the first step is kept (later values are cast).
    Point data with two components are padded to three (z = 0) so ParaView
    treats them as vectors; ``(N, 1)`` arrays are stored as ``(N,)``.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        resume_time: float | None = None,
        *,
        locking: bool | None = False,
    ) -> None:
        self.path = Path(path)
        self._locking = locking
        self._file: h5py.File | None = None
        # name -> (dtype, row_shape) of the point-data arrays, None until fixed
        self._schema: dict[str, tuple[np.dtype[Any], tuple[int, ...]]] | None = None
        if resume_time is None:
            self._create()
        else:
            if not self.path.is_file():
                raise FileNotFoundError(f"cannot resume: VTKHDF file {self.path} does not exist")
            self._resume(float(resume_time))

    # ------------------------------------------------------------------ setup
    def _create(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        f = _h5_open(self.path, "w", self._locking)
        try:
            root = f.create_group(_ROOT)
            root.attrs["Version"] = np.array(VTKHDF_VERSION, dtype=np.int64)
            type_name = b"UnstructuredGrid"
            root.attrs.create("Type", type_name, dtype=h5py.string_dtype("ascii", len(type_name)))
            for name in ("NumberOfPoints", "NumberOfCells", "NumberOfConnectivityIds"):
                _resizable(root, name, np.int64, (), _STEP_CHUNK)
            _resizable(root, "Points", np.float64, (3,), _BULK_CHUNK)
            _resizable(root, "Types", np.uint8, (), _BULK_CHUNK)
            _resizable(root, "Connectivity", np.int64, (), _BULK_CHUNK)
            _resizable(root, "Offsets", np.int64, (), _BULK_CHUNK)
            root.create_group("PointData")
            steps = root.create_group("Steps")
            steps.attrs.create("NSteps", 0, dtype=np.int64)
            _resizable(steps, "Values", np.float64, (), _STEP_CHUNK)
            for name in _STEP_INT_DATASETS:
                _resizable(steps, name, np.int64, (), _STEP_CHUNK)
            steps.create_group("PointDataOffsets")
            f.flush()
        except BaseException:
            f.close()
            raise
        self._file = f
        self._schema = None

    def _resume(self, resume_time: float) -> None:
        try:
            f = _h5_open(self.path, "r+", self._locking)
        except OSError as exc:
            raise OSError(f"cannot reopen VTKHDF file {self.path} for resuming: {exc}") from exc
        try:
            root = _root_group(f, self.path)
            steps = root["Steps"]
            nsteps = _nsteps(root)
            times = steps["Values"][:nsteps]
            threshold = resume_time + RESUME_TIME_TOLERANCE
            later = np.nonzero(times > threshold)[0]
            keep = int(later[0]) if later.size else nsteps
        except BaseException:
            f.close()
            raise
        if keep == 0:
            f.close()
            self._create()
            return
        try:
            self._truncate(f, keep)
            pdata = root["PointData"]
            self._schema = {name: (pdata[name].dtype, pdata[name].shape[1:]) for name in pdata}
            f.flush()
        except BaseException:
            f.close()
            raise
        self._file = f

    @staticmethod
    def _truncate(f: h5py.File, keep: int) -> None:
        root = f[_ROOT]
        steps = root["Steps"]
        npts = root["NumberOfPoints"][:keep]
        ncells = root["NumberOfCells"][:keep]
        nconn = root["NumberOfConnectivityIds"][:keep]
        total_pts = int(npts.sum())
        total_cells = int(ncells.sum())
        sizes = {
            "NumberOfPoints": keep,
            "NumberOfCells": keep,
            "NumberOfConnectivityIds": keep,
            "Points": total_pts,
            "Types": total_cells,
            "Connectivity": int(nconn.sum()),
            "Offsets": total_cells + keep,
        }
        for name, size in sizes.items():
            root[name].resize(size, axis=0)
        point_offsets = steps["PointOffsets"]
        pdo = steps["PointDataOffsets"]
        for name, dset in root["PointData"].items():
            if name in pdo:
                last = int(pdo[name][keep - 1])
            else:
                last = int(point_offsets[keep - 1])
            dset.resize(last + int(npts[keep - 1]), axis=0)
        for name in ("Values", *_STEP_INT_DATASETS):
            steps[name].resize(keep, axis=0)
        for dset in pdo.values():
            dset.resize(keep, axis=0)
        steps.attrs["NSteps"] = np.int64(keep)

    # ------------------------------------------------------------------ API
    @property
    def closed(self) -> bool:
        """``True`` once :meth:`close` has been called."""
        return self._file is None

    @property
    def nsteps(self) -> int:
        """Number of complete steps in the file."""
        if self._file is None:
            raise ValueError(f"ParticleWriter for {self.path} is closed")
        return int(self._file[_ROOT]["Steps"].attrs["NSteps"])

    def write(self, t: float, points: ArrayLike, point_data: Mapping[str, ArrayLike] | None = None) -> None:
        """Append one snapshot.

        Parameters
        ----------
        t : float
            Physical time of the snapshot.
        points : array_like, shape (N, 2) or (N, 3)
            Particle positions; 2D positions get ``z = 0``. ``N`` may change
            from step to step.
        point_data : mapping of str to array_like, optional
            Per-particle arrays of shape ``(N,)`` or ``(N, k)``. Names may not
            contain ``'/'`` or ``'.'``. The set of names and the number of
            components must be the same for every step of the file.

        Raises
        ------
        ValueError
            On closed writer, bad shapes, or point data inconsistent with
            earlier steps.
        TypeError
            On non-numeric point data.
        """
        if self._file is None:
            raise ValueError(f"ParticleWriter for {self.path} is closed")
        t = float(t)
        pts = _prepare_points(points)
        n = pts.shape[0]
        data: dict[str, NDArray[Any]] = {}
        for name, values in (point_data or {}).items():
            _check_name(name)
            data[name] = _prepare_array(name, values, n)
        self._check_schema(data)

        root = self._file[_ROOT]
        steps = root["Steps"]
        pdata = root["PointData"]
        pdo = steps["PointDataOffsets"]
        if self._schema is None:
            for name, arr in data.items():
                _resizable(pdata, name, arr.dtype, arr.shape[1:], _BULK_CHUNK)
                _resizable(pdo, name, np.int64, (), _STEP_CHUNK)
            self._schema = {name: (arr.dtype, arr.shape[1:]) for name, arr in data.items()}

        step = int(steps.attrs["NSteps"])
        point_offset = root["Points"].shape[0]
        cell_offset = root["Types"].shape[0]
        conn_offset = root["Connectivity"].shape[0]
        data_offsets = {name: pdata[name].shape[0] for name in data}

        # bulk data first, step bookkeeping next, NSteps last
        _append(root["Points"], pts)
        _append(root["Types"], np.full(n, _VTK_VERTEX, dtype=np.uint8))
        _append(root["Connectivity"], np.arange(n, dtype=np.int64))
        _append(root["Offsets"], np.arange(n + 1, dtype=np.int64))
        for name, arr in data.items():
            _append(pdata[name], arr.astype(pdata[name].dtype, copy=False))
        for name in ("NumberOfPoints", "NumberOfCells", "NumberOfConnectivityIds"):
            _append(root[name], np.array([n], dtype=np.int64))

        _append(steps["Values"], np.array([t]))
        _append(steps["PartOffsets"], np.array([step], dtype=np.int64))
        _append(steps["NumberOfParts"], np.array([1], dtype=np.int64))
        _append(steps["PointOffsets"], np.array([point_offset], dtype=np.int64))
        _append(steps["CellOffsets"], np.array([cell_offset], dtype=np.int64))
        _append(steps["ConnectivityIdOffsets"], np.array([conn_offset], dtype=np.int64))
        for name, offset in data_offsets.items():
            _append(pdo[name], np.array([offset], dtype=np.int64))
        steps.attrs["NSteps"] = np.int64(step + 1)
        self._file.flush()

    def _check_schema(self, data: Mapping[str, NDArray[Any]]) -> None:
        if self._schema is None:
            return
        expected = set(self._schema)
        got = set(data)
        if got != expected:
            missing = sorted(expected - got)
            extra = sorted(got - expected)
            raise ValueError(
                f"point-data names must be the same for every step of {self.path}: "
                f"missing {missing}, unexpected {extra}"
            )
        for name, arr in data.items():
            dtype, row_shape = self._schema[name]
            if arr.shape[1:] != row_shape:
                raise ValueError(
                    f"point-data {name!r} has {arr.shape[1:] or 'scalar'} components per point, "
                    f"earlier steps have {row_shape or 'scalar'}"
                )

    def close(self) -> None:
        """Flush and close the file (idempotent)."""
        if self._file is not None:
            try:
                self._file.flush()
            finally:
                self._file.close()
                self._file = None

    def __enter__(self) -> ParticleWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


# ---------------------------------------------------------------------- reading
def _root_group(f: h5py.File, path: Path) -> h5py.Group:
    if _ROOT not in f:
        raise ValueError(f"{path} is not a VTKHDF file (no /{_ROOT} group)")
    root = f[_ROOT]
    type_name = root.attrs.get("Type")
    if isinstance(type_name, bytes):
        type_name = type_name.decode("ascii")
    if type_name != "UnstructuredGrid":
        raise ValueError(f"{path}: VTKHDF Type is {type_name!r}, expected 'UnstructuredGrid'")
    if "Steps" not in root:
        raise ValueError(f"{path}: VTKHDF file has no Steps group (not temporal)")
    return root


def _nsteps(root: h5py.Group) -> int:
    steps = root["Steps"]
    n = int(steps.attrs.get("NSteps", 0))
    return min(
        n,
        steps["Values"].shape[0],
        steps["PointOffsets"].shape[0],
        steps["PartOffsets"].shape[0],
        root["NumberOfPoints"].shape[0],
    )


def read_times(path: str | os.PathLike[str]) -> NDArray[np.float64]:
    """Time values of the complete steps of a temporal VTKHDF file.

    Parameters
    ----------
    path : str or path-like
        File written by :class:`ParticleWriter`.

    Returns
    -------
    numpy.ndarray, shape (NSteps,)
        Time of each step.
    """
    p = Path(path)
    with _h5_open(p, "r", False) as f:
        root = _root_group(f, p)
        return np.asarray(root["Steps"]["Values"][: _nsteps(root)], dtype=np.float64)


def read_step(
    path: str | os.PathLike[str], index: int
) -> tuple[float, NDArray[np.float64], dict[str, NDArray[Any]]]:
    """Read one step of a temporal VTKHDF file.

    Parameters
    ----------
    path : str or path-like
        File written by :class:`ParticleWriter`.
    index : int
        Step index; negative values count from the end (``-1`` = last step).

    Returns
    -------
    t : float
        Time of the step.
    points : numpy.ndarray, shape (N, 3)
        Particle positions.
    point_data : dict of str to numpy.ndarray
        Point arrays as stored, shape ``(N,)`` or ``(N, k)`` (two-component
        arrays come back padded to three components).

    Raises
    ------
    IndexError
        If ``index`` is out of range.
    """
    p = Path(path)
    with _h5_open(p, "r", False) as f:
        root = _root_group(f, p)
        steps = root["Steps"]
        nsteps = _nsteps(root)
        i = int(index)
        if i < 0:
            i += nsteps
        if not 0 <= i < nsteps:
            raise IndexError(f"step index {index} out of range for {p} with {nsteps} steps")
        t = float(steps["Values"][i])
        part = int(steps["PartOffsets"][i])
        nparts = int(steps["NumberOfParts"][i]) if "NumberOfParts" in steps else 1
        n = int(np.sum(root["NumberOfPoints"][part : part + nparts]))
        p0 = int(steps["PointOffsets"][i])
        points = np.asarray(root["Points"][p0 : p0 + n], dtype=np.float64)
        pdo = steps["PointDataOffsets"] if "PointDataOffsets" in steps else {}
        data: dict[str, NDArray[Any]] = {}
        for name, dset in root["PointData"].items():
            o = int(pdo[name][i]) if name in pdo else p0
            data[name] = dset[o : o + n]
        return t, points, data
