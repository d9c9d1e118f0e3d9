//! Thin PyO3 shim over `railvib-core`: plain NumPy arrays in, a dict of NumPy arrays out,
//! one crossing per simulation, the GIL released for the whole time loop.

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use railvib_core::banded::SymBand;
use railvib_core::{ContactLaw, CoreError, InitialState, Settings, Track, Vehicles, Wheel};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

create_exception!(_core, CoreFailure, PyRuntimeError, "Base class of errors raised by the railvib core.");
create_exception!(_core, InputError, CoreFailure, "An array passed to the core is malformed.");
create_exception!(_core, MatrixError, CoreFailure, "A system matrix is singular or not positive definite.");
create_exception!(_core, DivergedError, CoreFailure, "The simulation diverged.");
create_exception!(_core, NewtonError, CoreFailure, "The contact Newton iteration failed to converge.");

/// A step counter that the core updates while it runs; read it from another thread.
#[pyclass(frozen)]
struct Progress {
    steps: Arc<AtomicU64>,
}

#[pymethods]
impl Progress {
    #[new]
    fn new() -> Self {
        Progress { steps: Arc::new(AtomicU64::new(0)) }
    }

    /// Time steps completed so far.
    fn steps(&self) -> u64 {
        self.steps.load(Ordering::Relaxed)
    }
}

fn to_py(e: CoreError) -> PyErr {
    let msg = e.to_string();
    match e {
        CoreError::Input { .. } => InputError::new_err(msg),
        CoreError::NotPositiveDefinite { .. } | CoreError::Singular { .. } => MatrixError::new_err(msg),
        CoreError::Diverged { .. } => DivergedError::new_err(msg),
        CoreError::NewtonFailed { .. } => NewtonError::new_err(msg),
    }
}

fn vec_of(name: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    a.as_slice().map(|s| s.to_vec()).map_err(|_| InputError::new_err(format!("{name}: array must be C-contiguous")))
}

fn ivec_of(name: &str, a: &PyReadonlyArray1<'_, i64>) -> PyResult<Vec<i64>> {
    a.as_slice().map(|s| s.to_vec()).map_err(|_| InputError::new_err(format!("{name}: array must be C-contiguous")))
}

fn law_of(name: &str, params: &[f64], static_load: f64, j: usize) -> PyResult<ContactLaw> {
    let need = |n: usize| -> PyResult<()> {
        if params.len() < n {
            Err(InputError::new_err(format!("wheel {j}: law '{name}' needs {n} parameters, got {}", params.len())))
        } else {
            Ok(())
        }
    };
    match name {
        "linear" => {
            need(3)?;
            Ok(ContactLaw::Linear { stiffness: params[0], damping: params[1], static_load, one_sided: params[2] != 0.0 })
        }
        "power" => {
            need(6)?;
            Ok(ContactLaw::Power {
                stiffness: params[0],
                exponent: params[1],
                damping: params[2],
                damping_exponent: params[3],
                static_compression: params[4],
                static_load,
                one_sided: params[5] != 0.0,
            })
        }
        other => Err(InputError::new_err(format!("wheel {j}: unknown core contact law '{other}' (allowed: 'linear', 'power')"))),
    }
}

