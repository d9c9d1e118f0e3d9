"""What a run will cost before it starts: memory and time, and the key that drives each.

The estimate counts what the core holds and does (track DOFs from the mesh and the supports,
the banded matrices and their factors, the recorded histories, a time per step calibrated on
this project's cases, docs/choices.md) and is meant to be right within a factor of about two:
enough to refuse a run that would take a day or exhaust the memory, and to say which key to
change. :func:`check` refuses beyond :data:`MAX_SECONDS` or the memory this machine has; the
command line's ``--force`` goes on anyway.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..case import Case
from ..errors import CaseError

#: a run estimated to take longer than this is refused without --force [s]
MAX_SECONDS = 3600.0
#: a sweep estimated to take longer than this in all is refused without --force [s]
MAX_SWEEP_SECONDS = 24 * 3600.0
#: of the memory available, what one run (or all parallel sweep workers) may plan to use
MEMORY_SHARE = 0.8

# time per step: a fixed part, a part per track DOF (the banded solve, the mat-vecs, the
# envelopes) and a part per wheelset (kinematics, contact, columns); calibrated on the shipped
# cases on one core of the 2-core reference machine (docs/choices.md), a discrete track's
# wider band costing more per DOF
_STEP_FIXED = 3e-6
_STEP_PER_DOF = {"winkler": 1.5e-8, "discrete": 5e-8}
_STEP_PER_WHEELSET = 1.5e-6
# a cached column of the inverse: one banded solve over the track (a beam's band from both
# ends, a discrete track's from one), per track DOF; measured on a 5 mm mesh of the reference
# case (40 002 DOF): 1.3e-8 s per DOF-step with the train standing, about 5e-9 s per DOF a column
_COLUMN_PER_DOF = {"winkler": 6e-9, "discrete": 1.5e-8}
_BASE_MEMORY = 1.5e8  # the interpreter, numpy, the core and the writer [bytes]


@dataclass(frozen=True)
class Cost:
    """An estimate of one run: ``memory`` [bytes], ``seconds`` on one core, the model's size."""

    memory: float
    seconds: float
    n_dof: int
    n_steps: int
    output_bytes: float
    column_bytes: float = 0.0

    def words(self) -> str:
        return f"about {_duration(self.seconds)} and {self.memory / 1e9:.2g} GB ({self.n_steps:,} steps of {self.n_dof:,} DOF)"


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def modelled_length(case: Case) -> float:
    """Length of line the core models at a time [m]: a window's span around the train, else the
    line with its absorbing continuation."""
    track = case.track
    x0 = case.train.wheelset_positions(0.0)
    span = float(x0.max() - x0.min()) if x0.size else 0.0
    layers = 2 * track.absorbing.length if track.has_layers else 0.0
    if track.window is not None:
        w = track.window
        reach = track.length + max(0.0, -float(x0.min())) + 2 * track.cell_length
        return min(span + min(w.ahead, reach) + min(w.behind, reach) + min(w.slack, reach), track.length + span) + layers
    behind = max(0.0, -float(x0.min())) if track.end_condition == "absorbing" else 0.0
    return track.length + behind + layers


def track_dofs(case: Case) -> int:
    """The track DOFs the core solves for (about: the rail's two per node, a sleeper and perhaps
    a ballast mass per support)."""
    track = case.track
    length = modelled_length(case)
    n = 2 * length / track.element_length
    if track.model == "discrete" and track.supports is not None:
        ballast = track.supports.ballast_mass
        n += (1 + (1 if isinstance(ballast, (int, float)) and ballast > 0 else 0)) * length / track.supports.spacing
    return int(n) + 2


def column_support(case: Case) -> float:
    """Length of line [m] over which one column of the inverse effective track matrix (the rail's
    response to a unit force in one step) stays above the core's cut-off of 1e-18 of its peak:
    ``2 ln(1e18) / beta`` with ``beta = ((k + 4 m / dt^2) / 4 EJ)^(1/4)``, the effective
    foundation of an implicit step (the softest segment: the longest reach)."""
    track = case.track
    k = min((s.stiffness for s in track.equivalent_foundation), default=0.0)
    dt = case.solver.time_step
    with np.errstate(all="ignore"):
        beta = float(((k + 4.0 * track.mass_per_length / dt**2) / (4.0 * track.bending_stiffness)) ** 0.25)
    if not 0 < beta < math.inf:
        return track.length
    return min(2.0 * math.log(1e18) / beta, modelled_length(case))


