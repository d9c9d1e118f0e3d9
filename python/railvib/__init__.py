"""railvib: vertical train–track vibrations.

An Euler–Bernoulli track beam on a damped Winkler foundation (Hermite finite elements),
trains of 10-DOF vehicles, linearized and nonlinear Hertz contact, and implicit (Newmark,
HHT-alpha, generalized-alpha) or explicit (Zhai) time integration, after Lalewicz & Bryja
(2021).

    >>> import railvib
    >>> case = railvib.example_case("stiffness-step")
    >>> result = railvib.simulate(case)
    >>> ds = result.to_xarray()
"""

__version__ = "0.1.0"

from .case import Case, case_from_toml, example_case, load_case
from .contact import CONTACT_LAWS, Contact
from .integrators import SCHEMES
from .errors import CaseError, ConvergenceError, DivergenceError, OutputError, RailvibError, SimulationError
from .result import Result
from .settings import Output, Solver
from .simulate import InitialState, simulate
from .track import Absorbing, FoundationSegment, Rail, Track, Window
from .train import Train
from .vehicle import MovingLoad, MovingMass, TenDofVehicle

__all__ = [
    "Case",
    "CaseError",
    "CONTACT_LAWS",
    "Contact",
    "ConvergenceError",
    "DivergenceError",
    "FoundationSegment",
    "InitialState",
    "MovingLoad",
    "MovingMass",
    "Output",
    "OutputError",
    "Rail",
    "RailvibError",
    "Result",
    "SCHEMES",
    "SimulationError",
    "Solver",
    "TenDofVehicle",
    "Track",
    "Absorbing",
    "Window",
    "Train",
    "case_from_toml",
    "example_case",
    "load_case",
    "simulate",
]
