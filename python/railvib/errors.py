"""Exceptions raised by railvib.

Every problem with user input is a :class:`CaseError` that names the field, the value given
and what is allowed; problems during a run are :class:`SimulationError` subclasses.
"""

from __future__ import annotations


class RailvibError(Exception):
    """Base class of all railvib errors."""


class CaseError(RailvibError, ValueError):
    """A case (or a command-line option) is invalid.

    ``field`` is the dotted path of the offending entry (``train.speed``), ``value`` what was
    given and ``allowed`` a sentence saying what is allowed.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        shown = _show(value)
        super().__init__(f"{field} = {shown}: {allowed}" if shown is not None else f"{field}: {allowed}")


class RailvibWarning(UserWarning):
    """A setting that is allowed but probably not meant (a unit slip, a coarse step, ...)."""


class SimulationError(RailvibError, RuntimeError):
    """A simulation could not be completed."""


class DivergenceError(SimulationError):
    """The response grew without bound (or became non-finite); no result is produced."""


class ConvergenceError(SimulationError):
    """An iteration inside a time step did not converge."""


class OutputError(RailvibError, OSError):
    """A result or figure could not be written."""


_ABSENT = object()


def _show(value: object) -> str | None:
    if value is _ABSENT:
        return None
    if isinstance(value, bool):
        return "true" if value else "false"
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


ABSENT = _ABSENT