def reached_length(case: Case) -> float:
    """Length of line [m] the wheels pass over during the run (the union of their paths on the
    modelled line)."""
    track = case.track
    x0 = case.train.wheelset_positions(0.0)
    x1 = case.train.wheelset_positions(case.end_time)
    # the line beyond x = 0 is modelled with absorbing ends or a window only
    lo = min(0.0, float(x0.min())) - track.absorbing.length if track.has_layers and x0.size else 0.0
    hi = track.length + (track.absorbing.length if track.has_layers else 0.0)
    paths = sorted((max(min(a, b), lo), min(max(a, b), hi)) for a, b in zip(x0, x1))
    total, end = 0.0, -math.inf
    for a, b in paths:
        if b <= a:
            continue
        a = max(a, end)
        if b > a:
            total += b - a
            end = b
    return total


def estimate(case: Case) -> Cost:
    """Memory and single-core time of one run of ``case``."""
    layout = case.train.layout()
    n_track = track_dofs(case)
    n_steps = case.n_steps
    n_w = layout.n_wheelsets
    per_step = _STEP_FIXED + _STEP_PER_DOF.get(case.track.model, 5e-8) * n_track + _STEP_PER_WHEELSET * n_w
    # the columns of the inverse effective matrix, computed once per rail DOF a wheel reaches
    # (a full banded solve each) and kept while the run (a window: its current span) lasts
    track = case.track
    length = modelled_length(case)
    dofs_per_m = n_track / length
    reached = reached_length(case)
    kept = reached if track.window is None else min(reached, length)
    n_columns = reached * 2.0 / track.element_length
    column_memory = 8.0 * kept * 2.0 / track.element_length * column_support(case) * dofs_per_m
    column_seconds = n_columns * n_track * _COLUMN_PER_DOF.get(case.track.model, 1.5e-8)
    if case.solver.scheme == "zhai":  # the explicit scheme caches no columns
        column_memory = column_seconds = 0.0
    band = 9 if case.track.model == "discrete" else 7
    # mass, damping, stiffness, the effective matrix and its factor, a window's re-assembly,
    # and some dozen state vectors
    matrices = 8.0 * n_track * (6 * band + 30)
    output = case.estimated_output_bytes()
    # the core's snapshots hold displacements and velocities of every DOF as well as the nodal
    # values the file keeps
    field_every = 0 if track.window is not None else case.output.field_every
    snapshots = 8.0 * (n_steps // field_every + 1) * 2 * n_track if field_every else 0.0
    # the recorded histories are held while the run goes, then handed to the writer: twice
    memory = _BASE_MEMORY + matrices + 2.0 * output + snapshots + column_memory
    return Cost(memory=memory, seconds=n_steps * per_step + column_seconds, n_dof=n_track + layout.n_dof, n_steps=n_steps, output_bytes=output, column_bytes=column_memory)


def available_memory() -> float:
    """Memory this machine can give a run now [bytes] (MemAvailable where Linux says it)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def time_driver(case: Case, cost: Cost) -> tuple[str, object, str]:
    """The key that makes a run long, its value, and what to do about it."""
    track = case.track
    # against the reference case's 16,667 steps of 400 DOF
    if cost.n_steps / 2e4 >= cost.n_dof / 2e3:
        if case.solver.end_time is not None and case.solver.end_time > case.train.time_to_travel(track.length - case.train.start_position):
            return "solver.end_time", case.solver.end_time, "shorten the run"
        return "solver.time_step", case.solver.time_step, f"a larger time step or a shorter line (track.length = {track.length:g} m) makes it cheaper"
    if track.element_length < 0.1:
        return "track.element_length", track.element_length, "a coarser mesh (0.1-0.5 m is usual) makes it cheaper"
    if track.window is None:
        return "track.length", track.length, "a co-moving window (track.window) models only the line near the train"
    return "track.window", "given", "a shorter window (ahead, behind, slack) makes it cheaper"


def memory_driver(case: Case, cost: Cost) -> tuple[str, object, str]:
    """The key that makes a run large, its value, and what to do about it."""
    out = case.output
    if cost.column_bytes > cost.memory / 2:
        if case.track.element_length < 0.1:
            return "track.element_length", case.track.element_length, "the rail's response to each wheel's force is kept for every DOF the wheels reach: a coarser mesh (0.1-0.5 m is usual) makes it smaller"
        return "track.length", case.track.length, "a co-moving window (track.window) keeps only the line near the train"
    if 2 * cost.output_bytes > cost.memory / 2:
        if case.n_steps > 1_000_000:
            return "solver.time_step", case.solver.time_step, f"{case.n_steps:,} steps are recorded: a larger time step, or record less often (output.every, output.field_every, output.preset = 'summary')"
        fatigue = 24.0 * (case.n_steps + 1) * len(out.fatigue_sections)
        if fatigue > cost.output_bytes / 2:
            return "output.fatigue_sections", f"{len(out.fatigue_sections)} sections", "each records at every step: give fewer"
        if out.field_every and case.track.window is None:
            return "output.field_every", out.field_every, "record the whole track less often (a larger value, or 0)"
        return "output.every", out.every, "record less often (a larger output.every, output.preset = 'summary')"
    return time_driver(case, cost)[:2] + ("a coarser mesh or a co-moving window (track.window) makes the model smaller",)


def check(case: Case, force: bool = False, parallel: int = 1, what: str = "the run") -> Cost:
    """Refuse (a :class:`CaseError` naming the driving key) a run estimated beyond
    :data:`MAX_SECONDS` or beyond the memory available (``parallel`` runs at once); ``force``
    goes on. Returns the estimate."""
    cost = estimate(case)
    if force:
        return cost
    free = available_memory()
    if parallel * cost.memory > MEMORY_SHARE * free:
        key, value, advice = memory_driver(case, cost)
        at_once = f" x {parallel} at once" if parallel > 1 else ""
        raise CaseError(
            key, value,
            f"{what} would need {cost.words()}{at_once}, more than the {MEMORY_SHARE * free / 1e9:.2g} GB this machine can give it: {advice}, or give --force to try anyway",
        )
    if cost.seconds > MAX_SECONDS:
        key, value, advice = time_driver(case, cost)
        raise CaseError(
            key, value,
            f"{what} would take {cost.words()} on one core, more than the {_duration(MAX_SECONDS)} railvib runs without asking: {advice}, or give --force if you mean it",
        )
    return cost


def check_sweep(case: Case, axis_cases: list[list[Case]], n_runs: int, workers: int, force: bool = False) -> None:
    """Refuse a sweep whose costliest case (each axis at its costliest value, the ratios to the
    base case multiplied) is refused by :func:`check` with ``workers`` running at once, or whose
    cases would take longer than :data:`MAX_SWEEP_SECONDS` in all on ``workers`` cores."""
    if force:
        return
    base = estimate(case)
    worst_t = mean_t = worst_m = 1.0
    costliest = case
    for cases in axis_cases:
        if not cases:
            continue
        costs = [estimate(c) for c in cases]
        t = [c.seconds / base.seconds for c in costs]
        m = [(c.memory - _BASE_MEMORY) / (base.memory - _BASE_MEMORY) for c in costs]
        worst_t *= max(t)
        mean_t *= sum(t) / len(t)
        worst_m *= max(m)
        if max(t) > 1.0:
            costliest = cases[t.index(max(t))]
    seconds = base.seconds * worst_t
    memory = _BASE_MEMORY + (base.memory - _BASE_MEMORY) * worst_m
    at_once = min(workers, n_runs)
    free = available_memory()
    if at_once * memory > MEMORY_SHARE * free:
        key, value, advice = memory_driver(costliest, estimate(costliest))
        raise CaseError(
            key, value,
            f"the sweep's largest case would need about {memory / 1e9:.2g} GB, {at_once} at once {at_once * memory / 1e9:.2g} GB, more than the "
            f"{MEMORY_SHARE * free / 1e9:.2g} GB this machine can give: {advice}, fewer --workers, or give --force to try anyway",
        )
    if seconds > MAX_SECONDS:
        key, value, advice = time_driver(costliest, estimate(costliest))
        raise CaseError(
            key, value,
            f"the sweep's costliest case would take about {_duration(seconds)} on one core, more than the {_duration(MAX_SECONDS)} railvib runs without asking: {advice}, or give --force if you mean it",
        )
    total = n_runs * base.seconds * mean_t / max(1, min(workers, os.cpu_count() or 1))
    if total > MAX_SWEEP_SECONDS:
        raise CaseError(
            "--vary", f"{n_runs} cases",
            f"would take about {_duration(total)} on {min(workers, os.cpu_count() or 1)} core(s) ({_duration(base.seconds * mean_t)} a case), more than the {_duration(MAX_SWEEP_SECONDS)} railvib runs without asking: "
            "fewer values, a cluster (--scheduler tcp://...), or give --force if you mean it",
        )
