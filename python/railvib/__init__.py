"""railvib: vertical train–track vibrations.

An Euler–Bernoulli track beam on a damped Winkler foundation (Hermite finite elements),
trains of 10-DOF vehicles, linearized and nonlinear Hertz contact, and implicit (Newmark,
HHT-alpha, generalized-alpha) or explicit (Zhai) time integration, after Lalewicz & Bryja
(2021).

    >>> import railvib
    >>> case = railvib.example_case("stiffness-step")
    >>> result = railvib.simulate(case)
    >>> ds = result.to_xarray()

The names below are imported on first use (PEP 562), so that ``import railvib`` and the command
line start without numpy, xarray or the compiled core until a command needs them.
"""

from __future__ import annotations

import importlib
import sys
import types

__version__ = "0.1.0"

#: public name -> the submodule that defines it
_EXPORTS = {
    "Case": "case",
    "case_from_toml": "case",
    "example_case": "case",
    "load_case": "case",
    "CONTACT_LAWS": "contact",
    "Contact": "contact",
    "SCHEMES": "integrators",
    "CaseError": "errors",
    "ConvergenceError": "errors",
    "DivergenceError": "errors",
    "OutputError": "errors",
    "RailvibError": "errors",
    "SimulationError": "errors",
    "Result": "result",
    "Output": "settings",
    "Solver": "settings",
    "InitialState": "simulate",
    "simulate": "simulate",
    "Absorbing": "track",
    "FoundationSegment": "track",
    "Rail": "track",
    "Track": "track",
    "Window": "track",
    "Train": "train",
    "MovingLoad": "vehicle",
    "MovingMass": "vehicle",
    "TenDofVehicle": "vehicle",
}

__all__ = sorted(_EXPORTS)


class _Package(types.ModuleType):
    """The package's module type: ``railvib.simulate`` is the function, as when the names were
    imported eagerly. The import system sets a submodule as an attribute of its package when it
    first loads it, which would make ``railvib.simulate`` the module ``railvib/simulate.py``."""

    def __setattr__(self, name, value):
        if name in _EXPORTS and isinstance(value, types.ModuleType) and value.__name__ == f"{__name__}.{name}":
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        try:  # a submodule: railvib.errors, railvib.irregularity, ...
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
