"""Input/output of sphdfib: particle snapshots, time series, checkpoints.

- :class:`ParticleWriter`, :func:`read_times`, :func:`read_step`: temporal
  VTKHDF particle files (ParaView >= 5.12).
- :class:`PVDWriter`: one ``.vtu`` per step plus a ``.pvd`` collection.
- :class:`CSVSeriesWriter`: resumable CSV time series.
- :func:`save_checkpoint`, :func:`load_checkpoint`, :func:`latest_checkpoint`,
  :func:`checkpoint_path`, :func:`prune_checkpoints`: atomic HDF5 restart files.
- :func:`atomic_write_text`: atomic text-file replacement.
"""

from sphdfib.io.atomic import atomic_write_text
from sphdfib.io.checkpoint import (
    checkpoint_path,
    latest_checkpoint,
    load_checkpoint,
    prune_checkpoints,
    save_checkpoint,
)
from sphdfib.io.timeseries import CSVSeriesWriter
from sphdfib.io.vtkhdf import ParticleWriter, read_step, read_times
from sphdfib.io.vtu import PVDWriter

__all__ = [
    "CSVSeriesWriter",
    "PVDWriter",
    "ParticleWriter",
    "atomic_write_text",
    "checkpoint_path",
    "latest_checkpoint",
    "load_checkpoint",
    "prune_checkpoints",
    "read_step",
    "read_times",
    "save_checkpoint",
]
