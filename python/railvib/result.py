"""The result of one simulation, and its conversion to an xarray Dataset."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .case import Case


@dataclass
class Result:
    """Histories of one run (SI units; displacements positive downward).

    Arrays over ``(time, wheelset)`` have one column per wheelset, leading first; over
    ``(time, section)`` one column per fixed section of ``case.output.sections``."""

    case: Case
    time: np.ndarray
    wheelset_offset: np.ndarray
    vehicle_of_wheelset: np.ndarray
    static_load: np.ndarray
    contact_stiffness: np.ndarray
    contact_damping: np.ndarray
    contact_force: np.ndarray
    wheelset_displacement: np.ndarray
    wheelset_velocity: np.ndarray
    wheelset_acceleration: np.ndarray
    rail_displacement_under_wheel: np.ndarray
    rail_velocity_under_wheel: np.ndarray
    vehicle_dof_names: list
    vehicle_displacement: np.ndarray
    vehicle_velocity: np.ndarray
    vehicle_acceleration: np.ndarray
    sections: np.ndarray
    track_displacement: np.ndarray
    track_velocity: np.ndarray
    track_acceleration: np.ndarray
    bending_moment: np.ndarray
    node_positions: np.ndarray
    field_time: np.ndarray
    track_displacement_field: np.ndarray
    bending_moment_field: np.ndarray
    track_state_displacement: np.ndarray  # (field_time, free track DOF): the full beam state
    track_state_velocity: np.ndarray
    newton_iterations: int = 0
    newton_max_iterations: int = 0
    n_steps: int = 0
    n_dof: int = 0
    solver_seconds: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def wheelset_position(self) -> np.ndarray:
        """s_j(t) = start + v t - d_j [m], shape (time, wheelset)."""
        tr = self.case.train
        return tr.start_position + tr.speed * self.time[:, None] - self.wheelset_offset[None, :]

    @property
    def contact_force_percent(self) -> np.ndarray:
        """Contact force as a percentage of the static load (100 % = static)."""
        return 100.0 * self.contact_force / self.static_load[None, :]

    def to_xarray(self):
        from .netcdf import result_to_dataset

        return result_to_dataset(self)
