"""Parameter sweeps: run a grid of cases in parallel and collect contact-force metrics.

The compiled core releases the GIL for the whole time loop, so a pool of threads keeps every
core busy without copying the model between processes.
"""

from __future__ import annotations

import itertools
import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .case import Case, parse_set_value
from .errors import CaseError
from .result import Result
from .study import stiffness_step_position


@dataclass(frozen=True)
class Axis:
    """One swept case key and its values."""

    key: str
    values: tuple


def parse_vary(text: str) -> Axis:
    """``KEY=START:STOP:STEP`` (numbers, STOP included) or ``KEY=V1,V2,...`` (TOML values or bare words)."""
    if "=" not in text:
        raise CaseError("--vary", text, "must look like KEY=START:STOP:STEP or KEY=V1,V2,...")
    key, _, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not key or not spec:
        raise CaseError("--vary", text, "needs a key and values, e.g. train.speed=40:140:5")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise CaseError(f"--vary {key}", spec, "a range is START:STOP:STEP")
        try:
            start, stop, step = (float(p) for p in parts)
        except ValueError:
            raise CaseError(f"--vary {key}", spec, "range bounds and step must be numbers") from None
        if not all(math.isfinite(x) for x in (start, stop, step)):
            raise CaseError(f"--vary {key}", spec, "range bounds and step must be finite")
        if step <= 0:
            raise CaseError(f"--vary {key}", spec, "the step must be > 0")
        if stop < start:
            raise CaseError(f"--vary {key}", spec, "is an empty range (STOP < START)")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        values = tuple(float(start + i * step) for i in range(n))
    else:
        values = tuple(parse_set_value(v.strip()) for v in spec.split(",") if v.strip())
        if not values:
            raise CaseError(f"--vary {key}", spec, "is an empty list of values")
    return Axis(key, values)


def default_window(case: Case) -> tuple[float, float]:
    """Track window over which the metrics are taken: around the first stiffness step
    (2 m before to 20 m after) when there is one, else the whole track."""
    segs = case.track.foundation
    if any(a.stiffness != b.stiffness for a, b in zip(segs, segs[1:])):
        x = stiffness_step_position(case)
        return max(0.0, x - 2.0), min(case.track.length, x + 20.0)
    return 0.0, case.track.length


def check_window(case: Case, window: tuple[float, float] | None) -> tuple[float, float]:
    """The metrics window, defaulted and checked to lie on the track."""
    window = window or default_window(case)
    if not (0.0 <= window[0] < window[1] <= case.track.length):
        raise CaseError("--window", f"{window[0]:g}:{window[1]:g}", f"must be START:END with 0 <= START < END <= {case.track.length:g} m (the track)")
    return window


def run_metrics(result: Result, window: tuple[float, float]) -> dict[str, np.ndarray]:
    """Per-wheelset metrics over the samples where the wheelset is inside ``window``."""
    pos = result.wheelset_position
    pct = result.contact_force_percent
    inside = (pos >= window[0]) & (pos <= window[1])
    n_w = pct.shape[1]
    peak_max = np.full(n_w, np.nan)
    peak_min = np.full(n_w, np.nan)
    f_min = np.full(n_w, np.nan)
    for j in range(n_w):
        sel = inside[:, j]
        if sel.any():
            peak_max[j] = pct[sel, j].max()
            peak_min[j] = pct[sel, j].min()
            f_min[j] = result.contact_force[sel, j].min()
    ev = result.events
    in_win = (ev.start_position >= window[0]) & (ev.start_position <= window[1])
    count = np.array([int(((ev.wheelset == j + 1) & in_win).sum()) for j in range(n_w)])
    duration = np.array([float(ev.duration[(ev.wheelset == j + 1) & in_win].sum()) for j in range(n_w)])
    return {
        "peak_max_percent": peak_max,
        "peak_min_percent": peak_min,
        "min_contact_force": f_min,
        "min_contact_force_run": result.min_contact_force.copy(),
        "contact_loss_count": count,
        "contact_loss_duration": duration,
        "newton_iterations_per_step": np.full(n_w, result.newton_iterations / max(result.n_steps, 1)),
    }


METRIC_ATTRS = {
    "peak_max_percent": ("%", "largest contact force in the window, % of static load"),
    "peak_min_percent": ("%", "smallest contact force in the window, % of static load"),
    "min_contact_force": ("N", "smallest recorded contact force in the window"),
    "min_contact_force_run": ("N", "smallest contact force over every step of the run (track ends included)"),
    "contact_loss_count": ("1", "contact-loss events starting in the window"),
    "contact_loss_duration": ("s", "total duration of the contact losses starting in the window"),
    "newton_iterations_per_step": ("1", "mean Newton iterations per step of the run"),
}


