"""Resumable CSV time series (forces, energies, probes, ...).

The file is plain comma-separated text with one header row, ``\\n`` line
endings and full-precision floats (shortest round-trip ``repr``), readable by
``pandas.read_csv``, ``numpy.loadtxt(..., delimiter=",", skiprows=1)`` or a
spreadsheet. Each row is flushed to the operating system when appended and
the file is ``fsync``-ed on :meth:`CSVSeriesWriter.close`.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO

from sphdfib.io.atomic import RESUME_TIME_TOLERANCE, atomic_write_text

__all__ = ["CSVSeriesWriter", "format_value"]

_FORBIDDEN = set(',"\r\n')


def format_value(value: float) -> str:
    """Format one CSV cell losslessly.

    Integers (not bools) are written as integers, everything else through
    ``repr(float(value))``, the shortest string that round-trips exactly
    (``nan``, ``inf`` and ``-inf`` are understood by pandas and numpy).

    Parameters
    ----------
    value : float or int
        Number to format.

    Returns
    -------
    str
        The cell text.
    """
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return str(int(value))
    try:
        return repr(float(value))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"CSV values must be real numbers, got {value!r}") from exc


class CSVSeriesWriter:
    """Append rows of numbers to a CSV file, with resume support.

    Parameters
    ----------
    path : str or path-like
        Output file. Its directory is created if needed.
    columns : list of str
        Column names. If ``time_column`` is not among them it is prepended.
        Names may not contain commas, quotes or newlines.
    resume_time : float, optional
        If ``None`` a new file is created (replacing any existing one).
        Otherwise the existing file is kept up to and including the rows with
        ``time <= resume_time + 1e-12``; later rows and a torn last line (no
        trailing newline, from a killed process) are removed by an atomic
        rewrite, and new rows are appended. The header must match ``columns``.
        Raises :class:`FileNotFoundError` if the file does not exist.
    time_column : str, optional
        Name of the time column used for resuming, ``"t"`` by default.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        columns: Sequence[str],
        resume_time: float | None = None,
        time_column: str = "t",
    ) -> None:
        self.path = Path(path)
        cols = [str(c) for c in columns]
        if time_column not in cols:
            cols.insert(0, time_column)
        for c in cols:
            if not c or _FORBIDDEN & set(c) or c != c.strip():
                raise ValueError(
                    f"invalid CSV column name {c!r}: must be non-empty, without commas, quotes, "
                    "newlines or surrounding spaces"
                )
        if len(set(cols)) != len(cols):
            raise ValueError(f"duplicate CSV column names in {cols}")
        self.columns: list[str] = cols
        self.time_column = time_column
        self._time_index = cols.index(time_column)
        self._header = ",".join(cols) + "\n"
        self._fh: IO[str] | None = None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if resume_time is None:
            atomic_write_text(self.path, self._header)
        else:
            if not self.path.is_file():
                raise FileNotFoundError(f"cannot resume: CSV file {self.path} does not exist")
            self._truncate(float(resume_time))
        self._fh = open(self.path, "a", encoding="utf-8", newline="")

    def _truncate(self, resume_time: float) -> None:
        with open(self.path, encoding="utf-8", newline="") as fh:
            text = fh.read()
        lines = text.split("\n")
        # the element after the last "\n" is "" for a complete file, a torn row otherwise
        complete = lines[:-1]
        if not complete:
            raise ValueError(f"cannot resume: CSV file {self.path} has no complete header row")
        header = complete[0].rstrip("\r")
        if header.split(",") != self.columns:
            raise ValueError(
                f"cannot resume: header of {self.path} is {header.split(',')}, expected {self.columns}"
            )
        threshold = resume_time + RESUME_TIME_TOLERANCE
        kept = [self._header]
        for lineno, raw in enumerate(complete[1:], start=2):
            line = raw.rstrip("\r")
            if not line:
                continue
            fields = line.split(",")
            if len(fields) != len(self.columns):
                raise ValueError(
                    f"cannot resume: {self.path} line {lineno} has {len(fields)} fields, "
                    f"expected {len(self.columns)}"
                )
            try:
                t = float(fields[self._time_index])
            except ValueError as exc:
                raise ValueError(
                    f"cannot resume: {self.path} line {lineno} has a non-numeric time "
                    f"{fields[self._time_index]!r}"
                ) from exc
            if math.isnan(t) or t > threshold:
                continue
            kept.append(line + "\n")
        new_text = "".join(kept)
        if new_text != text:
            atomic_write_text(self.path, new_text)

    @property
    def closed(self) -> bool:
        """``True`` once :meth:`close` has been called."""
        return self._fh is None

    def append(self, values: Mapping[str, float] | Sequence[float]) -> None:
        """Append one row and flush it.

        Parameters
        ----------
        values : mapping or sequence of float
            Either a mapping with exactly the column names as keys, or a
            sequence with one value per column in :attr:`columns` order
            (including the time column).
        """
        if self._fh is None:
            raise ValueError(f"CSVSeriesWriter for {self.path} is closed")
        if isinstance(values, Mapping):
            missing = [c for c in self.columns if c not in values]
            extra = [k for k in values if k not in self.columns]
            if missing or extra:
                raise ValueError(f"row for {self.path}: missing columns {missing}, unknown columns {extra}")
            row = [values[c] for c in self.columns]
        else:
            row = list(values)
            if len(row) != len(self.columns):
                raise ValueError(
                    f"row for {self.path} has {len(row)} values, expected {len(self.columns)} "
                    f"({', '.join(self.columns)})"
                )
        line = ",".join(format_value(v) for v in row) + "\n"
        self._fh.write(line)
        self._fh.flush()

    def close(self) -> None:
        """Flush, ``fsync`` and close the file (idempotent)."""
        if self._fh is not None:
            fh, self._fh = self._fh, None
            try:
                fh.flush()
                os.fsync(fh.fileno())
            finally:
                fh.close()

    def __enter__(self) -> CSVSeriesWriter:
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
