"""Solver and output settings."""

from __future__ import annotations

from dataclasses import dataclass

from .config import each, finite, interval, nonnegative_int, one_of, param, positive, positive_int
from .integrators import NEWMARK_SCHEMES


@dataclass(frozen=True)
class Solver:
    """Newmark-beta integration of the coupled system, implicit, coupling at the new time level."""

    time_step: float = param(1e-4, unit="s", doc="time step dt", check=positive)
    scheme: str = param("average-acceleration", doc="Newmark coefficient set", check=one_of(*NEWMARK_SCHEMES))
    beta: float | None = param(None, doc="Newmark beta (overrides the scheme's)", check=interval(0.0, 1.0, lo_open=True))
    gamma: float | None = param(None, doc="Newmark gamma (overrides the scheme's)", check=interval(0.0, 1.0, lo_open=True))
    end_time: float | None = param(None, unit="s", doc="end of the run (default: the leading wheelset reaches x = L)", check=positive)
    newton_tolerance: float = param(1e-10, doc="contact-force residual tolerance, relative to the largest static load", check=positive)
    newton_max_iterations: int = param(30, doc="Newton iterations allowed per step", check=positive_int)
    divergence_limit: float = param(1.0, unit="m", doc="a displacement beyond this stops the run as diverged", check=positive)

    @property
    def newmark_beta(self) -> float:
        return self.beta if self.beta is not None else NEWMARK_SCHEMES[self.scheme].beta

    @property
    def newmark_gamma(self) -> float:
        return self.gamma if self.gamma is not None else NEWMARK_SCHEMES[self.scheme].gamma


@dataclass(frozen=True)
class Output:
    """What a run records."""

    every: int = param(1, doc="record every n-th time step", check=positive_int)
    sections: tuple[float, ...] = param((), unit="m", doc="fixed track sections whose response is recorded", check=each(finite))
    field_every: int = param(0, doc="record the whole track every n-th step (0 = never)", check=nonnegative_int)
    vehicles: bool = param(True, doc="record every vehicle DOF (body, bogies, wheelsets); wheelset and contact histories are always kept")
