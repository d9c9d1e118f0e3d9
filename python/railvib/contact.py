"""Wheel–rail contact laws.

A law gives the force ``R`` that one wheel presses on the rail from the compression ``delta``
(wheel minus rail displacement, positive = compressed) and its rate. Each wheelset has two
wheel–rail contacts in parallel, so a wheelset's stiffness and damping are twice the per-wheel
values. The linearized laws are those of Lalewicz & Bryja (2021), *Visco-elastic contact
spring in numerical simulations of train–track system vibrations*, DOI
10.35117/A_ENG_21_06_07_03, after Bryja & Chojnacki (2019):

* ``linear-hertz`` (elastic):     ``R_j = Q_j + k_Hj (V_j - W_j)``
* ``linear-hertz-damped``:         ``R_j = Q_j + k_Hj (V_j - W_j) + d_Hj (dV_j/dt - dW_j/dt)``

with the rail velocity under the moving wheel ``dW/dt = dw/dt + v dw/dx``, and (Esveld; per
wheel, static wheel load ``Q_H = Q_j / 2``, ``m_wheel = M_w / 2``)::

    k_H      = cbrt(3 Q_H E^2 sqrt(R_rail R_wheel) / (2 (1 - nu^2)^2))
    delta_0  = 4 Q_H / ((7 - 3 e^2) k_H)
    ddelta_0 = delta_0 sqrt(k_H / m_wheel)
    d_H      = 3 (1 - e^2) / 4 * k_H / ddelta_0 * delta_0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from .config import interval, param, positive


@dataclass(frozen=True)
class Contact:
    """Contact law and its parameters (shared by every wheel of the train)."""

    law: str = param("linear-hertz", doc="contact law name (see railvib.contact.CONTACT_LAWS)")
    restitution: float = param(0.93, doc="coefficient of restitution e", check=interval(0.0, 1.0, lo_open=True))
    youngs_modulus: float = param(2.1e11, unit="Pa", doc="Young's modulus of wheel and rail steel", check=positive)
    poisson_ratio: float = param(0.3, doc="Poisson's ratio of wheel and rail steel", check=interval(0.0, 0.5, hi_open=True))
    stiffness: float | None = param(None, unit="N/m", doc="per-wheel contact stiffness k_H (default: Hertz formula)", check=positive)
    damping: float | None = param(None, unit="N s/m", doc="per-wheel contact damping d_H (default: hysteresis formula)", check=interval(0.0, math.inf))


def equivalent_radius(wheel_radius: float, rail_radius: float) -> float:
    """R_e = sqrt(R_rail R_wheel) [m]."""
    return math.sqrt(wheel_radius * rail_radius)


def hertz_constant(youngs_modulus: float, poisson_ratio: float, wheel_radius: float, rail_radius: float) -> float:
    """C_H = 2 E sqrt(R_e) / (3 (1 - nu^2)) [N/m^1.5], with R_e = sqrt(R_rail R_wheel)."""
    r_e = equivalent_radius(wheel_radius, rail_radius)
    return 2 * youngs_modulus * math.sqrt(r_e) / (3 * (1 - poisson_ratio**2))


def linearized_hertz_stiffness(wheel_load: float, youngs_modulus: float, poisson_ratio: float, wheel_radius: float, rail_radius: float) -> float:
    """Esveld's k_H = cbrt(3 Q_H E^2 sqrt(R_rail R_wheel) / (2 (1 - nu^2)^2)) [N/m] per wheel.

    It equals the tangent stiffness dF/d(delta) of the Hertz law F = C_H delta^1.5 at the
    static wheel load ``Q_H``."""
    r_e = equivalent_radius(wheel_radius, rail_radius)
    return (3 * wheel_load * youngs_modulus**2 * r_e / (2 * (1 - poisson_ratio**2) ** 2)) ** (1.0 / 3.0)


def linear_static_compression(wheel_load: float, stiffness: float, restitution: float) -> float:
    """delta_0 = 4 Q_H / ((7 - 3 e^2) k_H) [m]."""
    return 4 * wheel_load / ((7 - 3 * restitution**2) * stiffness)


def linear_indentation_speed(compression: float, stiffness: float, wheel_mass: float) -> float:
    """ddelta_0 = delta_0 sqrt(k_H / m_wheel) [m/s] (energy balance of a linear spring)."""
    return compression * math.sqrt(stiffness / wheel_mass)


def hysteresis_damping(stiffness: float, compression: float, indentation_speed: float, restitution: float) -> float:
    """d_H = 3 (1 - e^2) / 4 * k_H / ddelta_0 * delta_0 [N s/m] per wheel."""
    return 3 * (1 - restitution**2) / 4 * stiffness / indentation_speed * compression


@dataclass(frozen=True)
class WheelParameters:
    """Per-wheel contact parameters of one wheelset."""

    stiffness: float
    damping: float


@dataclass(frozen=True)
class LinearHertz:
    """Elastic linearized Hertz spring, two-sided: ``R = Q + k_H delta_dyn``."""

    name: ClassVar[str] = "linear-hertz"
    damped: ClassVar[bool] = False

    def wheel_parameters(self, contact: Contact, wheel_load: float, wheel_mass: float, wheel_radius: float, rail_radius: float) -> WheelParameters:
        k = contact.stiffness or linearized_hertz_stiffness(wheel_load, contact.youngs_modulus, contact.poisson_ratio, wheel_radius, rail_radius)
        return WheelParameters(stiffness=k, damping=0.0)

    @staticmethod
    def force(parameters: WheelParameters, wheel_load: float, compression: float, rate: float) -> float:
        """Per-wheel force for the dynamic compression ``compression`` (static part excluded)."""
        return wheel_load + parameters.stiffness * compression + parameters.damping * rate

    @staticmethod
    def derivatives(parameters: WheelParameters, compression: float, rate: float) -> tuple[float, float]:
        return parameters.stiffness, parameters.damping


@dataclass(frozen=True)
class LinearHertzDamped(LinearHertz):
    """Visco-elastic linearized Hertz spring (hysteresis damping), two-sided."""

    name: ClassVar[str] = "linear-hertz-damped"
    damped: ClassVar[bool] = True

    def wheel_parameters(self, contact: Contact, wheel_load: float, wheel_mass: float, wheel_radius: float, rail_radius: float) -> WheelParameters:
        k = LinearHertz().wheel_parameters(contact, wheel_load, wheel_mass, wheel_radius, rail_radius).stiffness
        if contact.damping is not None:
            return WheelParameters(stiffness=k, damping=contact.damping)
        delta0 = linear_static_compression(wheel_load, k, contact.restitution)
        speed0 = linear_indentation_speed(delta0, k, wheel_mass)
        return WheelParameters(stiffness=k, damping=hysteresis_damping(k, delta0, speed0, contact.restitution))


CONTACT_LAWS = {law.name: law for law in (LinearHertz(), LinearHertzDamped())}


def get_law(name: str, path: str = "contact.law"):
    from .errors import CaseError

    try:
        return CONTACT_LAWS[name]
    except KeyError:
        raise CaseError(path, name, "is not a known contact law; allowed: " + ", ".join(repr(n) for n in CONTACT_LAWS)) from None