/// Run one coupled simulation. See `railvib.simulate` for the meaning of every argument.
#[pyfunction]
#[pyo3(signature = (*, track_mass, track_damping, track_stiffness, half_bandwidth, element_length,
    element_dofs, vehicle_block_sizes, vehicle_mass, vehicle_damping, vehicle_stiffness,
    wheel_offset, wheel_dof, wheel_static_load, wheel_law, wheel_law_params,
    dt, beta, gamma, n_steps, speed, lead_start, every, sections, field_every, record_vehicles,
    newton_tol, newton_max_iter, divergence_limit,
    init_track_u, init_track_v, init_vehicle_u, init_vehicle_v, element_matrices=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    track_mass: PyReadonlyArray1<'py, f64>,
    track_damping: PyReadonlyArray1<'py, f64>,
    track_stiffness: PyReadonlyArray1<'py, f64>,
    half_bandwidth: usize,
    element_length: f64,
    element_dofs: PyReadonlyArray1<'py, i64>,
    vehicle_block_sizes: PyReadonlyArray1<'py, i64>,
    vehicle_mass: PyReadonlyArray1<'py, f64>,
    vehicle_damping: PyReadonlyArray1<'py, f64>,
    vehicle_stiffness: PyReadonlyArray1<'py, f64>,
    wheel_offset: PyReadonlyArray1<'py, f64>,
    wheel_dof: PyReadonlyArray1<'py, i64>,
    wheel_static_load: PyReadonlyArray1<'py, f64>,
    wheel_law: Vec<String>,
    wheel_law_params: PyReadonlyArray2<'py, f64>,
    dt: f64,
    beta: f64,
    gamma: f64,
    n_steps: usize,
    speed: f64,
    lead_start: f64,
    every: usize,
    sections: PyReadonlyArray1<'py, f64>,
    field_every: usize,
    record_vehicles: bool,
    newton_tol: f64,
    newton_max_iter: usize,
    divergence_limit: f64,
    init_track_u: PyReadonlyArray1<'py, f64>,
    init_track_v: PyReadonlyArray1<'py, f64>,
    init_vehicle_u: PyReadonlyArray1<'py, f64>,
    init_vehicle_v: PyReadonlyArray1<'py, f64>,
    element_matrices: Option<PyReadonlyArray1<'py, f64>>,
    progress: Option<PyRef<'py, Progress>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = half_bandwidth;
    let mass = vec_of("track_mass", &track_mass)?;
    if mass.len() % (p + 1) != 0 {
        return Err(InputError::new_err("track_mass: length is not a multiple of half_bandwidth + 1"));
    }
    let n_t = mass.len() / (p + 1);
    let element_dofs = ivec_of("element_dofs", &element_dofs)?;
    if element_dofs.len() % 4 != 0 {
        return Err(InputError::new_err("element_dofs: length is not a multiple of 4"));
    }
    let track = Track {
        mass: SymBand::new(n_t, p, mass, "track_mass").map_err(to_py)?,
        damping: SymBand::new(n_t, p, vec_of("track_damping", &track_damping)?, "track_damping").map_err(to_py)?,
        stiffness: SymBand::new(n_t, p, vec_of("track_stiffness", &track_stiffness)?, "track_stiffness").map_err(to_py)?,
        element_length,
        n_elements: element_dofs.len() / 4,
        element_dofs,
        element_matrices: match &element_matrices {
            Some(a) => vec_of("element_matrices", a)?,
            None => Vec::new(),
        },
    };
    let sizes = ivec_of("vehicle_block_sizes", &vehicle_block_sizes)?;
    if sizes.iter().any(|&s| s <= 0) {
        return Err(InputError::new_err("vehicle_block_sizes: every block size must be positive"));
    }
    let vehicles = Vehicles {
        block_sizes: sizes.iter().map(|&s| s as usize).collect(),
        mass: vec_of("vehicle_mass", &vehicle_mass)?,
        damping: vec_of("vehicle_damping", &vehicle_damping)?,
        stiffness: vec_of("vehicle_stiffness", &vehicle_stiffness)?,
    };
    let offsets = vec_of("wheel_offset", &wheel_offset)?;
    let dofs = ivec_of("wheel_dof", &wheel_dof)?;
    let loads = vec_of("wheel_static_load", &wheel_static_load)?;
    let params = wheel_law_params.as_array();
    let n_w = offsets.len();
    if dofs.len() != n_w || loads.len() != n_w || wheel_law.len() != n_w || params.nrows() != n_w {
        return Err(InputError::new_err("wheel arrays must all have one entry per wheel"));
    }
    let mut wheels = Vec::with_capacity(n_w);
    for j in 0..n_w {
        let row: Vec<f64> = params.row(j).to_vec();
        if row.iter().any(|x| !x.is_finite()) {
            return Err(InputError::new_err(format!("wheel_law_params: wheel {j} has a non-finite parameter")));
        }
        wheels.push(Wheel {
            offset: offsets[j],
            dof: if dofs[j] < 0 { None } else { Some(dofs[j] as usize) },
            static_load: loads[j],
            law: law_of(&wheel_law[j], &row, loads[j], j)?,
        });
    }
    let settings = Settings {
        dt,
        beta,
        gamma,
        n_steps,
        speed,
        lead_start,
        every,
        sections: vec_of("sections", &sections)?,
        field_every,
        record_vehicles,
        newton_tol,
        newton_max_iter,
        divergence_limit,
        progress: progress.map(|p| p.steps.clone()),
    };
    let init = InitialState {
        track_u: vec_of("init_track_u", &init_track_u)?,
        track_v: vec_of("init_track_v", &init_track_v)?,
        vehicle_u: vec_of("init_vehicle_u", &init_vehicle_u)?,
        vehicle_v: vec_of("init_vehicle_v", &init_vehicle_v)?,
    };

    let h = py
        .detach(|| railvib_core::simulate(&track, &vehicles, &wheels, &settings, &init))
        .map_err(to_py)?;

    let out = PyDict::new(py);
    out.set_item("n_records", h.n_records)?;
    out.set_item("n_fields", h.n_fields)?;
    out.set_item("newton_iterations", h.newton_iterations)?;
    out.set_item("newton_max_iterations", h.newton_max_iterations)?;
    out.set_item("fallback_steps", h.fallback_steps)?;
    let ev = &h.events;
    out.set_item("event_wheel", PyArray1::from_vec(py, ev.iter().map(|e| e.wheel as i64).collect::<Vec<i64>>()))?;
    out.set_item("event_start_time", PyArray1::from_vec(py, ev.iter().map(|e| e.start_time).collect::<Vec<f64>>()))?;
    out.set_item("event_end_time", PyArray1::from_vec(py, ev.iter().map(|e| e.end_time).collect::<Vec<f64>>()))?;
    out.set_item("event_start_position", PyArray1::from_vec(py, ev.iter().map(|e| e.start_position).collect::<Vec<f64>>()))?;
    out.set_item("event_ended", PyArray1::from_vec(py, ev.iter().map(|e| e.ended).collect::<Vec<bool>>()))?;
    for (name, v) in [
        ("time", h.time),
        ("contact_force", h.contact_force),
        ("wheel_displacement", h.wheel_displacement),
        ("wheel_velocity", h.wheel_velocity),
        ("wheel_acceleration", h.wheel_acceleration),
        ("rail_displacement", h.rail_displacement),
        ("rail_velocity", h.rail_velocity),
        ("rail_acceleration", h.rail_acceleration),
        ("vehicle_displacement", h.vehicle_displacement),
        ("vehicle_velocity", h.vehicle_velocity),
        ("vehicle_acceleration", h.vehicle_acceleration),
        ("section_displacement", h.section_displacement),
        ("section_velocity", h.section_velocity),
        ("section_acceleration", h.section_acceleration),
        ("section_curvature", h.section_curvature),
        ("section_moment", h.section_moment),
        ("field_moment", h.field_moment),
        ("field_time", h.field_time),
        ("field_displacement", h.field_displacement),
        ("field_velocity", h.field_velocity),
        ("min_contact_force", h.min_contact_force),
        ("min_contact_force_time", h.min_contact_force_time),
    ] {
        out.set_item(name, PyArray1::from_vec(py, v))?;
    }
    Ok(out)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<Progress>()?;
    let py = m.py();
    m.add("CoreFailure", py.get_type::<CoreFailure>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("MatrixError", py.get_type::<MatrixError>())?;
    m.add("DivergedError", py.get_type::<DivergedError>())?;
    m.add("NewtonError", py.get_type::<NewtonError>())?;
    Ok(())
}
