"""Newmark-beta time integrators as declarative coefficient sets.

    v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1})
    u_{n+1} = u_n + dt v_n + dt^2 ((1/2 - beta) a_n + beta a_{n+1})
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NewmarkScheme:
    name: str
    beta: float
    gamma: float
    unconditionally_stable: bool
    order: int
    description: str


NEWMARK_SCHEMES = {
    s.name: s
    for s in (
        NewmarkScheme("average-acceleration", 0.25, 0.5, True, 2, "trapezoidal rule; no numerical damping (the reference)"),
        NewmarkScheme("linear-acceleration", 1.0 / 6.0, 0.5, False, 2, "conditionally stable, dt < 0.551 T_min"),
        NewmarkScheme("damped-newmark", 0.3025, 0.6, True, 1, "gamma > 1/2: numerical damping of high frequencies, first order"),
    )
}
