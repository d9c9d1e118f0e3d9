"""Rail irregularities, local rail defects and wheel defects: the excitation of the contact.

Every profile is **positive downward**: material missing under the contact (a dip of the rail
surface, a flat of the wheel), so the contact compression is ``g = V - W - r`` and its rate
``gdot = dV/dt - dW/dt - v dr/dx`` (the core's one formula, ``problem.rs``). ``r`` is measured
from the ideal smooth rail (and the round wheel); a profile may start before ``x = 0`` so that
the wheels are excited on the rigid approach too.

Kinds (kind-tagged case tables; only a kind's own keys are accepted):

* ``[track.irregularity]`` (one table or an array of tables, summed): ``harmonic``, ``psd`` (a
  random profile from a standard spectrum, see :data:`SPECTRA`), ``profile`` (measured, from CSV);
* ``[[track.defects]]``: ``dipped-joint``, ``joint-step``, ``squat``;
* ``[[train.wheel_defects]]`` on a wheelset of the train (1 = leading): ``wheel-flat``,
  ``out-of-round``.

Python turns all of them into samples on uniform grids (fine enough for the shortest feature)
and the compiled core interpolates them (``excitation.rs``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from .config import finite, interval, nonnegative, one_of, param, positive, positive_int
from .errors import ABSENT, CaseError

# --------------------------------------------------------------------------- spectra


@dataclass(frozen=True)
class Spectrum:
    """A one-sided vertical-profile spectrum ``S(Ω)`` [m² / (rad/m)] of the spatial angular
    frequency ``Ω = 2π / λ`` [rad/m]: the profile's variance over a band is ``∫ S dΩ``."""

    name: str
    source: str
    band: tuple[float, float]  # stated validity, wavelengths [m]

    def __call__(self, omega: np.ndarray) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError


@dataclass(frozen=True)
class FraSpectrum(Spectrum):
    """FRA: ``S = k A_v Ω_c² / (Ω² (Ω² + Ω_c²))`` with ``k = 0.25``, ``Ω_c = 0.8245 rad/m``, ``A_v``
    in cm²·rad/m (``S`` in cm²/(rad/m), converted to m²)."""

    a_v: float = 0.0

    def __call__(self, omega):
        oc = 0.8245
        return 1e-4 * 0.25 * self.a_v * oc**2 / (omega**2 * (omega**2 + oc**2))


@dataclass(frozen=True)
class GermanSpectrum(Spectrum):
    """German (DB): ``S = A_v Ω_c² / ((Ω² + Ω_r²)(Ω² + Ω_c²))`` [m²/(rad/m)], ``Ω_c = 0.8246``,
    ``Ω_r = 0.0206 rad/m``."""

    a_v: float = 0.0

    def __call__(self, omega):
        oc, orr = 0.8246, 0.0206
        return self.a_v * oc**2 / ((omega**2 + orr**2) * (omega**2 + oc**2))


@dataclass(frozen=True)
class SncfSpectrum(Spectrum):
    """SNCF: ``S(n) = A / (1 + n / 0.0489)³`` per cycle/m (``n = Ω / 2π``), taken as m²/(cycle/m)
    and converted to rad/m: ``S(Ω) = S(n) / 2π``."""

    a: float = 0.0

    def __call__(self, omega):
        n = omega / (2 * math.pi)
        return self.a / (1 + n / 0.0489) ** 3 / (2 * math.pi)


_FRA = (1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339)
SPECTRA: dict[str, Spectrum] = {
    **{f"fra-{c}": FraSpectrum(f"fra-{c}", "US FRA track classes (Hamid & Yang 1981), constants as in TTB-2D A04_Options.m", (1.524, 304.8), a_v=a) for c, a in zip(range(1, 7), _FRA)},
    "german-low": GermanSpectrum("german-low", "DB low disturbance, constants as in TTB-2D A04_Options.m", (3.0, 150.0), a_v=4.032e-7),
    "german-high": GermanSpectrum("german-high", "DB high disturbance (A_v = 1.08e-6 as commonly quoted; not confirmed from a primary source)", (3.0, 150.0), a_v=1.080e-6),
    "sncf-good": SncfSpectrum("sncf-good", "SNCF good track, A = 0.509 x 308e-6 (units as stated in railvib's docs)", (2.0, 40.0), a=0.509 * 308e-6),
    "sncf-poor": SncfSpectrum("sncf-poor", "SNCF poor track, A = 1.790 x 308e-6", (2.0, 40.0), a=1.790 * 308e-6),
}


