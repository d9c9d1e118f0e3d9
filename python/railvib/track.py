"""The track: an Euler–Bernoulli beam (both rails) on a damped Winkler foundation.

    EJ (w'''' + mu dw''''/dt) + k(x) w + c(x) dw/dt + m d2w/dt2 = sum_j R_j delta(x - s_j)

with ``EJ = count * E * I_rail`` and ``m = count * m_rail``. Displacements are positive
downward, ``x`` runs from the start of the deformable section; outside ``[0, length]`` the
track is rigid.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .config import interval, nonnegative, one_of, param, positive, positive_int
from .errors import CaseError
from .irregularity import Defect, Irregularity, MeasuredProfile


#: the most beam elements a track may have (the core's limit too)
MAX_ELEMENTS = 10_000_000


@dataclass(frozen=True)
class Rail:
    """One rail; the track beam carries ``count`` of them in parallel."""

    youngs_modulus: float = param(unit="Pa", doc="Young's modulus of the rail steel", check=positive, plausible=(1.5e11, 2.5e11), slip="GPa typed as Pa? ({value:g} GPa = {pa:g} Pa)")
    second_moment: float = param(unit="m^4", doc="second moment of area of one rail", check=positive, plausible=(3e-6, 1e-4), slip="cm^4 typed as m^4? ({value:g} cm^4 = {m4:g} m^4)")
    mass_per_length: float = param(unit="kg/m", doc="mass of one rail per metre", check=positive, plausible=(15.0, 100.0), slip="the mass of both rails, or of the whole track?")
    poisson_ratio: float = param(0.3, doc="Poisson's ratio of the rail steel", check=interval(0.0, 0.5, hi_open=True))
    head_radius: float = param(0.3, unit="m", doc="transverse radius of the rail head (Hertz contact)", check=positive, plausible=(0.05, 1.0), slip="mm typed as m?")
    retardation_time: float = param(0.0, unit="s", doc="Kelvin-Voigt retardation time mu of the rail", check=nonnegative, plausible=(0.0, 1e-2))
    count: int = param(2, doc="number of rails carried by the beam", check=positive_int)
    section_modulus: float | None = param(
        None, unit="m^3", doc="elastic section modulus of one rail at the foot (gives rail stress)", check=positive
    )


@dataclass(frozen=True)
class FoundationSegment:
    """Winkler foundation stiffness and damping per unit length on ``[start, end)``."""

    start: float = param(unit="m", doc="start of the segment", check=nonnegative)
    end: float = param(unit="m", doc="end of the segment", check=positive)
    stiffness: float = param(unit="N/m^2", doc="foundation stiffness per unit length k", check=nonnegative, plausible=(1e6, 1e10), slip="kN/m^2 or MN/m^2 typed as N/m^2?")
    damping: float = param(0.0, unit="N s/m^2", doc="foundation damping per unit length c", check=nonnegative, plausible=(0.0, 1e7))
    ramp: str = param("step", doc="how k and c pass from the previous segment's values: step, linear or cosine", check=one_of("step", "linear", "cosine"))
    ramp_length: float = param(0.0, unit="m", doc="length of the ramp, centred on the segment's start", check=nonnegative)


@dataclass(frozen=True)
class Track:
    """The deformable track section ``[0, length]`` and its beam finite-element mesh."""

    length: float = param(unit="m", doc="length L of the deformable track", check=positive)
    element_length: float = param(unit="m", doc="beam element length l (must divide the track length)", check=positive, plausible=(0.01, 2.0), slip="elements this long cannot resolve the rail's bending between sleepers (0.1-0.5 m is usual)")
    rail: Rail = param(doc="rail properties")
    foundation: tuple[FoundationSegment, ...] = param(doc="foundation segments covering [0, length] in order")
    boundary: str = param("clamped", doc="beam end conditions: clamped (w = w' = 0) or pinned (w = 0)", check=one_of("clamped", "pinned"))
    irregularity: tuple[Irregularity, ...] = param((), doc="vertical rail irregularity: one kind-tagged table or an array of them, summed (railvib.irregularity)")
    defects: tuple[Defect, ...] = param((), doc="local rail defects: dipped joints, joint steps, squats (railvib.irregularity)")
    irregularity_taper: float = param(2.0, unit="m", doc="the irregularity starts at the leading wheelset's position at t = 0 and grows over this length", check=positive)

    @property
    def bending_stiffness(self) -> float:
        """EJ of the track beam [N m^2]."""
        return self.rail.count * self.rail.youngs_modulus * self.rail.second_moment

    @property
    def mass_per_length(self) -> float:
        """m of the track beam [kg/m]."""
        return self.rail.count * self.rail.mass_per_length

    @property
    def n_elements(self) -> int:
        return int(round(self.length / self.element_length))

    def with_foundation(self, *segments: FoundationSegment) -> "Track":
        """A copy of this track with other foundation segments."""
        return dataclasses.replace(self, foundation=tuple(segments))

    def with_element_length(self, element_length: float) -> "Track":
        """A copy of this track with another mesh size."""
        return dataclasses.replace(self, element_length=element_length)

    def validate(self, path: str = "track") -> None:
        """Cross-field checks: the mesh divides the track, segments tile it exactly."""
        n = self.length / self.element_length
        if not n <= MAX_ELEMENTS:
            raise CaseError(
                f"{path}.element_length",
                self.element_length,
                f"gives {n:.3g} elements on the {self.length:g} m track; at most {MAX_ELEMENTS:.0e} are allowed (a 1,000 km line at 0.1 m elements)",
            )
        if n < 2 - 1e-9:
            raise CaseError(f"{path}.element_length", self.element_length, f"must be at most half the track length {self.length:g} m (the beam needs at least 2 elements)")
        if abs(n - round(n)) > 1e-9 * max(1.0, n) or round(n) < 1:
            raise CaseError(
                f"{path}.element_length",
                self.element_length,
                f"must divide the track length {self.length:g} m into a whole number of elements "
                f"(gives {n:.6g})",
            )
        if not self.foundation:
            raise CaseError(f"{path}.foundation", [], "must have at least one segment")
        for i, k in enumerate(self.irregularity):
            if hasattr(k, "validate"):
                k.validate(f"{path}.irregularity[{i}]")
            if isinstance(k, MeasuredProfile):
                k._data(f"{path}.irregularity[{i}]")
        tol = 1e-9 * self.length
        expected = 0.0
        for i, seg in enumerate(self.foundation):
            p = f"{path}.foundation[{i}]"
            if not seg.end > seg.start:
                raise CaseError(f"{p}.end", seg.end, f"must be greater than start = {seg.start:g} m")
            if seg.start < expected - tol:
                raise CaseError(f"{p}.start", seg.start, f"overlaps the previous segment, which ends at {expected:g} m; segments must not overlap")
            if seg.start > expected + tol:
                raise CaseError(f"{p}.start", seg.start, f"leaves a gap after {expected:g} m; segments must cover the track without gaps")
            if seg.ramp != "step":
                if i == 0:
                    raise CaseError(f"{p}.ramp", seg.ramp, "the first segment has no previous one to ramp from; use 'step'")
                if not seg.ramp_length > 0:
                    raise CaseError(f"{p}.ramp_length", seg.ramp_length, f"must be > 0 for a {seg.ramp!r} ramp")
                prev = self.foundation[i - 1]
                room = 2 * min(seg.end - seg.start, prev.end - prev.start)
                if seg.ramp_length > room:
                    raise CaseError(f"{p}.ramp_length", seg.ramp_length, f"must be at most {room:g} m: half of it lies in each neighbouring segment, which it must not cross")
            elif seg.ramp_length:
                raise CaseError(f"{p}.ramp_length", seg.ramp_length, "applies to a 'linear' or 'cosine' ramp only")
            expected = seg.end
        if abs(expected - self.length) > tol:
            raise CaseError(
                f"{path}.foundation[{len(self.foundation) - 1}].end",
                expected,
                f"the last segment must end at the track length {self.length:g} m",
            )

    def foundation_at(self, x: float) -> FoundationSegment:
        for seg in self.foundation:
            if seg.start <= x < seg.end:
                return seg
        return self.foundation[-1]


def critical_speed(track: Track, x: float = 0.0) -> float:
    """Critical speed of a constant moving load on the undamped Winkler beam: (4 k EJ / m^2)^(1/4) [m/s]."""
    k = np.float64(track.foundation_at(x).stiffness)
    with np.errstate(all="ignore"):  # extreme inputs give 0 or inf, not an exception
        return float(np.sqrt(2.0) * (k * np.float64(track.bending_stiffness)) ** 0.25 / np.sqrt(np.float64(track.mass_per_length)))


__all__ = ["Rail", "FoundationSegment", "Track", "critical_speed"]
