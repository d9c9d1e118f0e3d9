"""The per-case store of a sweep: one small NetCDF file per finished grid case, written
atomically as the case finishes, so that a killed or interrupted sweep loses no finished case
and ``--resume`` runs only the rest. A case's file is named by a hash of everything that
determines its result (the resolved case and the metrics window), so a changed case is never
mistaken for a finished one.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ..errors import OutputError

STATUS_OK = 0
STATUS_FAILED = 1


def case_key(case_toml: str, window: tuple[float, float]) -> str:
    """A stable key of a grid case: what it computes, not where it sits in the grid."""
    text = case_toml + f"\nwindow = [{window[0]!r}, {window[1]!r}]\n"
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


class CaseStore:
    """A folder of finished cases (``case-<key>.nc``)."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the sweep's case store {str(self.folder)!r}: {exc}") from None

    def path(self, key: str) -> Path:
        return self.folder / f"case-{key}.nc"

    def has(self, key: str) -> bool:
        return self.path(key).is_file()

    def save(self, key: str, metrics: dict[str, np.ndarray], status: int, message: str, warnings: str = "") -> Path:
        """Write a finished case: its metrics packed into one variable ``metrics`` (one row per
        metric, the per-wheelset ones across ``entry``, a scalar in entry 0), their names,
        shapes and types in attributes (a metric is a number or a per-wheelset array of numbers;
        as doubles, integers are exact to 2^53). One variable instead of one per metric: a case's file
        takes about a millisecond to write instead of 14 (the netCDF library's cost is per
        variable) and as long to read back on --resume."""
        from ..outputs.netcdf import write_variables

        names = list(metrics)
        values = [np.asarray(metrics[name]) for name in names]
        width = max([v.size for v in values] + [1])
        packed = np.zeros((len(names), width))
        for row, v in zip(packed, values):
            row[: v.size] = v.ravel()
        attrs = {
            "status": int(status),
            "message": message,
            "key": key,
            "run_warnings": warnings,
            "metric_names": " ".join(names),
            "metric_sizes": np.array([-1 if v.ndim == 0 else v.size for v in values], dtype=np.int64),
            "metric_types": " ".join(v.dtype.str for v in values),
        }
        return write_variables({}, {"metrics": (("metric", "entry"), packed, {})}, attrs, self.path(key), compress=False)

    def load(self, key: str) -> tuple[dict[str, np.ndarray], int, str, str]:
        import netCDF4

        from ..outputs.netcdf import NETCDF_LOCK

        try:
            with NETCDF_LOCK, netCDF4.Dataset(self.path(key)) as f:
                f.set_auto_mask(False)
                attrs = {k: f.getncattr(k) for k in f.ncattrs()}
                if "metric_names" in attrs:
                    packed = np.array(f.variables["metrics"][...])
                    names = str(attrs["metric_names"]).split()
                    sizes, types = np.atleast_1d(attrs["metric_sizes"]), str(attrs["metric_types"]).split()
                    metrics = {name: (row[0] if size < 0 else row[:size]).astype(np.dtype(t)) for name, row, size, t in zip(names, packed, sizes, types)}
                else:  # a store written before the packed layout: one variable per metric
                    metrics = {name: np.array(var[...]) for name, var in f.variables.items()}
            return metrics, int(attrs["status"]), str(attrs["message"]), str(attrs.get("run_warnings", ""))
        except Exception as exc:  # a damaged file: treat the case as not done
            raise KeyError(key) from exc

    def keys(self) -> list[str]:
        return sorted(p.name[5:-3] for p in self.folder.glob("case-*.nc"))