# --------------------------------------------------------------------------- rail irregularity kinds


@dataclass(frozen=True)
class Harmonic:
    """``r = amplitude cos(2π (x - start) / wavelength + phase)`` on ``[start, end]``."""

    KIND: ClassVar[str] = "harmonic"

    amplitude: float = param(unit="m", doc="amplitude r0 of the cosine (downward positive)", check=finite)
    wavelength: float = param(unit="m", doc="wavelength λ", check=positive)
    phase: float = param(0.0, unit="rad", doc="phase at x = start", check=finite)
    start: float | None = param(None, unit="m", doc="start of the irregular stretch (default: where the profile grid starts)", check=finite)
    end: float | None = param(None, unit="m", doc="end of the irregular stretch (default: the track end)", check=finite)

    def shortest(self) -> float:
        return self.wavelength

    def sample(self, x: np.ndarray) -> np.ndarray:
        a = x[0] if self.start is None else self.start
        b = x[-1] if self.end is None else self.end
        r = self.amplitude * np.cos(2 * np.pi * (x - a) / self.wavelength + self.phase)
        return np.where((x >= a) & (x <= b), r, 0.0)


@dataclass(frozen=True)
class Psd:
    """A random profile with the one-sided spectrum ``spectrum`` over the wavelength band, by an
    inverse FFT of amplitudes ``sqrt(2 S(Ω_k) ΔΩ)`` with uniform random phases (a sum of cosines
    on the FFT's frequency grid, ``ΔΩ = 2π / (grid length)``): the variance is ``Σ S ΔΩ ≈ ∫ S dΩ``.
    The same seed gives bitwise the same profile."""

    KIND: ClassVar[str] = "psd"

    spectrum: str = param(doc="fra-1 ... fra-6, german-low, german-high, sncf-good, sncf-poor, or custom", check=one_of(*SPECTRA, "custom"))
    min_wavelength: float = param(1.0, unit="m", doc="shortest wavelength generated", check=positive)
    max_wavelength: float = param(100.0, unit="m", doc="longest wavelength generated", check=positive)
    seed: int = param(1, doc="random seed (integer); the same seed gives the same profile", check=lambda s: None if isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**63 else "must be an integer in [0, 2^63)")
    custom_omega: tuple[float, ...] = param((), unit="rad/m", doc="custom spectrum: spatial angular frequencies Ω (ascending)")
    custom_psd: tuple[float, ...] = param((), unit="m^2/(rad/m)", doc="custom spectrum: one-sided S(Ω), interpolated log-log")

    def validate(self, path: str) -> None:
        if not self.min_wavelength < self.max_wavelength:
            raise CaseError(f"{path}.max_wavelength", self.max_wavelength, f"must exceed min_wavelength = {self.min_wavelength:g} m")
        if self.spectrum == "custom":
            om, s = np.asarray(self.custom_omega, float), np.asarray(self.custom_psd, float)
            if len(om) < 2 or len(om) != len(s) or not np.all(np.diff(om) > 0) or not np.all(om > 0) or not np.all(s >= 0):
                raise CaseError(f"{path}.custom_psd", ABSENT, "a custom spectrum needs custom_omega (ascending, > 0) and custom_psd (>= 0) of the same length >= 2")
        elif self.custom_omega or self.custom_psd:
            raise CaseError(f"{path}.custom_psd", ABSENT, f"applies to spectrum = 'custom' only; {self.spectrum!r} is a standard spectrum")

    def density(self, omega: np.ndarray) -> np.ndarray:
        if self.spectrum == "custom":
            lo, ls = np.log(self.custom_omega), np.log(np.maximum(self.custom_psd, 1e-300))
            return np.exp(np.interp(np.log(omega), lo, ls))
        return SPECTRA[self.spectrum](omega)

    def shortest(self) -> float:
        return self.min_wavelength

    def sample(self, x: np.ndarray) -> np.ndarray:
        n = len(x)
        dx = x[1] - x[0]
        # an FFT grid at least twice as long as the longest wavelength, and as the profile
        n_fft = int(2 ** math.ceil(math.log2(max(n, 2 * self.max_wavelength / dx, 16))))
        d_omega = 2 * np.pi / (n_fft * dx)
        k = np.arange(n_fft // 2 + 1)
        omega = k * d_omega
        band = (omega >= 2 * np.pi / self.max_wavelength) & (omega <= 2 * np.pi / self.min_wavelength)
        amp = np.zeros_like(omega)
        amp[band] = np.sqrt(2 * self.density(omega[band]) * d_omega)
        rng = np.random.default_rng(self.seed)
        phase = rng.uniform(0.0, 2 * np.pi, len(omega))
        coeff = amp * np.exp(1j * phase) * (n_fft / 2)
        r = np.fft.irfft(coeff, n_fft)
        return r[:n]


@dataclass(frozen=True)
class MeasuredProfile:
    """A measured profile from a CSV file of ``x [m], r [m]`` rows (a header line is allowed),
    interpolated by a cubic spline without overshoot (PCHIP); zero outside the measured range."""

    KIND: ClassVar[str] = "profile"

    file: str = param(doc="CSV file of x [m], r [m] (relative paths: from the working folder)")

    def _data(self, path: str = "track.irregularity") -> tuple[np.ndarray, np.ndarray]:
        p = Path(self.file)
        try:
            data = np.genfromtxt(p, delimiter=",", comments="#", skip_header=0, invalid_raise=True)
        except (OSError, ValueError) as exc:
            raise CaseError(f"{path}.file", self.file, f"cannot be read as a CSV of x, r rows ({exc})") from None
        if data.ndim == 2 and np.isnan(data[0]).all():
            data = data[1:]  # a header line
        if data.ndim != 2 or data.shape[1] < 2 or len(data) < 4 or not np.all(np.isfinite(data[:, :2])):
            raise CaseError(f"{path}.file", self.file, "must hold at least 4 rows of two finite numbers x [m], r [m]")
        x, r = data[:, 0], data[:, 1]
        if not np.all(np.diff(x) > 0):
            raise CaseError(f"{path}.file", self.file, "x must increase strictly from row to row")
        return x, r

    def shortest(self) -> float:
        x, _ = self._data()
        return 4 * float(np.min(np.diff(x)))

    def sample(self, x: np.ndarray) -> np.ndarray:
        from scipy.interpolate import PchipInterpolator

        xm, rm = self._data()
        inside = (x >= xm[0]) & (x <= xm[-1])
        out = np.zeros_like(x)
        out[inside] = PchipInterpolator(xm, rm)(x[inside])
        return out


Irregularity = Harmonic | Psd | MeasuredProfile


# --------------------------------------------------------------------------- local rail defects


def _cosine_dip(s: np.ndarray, length: float, depth: float) -> np.ndarray:
    """``depth/2 (1 - cos(2π s / length))`` for ``0 <= s <= length``, 0 elsewhere."""
    inside = (s >= 0) & (s <= length)
    return np.where(inside, 0.5 * depth * (1 - np.cos(2 * np.pi * s / length)), 0.0)


@dataclass(frozen=True)
class DippedJoint:
    """A dipped joint or weld centred at ``position``: a (1 - cos) dip of ``depth`` over
    ``length`` (``shape = "cosine"``), or a V of straight flanks meeting at the joint
    (``shape = "v"``, the total dip angle ``4 depth / length``)."""

    KIND: ClassVar[str] = "dipped-joint"

    position: float = param(unit="m", doc="joint position", check=finite)
    depth: float = param(unit="m", doc="depth of the dip", check=positive)
    length: float = param(unit="m", doc="length of the dipped zone", check=positive)
    shape: str = param("cosine", doc="cosine (1 - cos) or v (straight flanks)", check=one_of("cosine", "v"))

    def shortest(self) -> float:
        return self.length

    def sample(self, x: np.ndarray) -> np.ndarray:
        s = x - (self.position - 0.5 * self.length)
        if self.shape == "cosine":
            return _cosine_dip(s, self.length, self.depth)
        half = 0.5 * self.length
        return np.where(np.abs(x - self.position) <= half, self.depth * (1 - np.abs(x - self.position) / half), 0.0)


@dataclass(frozen=True)
class JointStep:
    """A step in the rail surface at ``position``: ``height`` > 0 is a step up (the rail after
    the joint is higher), < 0 a step down; the wheel meets it over a (1 - cos) ramp of
    ``length`` (a true step has no finite slope)."""

    KIND: ClassVar[str] = "joint-step"

    position: float = param(unit="m", doc="joint position", check=finite)
    height: float = param(unit="m", doc="step height, > 0 up, < 0 down", check=finite)
    length: float = param(0.02, unit="m", doc="length of the ramp over which the step is taken", check=positive)

    def shortest(self) -> float:
        return self.length

    def sample(self, x: np.ndarray) -> np.ndarray:
        s = np.clip((x - self.position + 0.5 * self.length) / self.length, 0.0, 1.0)
        return -self.height * 0.5 * (1 - np.cos(np.pi * s))


@dataclass(frozen=True)
class Squat:
    """A squat or local dip: a (1 - cos) dip of ``depth`` over ``length`` centred at ``position``."""

    KIND: ClassVar[str] = "squat"

    position: float = param(unit="m", doc="centre of the dip", check=finite)
    depth: float = param(unit="m", doc="depth of the dip", check=positive)
    length: float = param(unit="m", doc="length of the dip", check=positive)

    def shortest(self) -> float:
        return self.length

    def sample(self, x: np.ndarray) -> np.ndarray:
        return _cosine_dip(x - (self.position - 0.5 * self.length), self.length, self.depth)


Defect = DippedJoint | JointStep | Squat


# --------------------------------------------------------------------------- wheel defects


@dataclass(frozen=True)
class WheelFlat:
    """A wheel flat of ``length`` on wheelset ``wheelset`` (1 = leading). ``geometry = "new"``:
    a chord; the material missing at the contact when the wheel has turned ``φ`` from the flat's
    centre is ``R (1 - cos θ0 / cos φ)``, ``θ0 = length / 2R`` (depth ``R (1 - cos θ0)``).
    ``"worn"``: a rounded flat, ``depth/2 (1 - cos(2π s / length))`` over the rolled distance
    ``s`` across it, with ``depth`` given or the new flat's. ``angle`` [deg]: how far the wheel
    must turn from t = 0 until the flat's centre reaches the contact; it comes round every 2πR."""

    KIND: ClassVar[str] = "wheel-flat"

    wheelset: int = param(doc="wheelset of the train, 1 = leading", check=positive_int)
    length: float = param(unit="m", doc="flat length", check=positive)
    geometry: str = param("new", doc="new (a sharp chord) or worn (rounded)", check=one_of("new", "worn"))
    depth: float | None = param(None, unit="m", doc="depth of a worn flat (default: that of the new flat of this length)", check=positive)
    angle: float = param(90.0, unit="deg", doc="rotation from t = 0 until the flat meets the rail", check=interval(0.0, 360.0))

    def shortest(self) -> float:
        return self.length

    def sample(self, s: np.ndarray, radius: float) -> np.ndarray:
        """Missing material at the contact after the wheel rolled ``s`` [m] (periodic in 2πR)."""
        period = 2 * np.pi * radius
        centre = np.deg2rad(self.angle) * radius
        d = (s - centre + 0.5 * period) % period - 0.5 * period  # rolled distance from the flat's centre
        theta0 = self.length / (2 * radius)
        if self.geometry == "new":
            phi = d / radius
            return np.where(np.abs(phi) <= theta0, radius * (1 - np.cos(theta0) / np.cos(np.clip(phi, -theta0, theta0))), 0.0)
        depth = self.depth if self.depth is not None else radius * (1 - math.cos(theta0))
        return _cosine_dip(d + 0.5 * self.length, self.length, depth)


@dataclass(frozen=True)
class OutOfRound:
    """Out-of-roundness of wheelset ``wheelset``: ``amplitude cos(order s / R + phase)`` over the
    rolled distance ``s`` (``order`` lobes round the wheel)."""

    KIND: ClassVar[str] = "out-of-round"

    wheelset: int = param(doc="wheelset of the train, 1 = leading", check=positive_int)
    order: int = param(doc="harmonic order (number of lobes)", check=positive_int)
    amplitude: float = param(unit="m", doc="radial amplitude", check=nonnegative)
    phase: float = param(0.0, unit="rad", doc="phase at t = 0", check=finite)

    def shortest(self) -> float:
        return math.inf

    def sample(self, s: np.ndarray, radius: float) -> np.ndarray:
        return self.amplitude * np.cos(self.order * s / radius + self.phase)


WheelDefect = WheelFlat | OutOfRound

#: the most samples a rail profile grid may have
MAX_SAMPLES = 20_000_000


def rail_grid(case) -> tuple[float, float, float] | None:
    """``(x_start, x_end, dx)`` of the rail-profile grid of a case, or None when the rail is smooth."""
    tr = case.track
    if not tr.irregularity and not tr.defects:
        return None
    x_lo = min(0.0, float(case.train.wheelset_positions(0.0).min())) - 1.0
    x_hi = tr.length + 1.0
    for d in tr.defects:
        x_lo = min(x_lo, d.position - d.length - 1.0)
    shortest = min([k.shortest() for k in tr.irregularity] + [d.shortest() for d in tr.defects])
    dx = min(shortest / 20.0, tr.element_length / 4.0, 0.05)
    return x_lo, x_hi, dx


def taper(x: np.ndarray, start: float, length: float) -> np.ndarray:
    """0 before ``start``, a (1 - cos) ramp over ``length``, 1 after: the irregularity begins at
    the leading wheelset's position at t = 0 and grows smoothly, so that no wheelset starts on a
    step of the profile (the train starts at rest on a smooth rail)."""
    s = np.clip((x - start) / length, 0.0, 1.0) if length > 0 else (x >= start).astype(float)
    return 0.5 * (1 - np.cos(np.pi * s))


def sample_rail(case) -> dict | None:
    """The core's rail profile ``{x0, dx, values}`` of a case (None when the rail is smooth)."""
    grid = rail_grid(case)
    if grid is None:
        return None
    x_lo, x_hi, dx = grid
    n = int(math.ceil((x_hi - x_lo) / dx)) + 1
    if n > MAX_SAMPLES:
        raise CaseError("track.irregularity", ABSENT, f"needs {n:.3g} profile samples of {dx:g} m over {x_hi - x_lo:g} m; at most {MAX_SAMPLES:.0e}: raise the shortest wavelength or defect length")
    x = x_lo + dx * np.arange(n)
    r = np.zeros(n)
    for k in case.track.irregularity:
        r += k.sample(x)
    r *= taper(x, case.train.start_position, case.track.irregularity_taper)
    for d in case.track.defects:
        r += d.sample(x)
    return {"x0": float(x_lo), "dx": float(dx), "values": r}


def sample_wheels(case) -> list | None:
    """The core's per-wheel profiles (None entries for round wheels), or None without defects."""
    defects = case.train.wheel_defects
    if not defects:
        return None
    layout = case.train.layout()
    start = case.train.wheelset_positions(0.0)
    out: list = [None] * layout.n_wheelsets
    for j in sorted({d.wheelset - 1 for d in defects}):
        on_wheel = [d for d in defects if d.wheelset - 1 == j]
        radius = float(layout.wheel_radii[j])
        period = 2 * math.pi * radius
        # one grid per wheel, fine enough for the shortest of its defects
        n = max(64, int(math.ceil(period / min(min(d.shortest() for d in on_wheel) / 40.0, 0.01))))
        s = period * np.arange(n) / n
        values = sum(d.sample(s, radius) for d in on_wheel)
        out[j] = {"period": period, "start": float(start[j]), "values": values.tolist()}
    return out


def core_excitation(case) -> dict | None:
    rail = sample_rail(case)
    wheels = sample_wheels(case)
    if rail is None and wheels is None:
        return None
    if rail is not None:
        rail["values"] = rail["values"].tolist()
    return {"rail": rail, "wheels": wheels or []}
