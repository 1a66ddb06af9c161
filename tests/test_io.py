"""Tests of sphdfib.io: VTKHDF, VTU/PVD, CSV series, checkpoints, atomic writes."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from sphdfib.io import (
    CSVSeriesWriter,
    ParticleWriter,
    PVDWriter,
    atomic_write_text,
    checkpoint_path,
    latest_checkpoint,
    load_checkpoint,
    prune_checkpoints,
    read_step,
    read_times,
    save_checkpoint,
)

SIZES = (5, 8, 3)
TIMES = (0.0, 0.1, 0.25)


def _snapshot(i: int, n: int):
    rng = np.random.default_rng(i)
    pts = rng.random((n, 2))
    data = {
        "rho": np.full(n, 1000.0 + i),
        "vel": rng.random((n, 2)),
        "id": np.arange(n, dtype=np.int64) + 100 * i,
    }
    return pts, data


def _write_series(writer, steps=range(3)):
    for i in steps:
        pts, data = _snapshot(i, SIZES[i])
        writer.write(TIMES[i], pts, data)


def _vtk_read_all(vtk, path):
    """Read every time step with vtkHDFReader; returns [(t, n_points, rho, cell_types)]."""
    from vtk.util.numpy_support import vtk_to_numpy

    reader = vtk.vtkHDFReader()
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    info = reader.GetOutputInformation(0)
    key = vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS()
    times = list(info.Get(key)) if info.Has(key) else []
    out = []
    for t in times:
        reader.UpdateTimeStep(t)
        grid = reader.GetOutput()
        rho = vtk_to_numpy(grid.GetPointData().GetArray("rho"))
        types = {grid.GetCellType(c) for c in range(grid.GetNumberOfCells())}
        vel = grid.GetPointData().GetArray("vel")
        out.append((t, grid.GetNumberOfPoints(), rho.copy(), types, vel.GetNumberOfComponents()))
    return out


# --------------------------------------------------------------------- VTKHDF
def test_vtkhdf_round_trip_read_step(tmp_path):
    path = tmp_path / "p.vtkhdf"
    with ParticleWriter(path) as w:
        _write_series(w)
        assert w.nsteps == 3
    np.testing.assert_array_equal(read_times(path), TIMES)
    for i, n in enumerate(SIZES):
        pts, data = _snapshot(i, n)
        t, p3, pd = read_step(path, i)
        assert t == TIMES[i]
        assert p3.shape == (n, 3)
        np.testing.assert_array_equal(p3[:, :2], pts)
        np.testing.assert_array_equal(p3[:, 2], 0.0)
        np.testing.assert_array_equal(pd["rho"], data["rho"])
        np.testing.assert_array_equal(pd["id"], data["id"])
        assert pd["id"].dtype == np.int64
        assert pd["vel"].shape == (n, 3)
        np.testing.assert_array_equal(pd["vel"][:, :2], data["vel"])
        np.testing.assert_array_equal(pd["vel"][:, 2], 0.0)
    assert read_step(path, -1)[0] == TIMES[-1]
    with pytest.raises(IndexError):
        read_step(path, 3)
    with pytest.raises(IndexError):
        read_step(path, -4)


def test_vtkhdf_layout_follows_spec(tmp_path):
    path = tmp_path / "p.vtkhdf"
    with ParticleWriter(path) as w:
        _write_series(w)
    with h5py.File(path, "r") as f:
        root = f["VTKHDF"]
        assert root.attrs["Type"] == b"UnstructuredGrid"
        assert tuple(root.attrs["Version"])[0] == 2
        steps = root["Steps"]
        assert int(steps.attrs["NSteps"]) == 3
        cum = np.concatenate([[0], np.cumsum(SIZES)[:-1]])
        np.testing.assert_array_equal(steps["PointOffsets"][:], cum)
        np.testing.assert_array_equal(steps["CellOffsets"][:], cum)
        np.testing.assert_array_equal(steps["ConnectivityIdOffsets"][:], cum)
        np.testing.assert_array_equal(steps["PartOffsets"][:], [0, 1, 2])
        np.testing.assert_array_equal(steps["NumberOfParts"][:], [1, 1, 1])
        np.testing.assert_array_equal(steps["PointDataOffsets/rho"][:], cum)
        np.testing.assert_array_equal(root["NumberOfPoints"][:], SIZES)
        assert root["Offsets"].shape == (sum(SIZES) + 3,)
        assert set(root["Types"][:]) == {1}


def test_vtkhdf_read_by_vtk(tmp_path):
    vtk = pytest.importorskip("vtk")
    path = tmp_path / "p.vtkhdf"
    with ParticleWriter(path) as w:
        _write_series(w)
    steps = _vtk_read_all(vtk, path)
    assert [s[0] for s in steps] == pytest.approx(TIMES)
    for i, (t, npts, rho, types, vel_ncomp) in enumerate(steps):
        assert npts == SIZES[i]
        np.testing.assert_array_equal(rho, _snapshot(i, SIZES[i])[1]["rho"])
        assert types == {vtk.VTK_VERTEX}
        assert vel_ncomp == 3


def test_vtkhdf_resume_truncates(tmp_path):
    path = tmp_path / "p.vtkhdf"
    with ParticleWriter(path) as w:
        _write_series(w)
    # resume at t = 0.1: step 2 (t = 0.25) is dropped, a new step appended
    pts, data = _snapshot(7, 4)
    with ParticleWriter(path, resume_time=0.1) as w:
        assert w.nsteps == 2
        w.write(0.2, pts, data)
    np.testing.assert_array_equal(read_times(path), [0.0, 0.1, 0.2])
    t, p3, pd = read_step(path, -1)
    assert t == 0.2 and p3.shape == (4, 3)
    np.testing.assert_array_equal(pd["id"], data["id"])
    np.testing.assert_array_equal(read_step(path, 1)[2]["rho"], _snapshot(1, 8)[1]["rho"])
    with h5py.File(path, "r") as f:
        root = f["VTKHDF"]
        assert root["Points"].shape[0] == 5 + 8 + 4
        assert root["PointData/vel"].shape == (17, 3)
        assert root["Offsets"].shape[0] == 17 + 3
    vtk = pytest.importorskip("vtk")
    steps = _vtk_read_all(vtk, path)
    assert [s[1] for s in steps] == [5, 8, 4]
    assert [s[0] for s in steps] == pytest.approx([0.0, 0.1, 0.2])


def test_vtkhdf_resume_drops_torn_step_and_validates(tmp_path):
    path = tmp_path / "p.vtkhdf"
    with ParticleWriter(path) as w:
        _write_series(w, range(2))
    # simulate a kill in the middle of a step: bulk rows appended, NSteps not updated
    with h5py.File(path, "r+") as f:
        pts = f["VTKHDF/Points"]
        pts.resize(pts.shape[0] + 6, axis=0)
        npts = f["VTKHDF/NumberOfPoints"]
        npts.resize(3, axis=0)
        npts[2] = 6
    np.testing.assert_array_equal(read_times(path), TIMES[:2])
    with ParticleWriter(path, resume_time=1.0) as w:
        assert w.nsteps == 2
        pts, data = _snapshot(2, 3)
        w.write(0.25, pts, data)
        with pytest.raises(ValueError, match="point-data names"):
            w.write(0.3, pts, {"rho": data["rho"]})
        with pytest.raises(ValueError, match="components"):
            w.write(0.3, pts, {**data, "rho": np.ones((3, 3))})
        with pytest.raises(ValueError, match="shape"):
            w.write(0.3, np.ones((3, 4)), data)
    np.testing.assert_array_equal(read_step(path, 2)[1][:, :2], _snapshot(2, 3)[0])
    with h5py.File(path, "r") as f:
        assert f["VTKHDF/Points"].shape[0] == 5 + 8 + 3
    with pytest.raises(FileNotFoundError):
        ParticleWriter(tmp_path / "missing.vtkhdf", resume_time=0.0)
    # resuming before the first step restarts an empty file
    with ParticleWriter(path, resume_time=-1.0) as w:
        assert w.nsteps == 0
    assert read_times(path).size == 0


# --------------------------------------------------------------------- VTU/PVD
def _pvd_entries(path):
    root = ET.parse(path).getroot()
    assert root.attrib["type"] == "Collection"
    return [(float(d.attrib["timestep"]), d.attrib["file"]) for d in root.iter("DataSet")]


def test_pvd_vtu_written_and_read_by_vtk(tmp_path):
    with PVDWriter(tmp_path, "parts") as w:
        _write_series(w)
    pvd = tmp_path / "parts.pvd"
    entries = _pvd_entries(pvd)
    assert [e[0] for e in entries] == list(TIMES)
    assert all((tmp_path / f).is_file() for _, f in entries)
    assert entries[0][1] == "parts/parts_000000.vtu"
    assert not list(tmp_path.rglob("*.tmp"))

    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    for i, (_, f) in enumerate(entries):
        pts, data = _snapshot(i, SIZES[i])
        reader = vtk.vtkXMLUnstructuredGridReader()
        reader.SetFileName(str(tmp_path / f))
        reader.Update()
        grid = reader.GetOutput()
        assert reader.GetErrorCode() == 0
        assert grid.GetNumberOfPoints() == SIZES[i]
        assert grid.GetNumberOfCells() == SIZES[i]
        assert {grid.GetCellType(c) for c in range(SIZES[i])} == {vtk.VTK_VERTEX}
        xyz = vtk_to_numpy(grid.GetPoints().GetData())
        np.testing.assert_array_equal(xyz[:, :2], pts)
        np.testing.assert_array_equal(vtk_to_numpy(grid.GetPointData().GetArray("rho")), data["rho"])
        np.testing.assert_array_equal(vtk_to_numpy(grid.GetPointData().GetArray("id")), data["id"])
        vel = vtk_to_numpy(grid.GetPointData().GetArray("vel"))
        assert vel.shape == (SIZES[i], 3)
        np.testing.assert_array_equal(vel[:, :2], data["vel"])
        tv = grid.GetFieldData().GetArray("TimeValue")
        assert tv.GetValue(0) == TIMES[i]


def test_pvd_resume(tmp_path):
    with PVDWriter(tmp_path) as w:
        _write_series(w)
    # an orphan file from an interrupted step that never reached the .pvd
    orphan = tmp_path / "particles" / "particles_000003.vtu"
    orphan.write_bytes(b"partial")
    with PVDWriter(tmp_path, resume_time=0.1) as w:
        assert [e[0] for e in w.entries] == [0.0, 0.1]
        pts, data = _snapshot(5, 2)
        w.write(0.2, pts, data)
    entries = _pvd_entries(tmp_path / "particles.pvd")
    assert entries == [
        (0.0, "particles/particles_000000.vtu"),
        (0.1, "particles/particles_000001.vtu"),
        (0.2, "particles/particles_000002.vtu"),
    ]
    assert not orphan.exists()
    assert sorted(p.name for p in (tmp_path / "particles").iterdir()) == [
        "particles_000000.vtu",
        "particles_000001.vtu",
        "particles_000002.vtu",
    ]
    with pytest.raises(FileNotFoundError):
        PVDWriter(tmp_path / "nothing", resume_time=0.0)


# --------------------------------------------------------------------- CSV
def test_csv_precision_and_readers(tmp_path):
    path = tmp_path / "forces.csv"
    rows = [(0.1, 1 / 3, -2.5e-17, 7), (0.2, math.pi, float("nan"), 8)]
    with CSVSeriesWriter(path, ["Fx", "Fy", "step"]) as w:
        assert w.columns == ["t", "Fx", "Fy", "step"]
        w.append(rows[0])
        w.append({"t": 0.2, "Fx": math.pi, "Fy": float("nan"), "step": 8})
        with pytest.raises(ValueError, match="missing"):
            w.append({"t": 0.3})
        with pytest.raises(ValueError, match="values"):
            w.append([1.0, 2.0])
    text = path.read_text()
    assert text.splitlines()[0] == "t,Fx,Fy,step"
    assert text.splitlines()[1] == f"0.1,{1 / 3!r},-2.5e-17,7"
    arr = np.genfromtxt(path, delimiter=",", names=True)
    assert arr["Fx"][0] == 1 / 3 and arr["Fx"][1] == math.pi
    assert math.isnan(arr["Fy"][1])
    try:
        import pandas as pd
    except ImportError:
        return
    df = pd.read_csv(path)
    assert list(df.columns) == ["t", "Fx", "Fy", "step"]
    assert df["Fx"].iloc[0] == 1 / 3


def test_csv_resume_drops_later_rows_and_torn_line(tmp_path):
    path = tmp_path / "energy.csv"
    with CSVSeriesWriter(path, ["t", "E"]) as w:
        for i in range(5):
            w.append([0.1 * i, float(i)])
    with open(path, "a") as fh:
        fh.write("0.5,12.3")  # torn by a kill: no newline
    with CSVSeriesWriter(path, ["t", "E"], resume_time=0.2) as w:
        w.append([0.30000000000000004, 30.0])
    lines = path.read_text().split("\n")
    assert lines == ["t,E", "0.0,0.0", "0.1,1.0", "0.2,2.0", "0.30000000000000004,30.0", ""]
    # resume beyond the end keeps everything, only the torn row goes
    with open(path, "a") as fh:
        fh.write("0.4,4")
    CSVSeriesWriter(path, ["t", "E"], resume_time=10.0).close()
    assert path.read_text().endswith("0.30000000000000004,30.0\n")
    with pytest.raises(ValueError, match="header"):
        CSVSeriesWriter(path, ["t", "F"], resume_time=0.0)
    with pytest.raises(FileNotFoundError):
        CSVSeriesWriter(tmp_path / "none.csv", ["t"], resume_time=0.0)
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob(".*.tmp"))


# --------------------------------------------------------------------- checkpoints
def test_checkpoint_round_trip(tmp_path):
    arrays = {
        "x": np.linspace(0.0, 1.0, 7),
        "cell": np.arange(7, dtype=np.int32),
        "fluid": np.array([True, False, True]),
        "F": np.arange(6.0).reshape(3, 2),
        "scalar": np.float64(2.5),
    }
    meta = {"step": 120, "t": 0.6, "dt": np.float64(5e-4), "case": {"name": "cyl", "Re": 100}}
    path = save_checkpoint(checkpoint_path(tmp_path, 120), arrays, meta)
    assert path.name == "checkpoint_000000120.h5"
    back, meta_back = load_checkpoint(path)
    assert set(back) == set(arrays)
    for k, v in arrays.items():
        np.testing.assert_array_equal(back[k], v)
        assert back[k].dtype == np.asarray(v).dtype
        assert back[k].shape == np.asarray(v).shape
    assert meta_back == {"step": 120, "t": 0.6, "dt": 5e-4, "case": {"name": "cyl", "Re": 100}}
    with pytest.raises(ValueError, match="/"):
        save_checkpoint(tmp_path / "bad.h5", {"a/b": np.ones(2)}, {})
    with pytest.raises(TypeError, match="JSON"):
        save_checkpoint(tmp_path / "bad.h5", {}, {"x": object()})
    with pytest.raises(ValueError):
        checkpoint_path(tmp_path, -1)


def test_checkpoint_atomic_and_latest(tmp_path):
    assert latest_checkpoint(tmp_path) is None
    for step in (10, 20, 30):
        save_checkpoint(checkpoint_path(tmp_path, step), {"x": np.full(3, step)}, {"step": step})
    # a failing write leaves the previous file intact and no temporary file behind
    with pytest.raises(TypeError):
        save_checkpoint(checkpoint_path(tmp_path, 30), {"x": np.array([object()])}, {"step": -1})
    assert load_checkpoint(checkpoint_path(tmp_path, 30))[1] == {"step": 30}
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    # stale temp file of a killed writer with a newer step, and a corrupt newest file
    (tmp_path / ".checkpoint_000000040.h5.abc123.tmp").write_bytes(b"\x89HDF garbage")
    (tmp_path / "checkpoint_000000050.h5").write_bytes(b"not hdf5")
    (tmp_path / "notes.txt").write_text("x")
    assert latest_checkpoint(tmp_path) == checkpoint_path(tmp_path, 30)
    removed = prune_checkpoints(tmp_path, keep=2)
    assert sorted(p.name for p in removed) == ["checkpoint_000000010.h5", "checkpoint_000000020.h5"]
    assert sorted(p.name for p in tmp_path.glob("checkpoint_*.h5")) == [
        "checkpoint_000000030.h5",
        "checkpoint_000000050.h5",
    ]
    assert (tmp_path / ".checkpoint_000000040.h5.abc123.tmp").exists()
    assert latest_checkpoint(tmp_path) == checkpoint_path(tmp_path, 30)
    with pytest.raises(ValueError):
        prune_checkpoints(tmp_path, keep=-1)


def test_atomic_write_text(tmp_path):
    path = tmp_path / "a.txt"
    atomic_write_text(path, "one\n")
    atomic_write_text(path, "two\n")
    assert path.read_text() == "two\n"
    with pytest.raises(FileNotFoundError):
        atomic_write_text(tmp_path / "missing" / "a.txt", "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
