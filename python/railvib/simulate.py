"""simulate(case) -> Result: assemble the model and run the compiled time loop once."""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from . import _core
from .beam import assemble_track, nodal_displacements
from .case import Case
from .contact import get_law
from .errors import CaseError, ConvergenceError, DivergenceError, SimulationError
from .result import ContactLossEvents, Result


@dataclass(frozen=True)
class InitialState:
    """Optional initial displacements and velocities (free track DOFs, vehicle DOFs)."""

    track_displacement: np.ndarray | None = None
    track_velocity: np.ndarray | None = None
    vehicle_displacement: np.ndarray | None = None
    vehicle_velocity: np.ndarray | None = None


def contact_laws(case: Case, layout) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Core law names and parameters per wheelset, and each wheelset's tangent stiffness and
    damping at the static state (two wheels in parallel) [N/m, N s/m]."""
    law = get_law(case.contact.law)
    n = layout.n_wheelsets
    names, params = [], np.zeros((n, 6))
    k = np.zeros(n)
    d = np.zeros(n)
    for j in range(n):
        if layout.dofs[j] < 0:
            names.append("linear")
            continue
        wheel_load = layout.static_loads[j] / 2
        p = law.wheel_parameters(
            case.contact,
            wheel_load=wheel_load,
            wheel_mass=layout.wheelset_masses[j] / 2,
            wheel_radius=layout.wheel_radii[j],
            rail_radius=case.track.rail.head_radius,
        )
        name, par = law.core_law(p, case.contact.one_sided)
        names.append(name)
        params[j] = par
        k[j], d[j] = 2 * p.tangent_stiffness(wheel_load), 2 * p.static_damping()
    return names, params, k, d


def contact_parameters(case: Case, layout) -> tuple[np.ndarray, np.ndarray]:
    """Per-wheelset contact stiffness and damping at the static state [N/m, N s/m]."""
    _, _, k, d = contact_laws(case, layout)
    return k, d


def _blocks(layout, index: int) -> np.ndarray:
    if not layout.blocks:
        return np.zeros(0)
    return np.concatenate([b[index].ravel() for b in layout.blocks])


def _vector(name: str, value, n: int) -> np.ndarray:
    if value is None:
        return np.zeros(0)
    a = np.ascontiguousarray(value, dtype=float)
    if a.shape != (n,):
        raise CaseError(f"initial_state.{name}", a.shape, f"must be a vector of length {n}")
    if not np.all(np.isfinite(a)):
        raise CaseError(f"initial_state.{name}", "non-finite entries", "must be finite")
    return a


def _run_core(kwargs: dict, n_steps: int, progress):
    """Call the core; with ``progress(done, total)`` the core runs in a worker thread (it
    releases the GIL) while this thread reports its step counter."""
    if progress is None:
        return _core.simulate(**kwargs)
    from concurrent.futures import ThreadPoolExecutor, wait

    counter = _core.Progress()
    with ThreadPoolExecutor(max_workers=1) as pool:
        future = pool.submit(_core.simulate, progress=counter, **kwargs)
        while not wait([future], timeout=0.1).done:
            progress(counter.steps(), n_steps)
        raw = future.result()
    progress(n_steps, n_steps)
    return raw


def simulate(case: Case, initial_state: InitialState | None = None, progress=None) -> Result:
    """Run one case and return its :class:`~railvib.result.Result`.

    ``progress``, if given, is called as ``progress(steps_done, total_steps)`` about ten
    times a second while the time loop runs.

    Raises :class:`~railvib.errors.CaseError` for invalid input and
    :class:`~railvib.errors.DivergenceError` when the response blows up.
    """
    case.validate()
    system = assemble_track(case.track)
    layout = case.train.layout()
    law_names, law_params, k_contact, d_contact = contact_laws(case, layout)
    sections = np.array(case.output.sections, dtype=float)
    init = initial_state or InitialState()
    n_steps = case.n_steps
    t0 = _time.perf_counter()
    try:
        kwargs = dict(
            track_mass=system.mass.ravel(),
            track_damping=system.damping.ravel(),
            track_stiffness=system.stiffness.ravel(),
            half_bandwidth=system.mass.shape[1] - 1,
            element_length=system.element_length,
            element_dofs=np.ascontiguousarray(system.element_dofs.ravel(), dtype=np.int64),
            vehicle_block_sizes=np.ascontiguousarray(layout.block_sizes, dtype=np.int64),
            vehicle_mass=_blocks(layout, 0),
            vehicle_damping=_blocks(layout, 1),
            vehicle_stiffness=_blocks(layout, 2),
            wheel_offset=layout.offsets,
            wheel_dof=layout.dofs,
            wheel_static_load=layout.static_loads,
            wheel_law=law_names,
            wheel_law_params=np.ascontiguousarray(law_params),
            dt=case.solver.time_step,
            beta=case.solver.newmark_beta,
            gamma=case.solver.newmark_gamma,
            n_steps=n_steps,
            speed=case.train.speed,
            lead_start=case.train.start_position,
            every=case.output.every,
            sections=sections,
            field_every=case.output.field_every,
            record_vehicles=case.output.vehicles,
            newton_tol=case.solver.newton_tolerance,
            newton_max_iter=case.solver.newton_max_iterations,
            divergence_limit=case.solver.divergence_limit,
            init_track_u=_vector("track_displacement", init.track_displacement, system.n_dof),
            init_track_v=_vector("track_velocity", init.track_velocity, system.n_dof),
            init_vehicle_u=_vector("vehicle_displacement", init.vehicle_displacement, layout.n_dof),
            init_vehicle_v=_vector("vehicle_velocity", init.vehicle_velocity, layout.n_dof),
            element_matrices=np.ascontiguousarray(system.element_matrices.ravel()),
        )
        raw = _run_core(kwargs, n_steps, progress)
    except _core.DivergedError as exc:
        raise DivergenceError(f"{exc}; try a smaller solver.time_step or check the case parameters") from None
    except _core.NewtonError as exc:
        raise ConvergenceError(str(exc)) from None
    except _core.CoreFailure as exc:
        raise SimulationError(str(exc)) from None
    solver_seconds = _time.perf_counter() - t0

    n_rec = raw["n_records"]
    n_w = layout.n_wheelsets
    n_v = layout.n_dof if case.output.vehicles else 0
    n_s = len(sections)

    def grid(name: str, width: int) -> np.ndarray:
        return raw[name].reshape(n_rec, width)

    field_u = raw["field_displacement"].reshape(raw["n_fields"], system.n_dof)
    ej = case.track.bending_stiffness
    result = Result(
        case=case,
        time=raw["time"],
        wheelset_offset=layout.offsets,
        vehicle_of_wheelset=layout.vehicle_of_wheelset,
        static_load=layout.static_loads,
        contact_stiffness=k_contact,
        contact_damping=d_contact,
        contact_force=grid("contact_force", n_w),
        wheelset_displacement=grid("wheel_displacement", n_w),
        wheelset_velocity=grid("wheel_velocity", n_w),
        wheelset_acceleration=grid("wheel_acceleration", n_w),
        rail_displacement_under_wheel=grid("rail_displacement", n_w),
        rail_velocity_under_wheel=grid("rail_velocity", n_w),
        rail_acceleration_under_wheel=grid("rail_acceleration", n_w),
        vehicle_dof_names=list(layout.dof_names) if case.output.vehicles else [],
        vehicle_displacement=grid("vehicle_displacement", n_v),
        vehicle_velocity=grid("vehicle_velocity", n_v),
        vehicle_acceleration=grid("vehicle_acceleration", n_v),
        sections=sections,
        track_displacement=grid("section_displacement", n_s),
        track_velocity=grid("section_velocity", n_s),
        track_acceleration=grid("section_acceleration", n_s),
        bending_moment=np.where(np.isfinite(grid("section_moment", n_s)), grid("section_moment", n_s), -ej * grid("section_curvature", n_s)),
        node_positions=system.node_positions,
        field_time=raw["field_time"],
        track_displacement_field=nodal_displacements(system, field_u),
        bending_moment_field=raw["field_moment"].reshape(raw["n_fields"], system.n_elements + 1),
        track_state_displacement=field_u,
        track_state_velocity=raw["field_velocity"].reshape(raw["n_fields"], system.n_dof),
        min_contact_force=raw["min_contact_force"],
        min_contact_force_time=raw["min_contact_force_time"],
        events=ContactLossEvents(
            wheelset=raw["event_wheel"] + 1,
            start_time=raw["event_start_time"],
            end_time=raw["event_end_time"],
            start_position=raw["event_start_position"],
            ended=raw["event_ended"],
        ),
        newton_iterations=int(raw["newton_iterations"]),
        fallback_steps=int(raw["fallback_steps"]),
        newton_max_iterations=int(raw["newton_max_iterations"]),
        n_steps=n_steps,
        n_dof=system.n_dof + layout.n_dof,
        solver_seconds=solver_seconds,
    )
    return result
