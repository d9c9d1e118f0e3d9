"""The two-column CSV files measured profiles come in (a rail's ``x, r``, a wheel's ``angle,
radius deviation``): a header line and ``#`` comments allowed, read once per version of the file
by numpy's C parser (a profile of millions of rows is not read row by row, nor again for every
question a case asks of it)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np


def read_two_columns(file: str) -> tuple[np.ndarray, np.ndarray] | str:
    """The first two columns of ``file`` (read-only arrays), or why they cannot be read."""
    try:
        stamp = Path(file).stat().st_mtime_ns
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    return _read(file, stamp)


@functools.lru_cache(maxsize=8)
def _read(file: str, stamp: int) -> tuple[np.ndarray, np.ndarray] | str:
    for skip in (0, 1):  # a header line is allowed
        try:
            data = np.loadtxt(file, delimiter=",", comments="#", skiprows=skip, usecols=(0, 1), ndmin=2)
            break
        except ValueError:
            continue
        except (OSError, UnicodeDecodeError) as exc:
            return f"cannot be read ({exc})"
    else:
        return "cannot be read as rows of two comma-separated numbers (a header line and # comments are allowed)"
    if not np.all(np.isfinite(data)):
        return "holds a value that is not a finite number"
    a, b = data[:, 0].copy(), data[:, 1].copy()
    a.flags.writeable = False
    b.flags.writeable = False
    return a, b
