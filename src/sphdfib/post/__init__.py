"""Post-processing of sphdfib runs: fields on points and grids, reference comparisons,
report figures and ``summary.json``.

- :mod:`sphdfib.post.fields`: Shepard kernel interpolation of particle fields
  (``interpolate``, ``interpolate_to_grid``, ``shepard_interpolate``) and ``vorticity``.
- :mod:`sphdfib.post.cavity`: Ghia, Ghia & Shin (1982) centreline data (``load_ghia``) and
  the errors of a cavity solution against it (``ghia_errors``).
- :mod:`sphdfib.post.plots`: report figures (matplotlib, Agg canvas, 150 dpi).
- :mod:`sphdfib.post.report`: ``post_process(run_dir)``: figures and summary.json.
"""

from .cavity import ghia_errors, load_ghia
from .fields import interpolate, interpolate_to_grid, shepard_interpolate, vorticity
from .report import post_process

__all__ = ["ghia_errors", "interpolate", "interpolate_to_grid", "load_ghia", "post_process",
           "shepard_interpolate", "vorticity"]