def run_sweep(
    case: Case,
    axes: list[Axis],
    *,
    window: tuple[float, float] | None = None,
    workers: int | None = None,
    on_done: Callable[[int, int], Any] | None = None,
):
    """Run the grid of ``axes`` over ``case`` and return an xarray Dataset of the metrics,
    dimensions ``(*axes, wheelset)``. Every grid case is validated before any is run."""
    import xarray as xr

    from .simulate import simulate

    if not axes:
        raise CaseError("--vary", None, "give at least one key to vary")
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise CaseError("--vary", keys, "each key may be varied only once")
    window = check_window(case, window)
    grid = list(itertools.product(*[a.values for a in axes]))
    cases = []
    for combo in grid:
        overrides = dict(zip(keys, combo))
        try:
            cases.append(case.with_overrides(overrides))
        except CaseError as exc:
            if exc.field.startswith("--set "):
                raise CaseError(f"--vary {exc.field[6:]}", exc.value, exc.allowed) from None
            raise CaseError(f"--vary {exc.field}", exc.value, exc.allowed) from None
    n_done = 0

    def one(c: Case):
        return run_metrics(simulate(c), window)

    results = []
    with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        for metrics in pool.map(one, cases):
            results.append(metrics)
            n_done += 1
            if on_done is not None:
                on_done(n_done, len(cases))
    n_w = len(results[0]["peak_max_percent"])
    shape = tuple(len(a.values) for a in axes) + (n_w,)
    dims = tuple(keys) + ("wheelset",)
    data = {}
    for name, (unit, doc) in METRIC_ATTRS.items():
        arr = np.array([r[name] for r in results]).reshape(shape)
        data[name] = (dims, arr, {"units": unit, "long_name": doc})
    coords = {a.key: (a.key, np.array(a.values, dtype=object if any(isinstance(v, str) for v in a.values) else None)) for a in axes}
    coords["wheelset"] = ("wheelset", np.arange(1, n_w + 1))
    ds = xr.Dataset(data, coords=coords)
    for a in axes:
        if all(isinstance(v, str) for v in a.values):
            ds = ds.assign_coords({a.key: np.array(a.values, dtype=str)})
    any_loss = (ds["contact_loss_count"] > 0).any("wheelset")
    if "train.speed" in keys:
        speed = ds["train.speed"]
        onset = speed.where(any_loss).min("train.speed", skipna=True)
        ds["contact_loss_onset_speed"] = onset.assign_attrs(units="m/s", long_name="lowest swept speed with a contact loss in the window (NaN: none)")
        ds["highest_speed_without_loss"] = speed.where(~any_loss).max("train.speed", skipna=True).assign_attrs(units="m/s", long_name="highest swept speed without contact loss")
    from . import __version__

    ds.attrs.update(
        {
            "railvib_version": __version__,
            "case": case.to_toml(),
            "window_start_m": window[0],
            "window_end_m": window[1],
            "varied": ", ".join(f"{a.key} = {list(a.values)}" for a in axes),
            "conventions": "contact force metrics per wheelset while it is inside the window; percentages of the static load",
        }
    )
    return ds


def _toml(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    return str(v)


def onset_summary(ds) -> str:
    """Lines telling the contact-loss onset speed per combination of the other axes."""
    if "contact_loss_onset_speed" not in ds:
        n = int((ds["contact_loss_count"] > 0).sum())
        return f"{n} grid point(s) x wheelset(s) with contact loss in the window"
    onset = ds["contact_loss_onset_speed"]
    top = ds["highest_speed_without_loss"]
    lines = []
    others = [d for d in onset.dims]
    combos = list(itertools.product(*[ds[d].values for d in others])) if others else [()]
    for combo in combos:
        sel = dict(zip(others, combo))
        o = float(onset.sel(sel)) if others else float(onset)
        label = ", ".join(f"{k} = {_toml(v)}" for k, v in sel.items()) or "all"
        if math.isnan(o):
            t = float(top.sel(sel)) if others else float(top)
            lines.append(f"{label}: no contact loss up to {t:g} m/s (highest speed tried)")
        else:
            lines.append(f"{label}: contact loss from {o:g} m/s")
    return "\n".join(lines)
