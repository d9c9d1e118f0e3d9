//! The coupled train–track time loop.
//!
//! Track (banded, constant matrices) and vehicles (dense blocks, constant matrices) are
//! coupled only through the wheelset contact forces. With the constant effective Newmark
//! matrix `A = K + a0 M + a1 C` factorized once, every step is solved in the space of the
//! `m` unknown contact forces `f` (dynamic parts `R - Q`):
//!
//! * `u = A^{-1}(b + sum_j c_j f_j)` where `c_j` spreads `f_j` onto the rail through the
//!   element shape functions (downward) and onto wheelset `j` (upward);
//! * the contact compression `g = V - W` and its rate are then affine in `f`:
//!   `g = g0 + G f`, `gdot = gd0 + H f`, with the small `m x m` matrices `G`, `H` built from
//!   a few cached columns of `A_track^{-1}` (refreshed only when a wheel enters a new element)
//!   and the vehicle block inverses;
//! * the contact laws close the system `f = F(g, gdot)`; Newton's method solves it (one
//!   iteration is exact for the linear laws), then one more banded solve gives `u`.
//!
//! The rail velocity under a moving wheel includes the convective term
//! `dW/dt = dw/dt + v dw/dx`, so the visco-elastic law gives non-symmetric coupling.

use crate::banded::{matvec2, BandCholesky, SymBand};
use crate::kernels::{matvec2_dia, newmark_update, Diagonals};
use crate::contact::ContactLaw;
use crate::dense;
use crate::newmark::Newmark;
use crate::shape::{hermite, locate, Shape};
use crate::CoreError;

/// The track beam: constant matrices over the free DOFs and the element-to-DOF map.
#[derive(Clone, Debug)]
pub struct Track {
    pub mass: SymBand,
    pub damping: SymBand,
    pub stiffness: SymBand,
    pub element_length: f64,
    pub n_elements: usize,
    /// `4 * n_elements` free-DOF indices of `[w1, w1', w2, w2']`; negative = constrained.
    pub element_dofs: Vec<i64>,
    /// Optional `n_elements * 48` values: each element's stiffness, damping and mass matrices
    /// (4 x 4 row-major, in that order), for bending moments recovered from element
    /// equilibrium at nodes. Empty: no recovered moments.
    pub element_matrices: Vec<f64>,
}

/// All vehicle DOFs: a block-diagonal system, one dense block per vehicle.
#[derive(Clone, Debug, Default)]
pub struct Vehicles {
    /// Sizes of the diagonal blocks, in DOF order.
    pub block_sizes: Vec<usize>,
    /// Concatenated row-major blocks.
    pub mass: Vec<f64>,
    pub damping: Vec<f64>,
    pub stiffness: Vec<f64>,
}

/// One wheelset (or a prescribed moving load when `dof` is `None`).
#[derive(Clone, Copy, Debug)]
pub struct Wheel {
    /// Distance behind the leading wheelset [m].
    pub offset: f64,
    /// Index of the wheelset bounce DOF in the vehicle DOF vector.
    pub dof: Option<usize>,
    /// Static load `Q` the wheelset presses on the rail [N].
    pub static_load: f64,
    pub law: ContactLaw,
}

#[derive(Clone, Debug)]
pub struct Settings {
    pub dt: f64,
    pub beta: f64,
    pub gamma: f64,
    pub n_steps: usize,
    /// Train speed [m/s].
    pub speed: f64,
    /// Position of the leading wheelset at t = 0 [m].
    pub lead_start: f64,
    /// Record histories every `every` steps (step 0 included).
    pub every: usize,
    /// Fixed track sections [m] whose response is recorded.
    pub sections: Vec<f64>,
    /// Record the whole track DOF vector every `field_every` steps (0 = never).
    pub field_every: usize,
    /// Record every vehicle DOF (displacement, velocity, acceleration) at each record.
    pub record_vehicles: bool,
    /// Newton tolerance on the contact-force residual, relative to the largest static load.
    pub newton_tol: f64,
    pub newton_max_iter: usize,
    /// A displacement larger than this [m] anywhere is taken as divergence.
    pub divergence_limit: f64,
    /// Steps done so far, updated every 256 steps, for a progress display in another thread.
    pub progress: Option<std::sync::Arc<std::sync::atomic::AtomicU64>>,
}

/// Initial displacements and velocities (accelerations follow from the equations of motion).
#[derive(Clone, Debug, Default)]
pub struct InitialState {
    pub track_u: Vec<f64>,
    pub track_v: Vec<f64>,
    pub vehicle_u: Vec<f64>,
    pub vehicle_v: Vec<f64>,
}

/// Recorded histories; every 2-D array is time-major (`[record * width + column]`).
#[derive(Clone, Debug, Default)]
pub struct Histories {
    pub n_records: usize,
    pub time: Vec<f64>,
    pub contact_force: Vec<f64>,
    pub wheel_displacement: Vec<f64>,
    pub wheel_velocity: Vec<f64>,
    pub wheel_acceleration: Vec<f64>,
    pub rail_displacement: Vec<f64>,
    pub rail_velocity: Vec<f64>,
    pub rail_acceleration: Vec<f64>,
    pub vehicle_displacement: Vec<f64>,
    pub vehicle_velocity: Vec<f64>,
    pub vehicle_acceleration: Vec<f64>,
    pub section_displacement: Vec<f64>,
    pub section_velocity: Vec<f64>,
    pub section_acceleration: Vec<f64>,
    pub section_curvature: Vec<f64>,
    /// Bending moment at sections on nodes, recovered from element equilibrium (NaN elsewhere
    /// or without element matrices) [N m].
    pub section_moment: Vec<f64>,
    pub n_fields: usize,
    pub field_time: Vec<f64>,
    pub field_displacement: Vec<f64>,
    pub field_velocity: Vec<f64>,
    /// Recovered bending moment at every node (`n_fields * (n_elements + 1)`; empty without
    /// element matrices) [N m].
    pub field_moment: Vec<f64>,
    /// Smallest contact force of each wheel over every step [N] and when it occurred [s].
    pub min_contact_force: Vec<f64>,
    pub min_contact_force_time: Vec<f64>,
    /// Contact-loss events (contact force <= 0), in order of start time.
    pub events: Vec<LossEvent>,
    /// Steps whose contact forces needed the Gauss-Seidel fallback.
    pub fallback_steps: usize,
    /// Newton iterations summed over all steps, and the most in one step.
    pub newton_iterations: usize,
    pub newton_max_iterations: usize,
}

/// One loss of wheel–rail contact: from the first step with `R <= 0` to the first step with
/// `R > 0` again (`ended = false` when the run ended first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossEvent {
    pub wheel: usize,
    pub start_time: f64,
    pub end_time: f64,
    pub start_position: f64,
    pub ended: bool,
}

/// Where a wheel is this step.
#[derive(Clone, Copy, Debug, Default)]
struct Position {
    on_track: bool,
    element: usize,
    xi: f64,
    dofs: [i64; 4],
    shape: Shape,
}

impl Position {
    fn at(x: f64, track: &Track) -> Position {
        match locate(x, track.element_length, track.n_elements) {
            None => Position::default(),
            Some((e, xi)) => {
                let d = &track.element_dofs[4 * e..4 * e + 4];
                let mut shape = hermite(xi, track.element_length);
                let dofs = [d[0], d[1], d[2], d[3]];
                for k in 0..4 {
                    if dofs[k] < 0 {
                        shape.n[k] = 0.0;
                        shape.dn[k] = 0.0;
                        shape.ddn[k] = 0.0;
                    }
                }
                Position { on_track: true, element: e, xi, dofs, shape }
            }
        }
    }

    /// `(N.u, N'.u, N''.u)` for a track DOF vector `u`.
    #[inline]
    fn interpolate(&self, u: &[f64]) -> (f64, f64, f64) {
        if !self.on_track {
            return (0.0, 0.0, 0.0);
        }
        let (mut w, mut dw, mut ddw) = (0.0, 0.0, 0.0);
        for k in 0..4 {
            if self.dofs[k] >= 0 {
                let x = u[self.dofs[k] as usize];
                w += self.shape.n[k] * x;
                dw += self.shape.dn[k] * x;
                ddw += self.shape.ddn[k] * x;
            }
        }
        (w, dw, ddw)
    }

    #[inline]
    fn spread(&self, value: f64, rhs: &mut [f64]) {
        if !self.on_track {
            return;
        }
        for k in 0..4 {
            if self.dofs[k] >= 0 {
                rhs[self.dofs[k] as usize] += self.shape.n[k] * value;
            }
        }
    }
}

/// Block-diagonal vehicle matrices, stored per block.
struct BlockDiag {
    offsets: Vec<usize>,
    sizes: Vec<usize>,
    starts: Vec<usize>,
    data: Vec<f64>,
    block_of: Vec<usize>,
}

impl BlockDiag {
    fn new(sizes: &[usize], data: Vec<f64>) -> Self {
        let mut offsets = Vec::new();
        let mut starts = Vec::new();
        let mut block_of = Vec::new();
        let (mut off, mut start) = (0, 0);
        for (b, &s) in sizes.iter().enumerate() {
            offsets.push(off);
            starts.push(start);
            block_of.extend(std::iter::repeat_n(b, s));
            off += s;
            start += s * s;
        }
        BlockDiag { offsets, sizes: sizes.to_vec(), starts, data, block_of }
    }

    fn map<F: Fn(usize, &[f64]) -> Result<Vec<f64>, CoreError>>(&self, f: F) -> Result<BlockDiag, CoreError> {
        let mut data = Vec::with_capacity(self.data.len());
        for b in 0..self.sizes.len() {
            let s = self.sizes[b];
            data.extend(f(b, &self.data[self.starts[b]..self.starts[b] + s * s])?);
        }
        Ok(BlockDiag { data, ..self.clone_layout() })
    }

    fn clone_layout(&self) -> BlockDiag {
        BlockDiag {
            offsets: self.offsets.clone(),
            sizes: self.sizes.clone(),
            starts: self.starts.clone(),
            data: Vec::new(),
            block_of: self.block_of.clone(),
        }
    }

    #[inline]
    fn get(&self, i: usize, j: usize) -> f64 {
        let b = self.block_of[i];
        if self.block_of[j] != b {
            return 0.0;
        }
        let (o, s) = (self.offsets[b], self.sizes[b]);
        self.data[self.starts[b] + (i - o) * s + (j - o)]
    }

    /// `y = A x` (overwrites y).
    fn matvec(&self, x: &[f64], y: &mut [f64]) {
        for b in 0..self.sizes.len() {
            let (o, s, st) = (self.offsets[b], self.sizes[b], self.starts[b]);
            for i in 0..s {
                let row = &self.data[st + i * s..st + (i + 1) * s];
                y[o + i] = row.iter().zip(&x[o..o + s]).map(|(a, b)| a * b).sum();
            }
        }
    }

    /// `y += A x + B z`.
    fn matvec2_add(&self, x: &[f64], other: &BlockDiag, z: &[f64], y: &mut [f64]) {
        for b in 0..self.sizes.len() {
            let (o, s, st) = (self.offsets[b], self.sizes[b], self.starts[b]);
            for i in 0..s {
                let ra = &self.data[st + i * s..st + (i + 1) * s];
                let rb = &other.data[st + i * s..st + (i + 1) * s];
                let mut acc = 0.0;
                for k in 0..s {
                    acc += ra[k] * x[o + k] + rb[k] * z[o + k];
                }
                y[o + i] += acc;
            }
        }
    }
}

fn check_finite(name: &str, v: &[f64]) -> Result<(), CoreError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(CoreError::input(name, format!("entry {i} is not finite"))),
        None => Ok(()),
    }
}

fn validate(track: &Track, veh: &Vehicles, wheels: &[Wheel], set: &Settings, init: &InitialState) -> Result<(), CoreError> {
    let n_t = track.mass.n;
    if track.damping.n != n_t || track.stiffness.n != n_t || track.damping.p != track.mass.p || track.stiffness.p != track.mass.p {
        return Err(CoreError::input("track matrices", "mass, damping and stiffness must have the same size and bandwidth".into()));
    }
    if track.n_elements == 0 || !(track.element_length > 0.0 && track.element_length.is_finite()) {
        return Err(CoreError::input("element_length", format!("{} with {} elements", track.element_length, track.n_elements)));
    }
    if track.element_dofs.len() != 4 * track.n_elements {
        return Err(CoreError::input("element_dofs", format!("has {} entries, expected {}", track.element_dofs.len(), 4 * track.n_elements)));
    }
    if !track.element_matrices.is_empty() && track.element_matrices.len() != 48 * track.n_elements {
        return Err(CoreError::input("element_matrices", format!("has {} values, expected 0 or 48 * {}", track.element_matrices.len(), track.n_elements)));
    }
    check_finite("element_matrices", &track.element_matrices)?;
    if let Some(d) = track.element_dofs.iter().find(|&&d| d >= n_t as i64) {
        return Err(CoreError::input("element_dofs", format!("index {d} >= number of track DOFs {n_t}")));
    }
    let n_v: usize = veh.block_sizes.iter().sum();
    let n_sq: usize = veh.block_sizes.iter().map(|s| s * s).sum();
    for (name, m) in [("vehicle mass", &veh.mass), ("vehicle damping", &veh.damping), ("vehicle stiffness", &veh.stiffness)] {
        if m.len() != n_sq {
            return Err(CoreError::input(name, format!("has {} values, expected {n_sq}", m.len())));
        }
        check_finite(name, m)?;
    }
    for (j, w) in wheels.iter().enumerate() {
        if let Some(d) = w.dof {
            if d >= n_v {
                return Err(CoreError::input("wheel dof", format!("wheel {j}: DOF {d} >= number of vehicle DOFs {n_v}")));
            }
        }
        if !w.offset.is_finite() || !w.static_load.is_finite() {
            return Err(CoreError::input("wheels", format!("wheel {j}: offset and static load must be finite")));
        }
    }
    if set.every == 0 {
        return Err(CoreError::input("every", "must be at least 1".into()));
    }
    if !set.speed.is_finite() || !set.lead_start.is_finite() {
        return Err(CoreError::input("speed", "speed and start position must be finite".into()));
    }
    for &x in &set.sections {
        if locate(x, track.element_length, track.n_elements).is_none() {
            return Err(CoreError::input("sections", format!("section {x} m is outside the track")));
        }
    }
    for (name, v, n) in [
        ("initial track_u", &init.track_u, n_t),
        ("initial track_v", &init.track_v, n_t),
        ("initial vehicle_u", &init.vehicle_u, n_v),
        ("initial vehicle_v", &init.vehicle_v, n_v),
    ] {
        if !v.is_empty() && v.len() != n {
            return Err(CoreError::input(name, format!("has {} values, expected {n}", v.len())));
        }
        check_finite(name, v)?;
    }
    Ok(())
}

/// Run the coupled simulation.
pub fn simulate(track: &Track, veh: &Vehicles, wheels: &[Wheel], set: &Settings, init: &InitialState) -> Result<Histories, CoreError> {
    validate(track, veh, wheels, set, init)?;
    let nm = Newmark::new(set.dt, set.beta, set.gamma)?;
    let n_t = track.mass.n;
    let n_v: usize = veh.block_sizes.iter().sum();
    let n_w = wheels.len();
    let v = set.speed;

    // constant effective matrices
    let a_track = track.stiffness.add_scaled(nm.a0, &track.mass).add_scaled(nm.a1, &track.damping);
    let chol = BandCholesky::factor(&a_track, "track effective matrix K + a0 M + a1 C")?;
    let m_v = BlockDiag::new(&veh.block_sizes, veh.mass.clone());
    let c_v = BlockDiag::new(&veh.block_sizes, veh.damping.clone());
    let k_v = BlockDiag::new(&veh.block_sizes, veh.stiffness.clone());
    let a_v_inv = k_v.map(|b, kb| {
        let s = veh.block_sizes[b];
        let st = m_v.starts[b];
        let a: Vec<f64> = (0..s * s).map(|i| kb[i] + nm.a0 * m_v.data[st + i] + nm.a1 * c_v.data[st + i]).collect();
        dense::inverse(&a, s, &format!("effective matrix of vehicle block {b}"))
    })?;

    // state
    let zeros_or = |x: &Vec<f64>, n: usize| if x.is_empty() { vec![0.0; n] } else { x.clone() };
    let mut u_t = zeros_or(&init.track_u, n_t);
    let mut v_t = zeros_or(&init.track_v, n_t);
    let mut a_t = vec![0.0; n_t];
    let mut u_v = zeros_or(&init.vehicle_u, n_v);
    let mut v_v = zeros_or(&init.vehicle_v, n_v);
    let mut a_v = vec![0.0; n_v];

    let coupled: Vec<usize> = (0..n_w).filter(|&j| wheels[j].dof.is_some()).collect();
    let m = coupled.len();
    let all_linear = coupled.iter().all(|&j| wheels[j].law.is_linear());
    let q_scale = wheels.iter().map(|w| w.static_load.abs()).fold(1.0, f64::max);

    let mut pos = vec![Position::default(); n_w];
    let place = |t: f64, pos: &mut Vec<Position>| {
        for (j, w) in wheels.iter().enumerate() {
            pos[j] = Position::at(set.lead_start + v * t - w.offset, track);
        }
    };

    // contact force (dynamic part) of each coupled wheel from the current state
    let contact_from_state = |pos: &[Position], u_t: &[f64], v_t: &[f64], u_v: &[f64], v_v: &[f64], j: usize| -> f64 {
        let q = wheels[j].dof.unwrap();
        let (w, dw, _) = pos[j].interpolate(u_t);
        let (wt, _, _) = pos[j].interpolate(v_t);
        wheels[j].law.eval(u_v[q] - w, v_v[q] - wt - v * dw).force
    };

    // initial accelerations from the equations of motion
    place(0.0, &mut pos);
    let mut f = vec![0.0; m];
    {
        let mut rhs_t = vec![0.0; n_t];
        let mut tmp = vec![0.0; n_t];
        matvec2(&track.damping, &v_t, &track.stiffness, &u_t, &mut tmp);
        for i in 0..n_t {
            rhs_t[i] = -tmp[i];
        }
        let mut rhs_v = vec![0.0; n_v];
        let neg_v: Vec<f64> = v_v.iter().map(|x| -x).collect();
        let neg_u: Vec<f64> = u_v.iter().map(|x| -x).collect();
        c_v.matvec2_add(&neg_v, &k_v, &neg_u, &mut rhs_v);
        for (j, w) in wheels.iter().enumerate() {
            pos[j].spread(w.static_load, &mut rhs_t);
        }
        for (i, &j) in coupled.iter().enumerate() {
            f[i] = contact_from_state(&pos, &u_t, &v_t, &u_v, &v_v, j);
            pos[j].spread(f[i], &mut rhs_t);
            rhs_v[wheels[j].dof.unwrap()] -= f[i];
        }
        let m_chol = BandCholesky::factor(&track.mass, "track mass matrix")?;
        m_chol.solve_in_place(&mut rhs_t);
        a_t.copy_from_slice(&rhs_t);
        let m_v_inv = m_v.map(|b, mb| dense::inverse(mb, veh.block_sizes[b], &format!("mass matrix of vehicle block {b}")))?;
        m_v_inv.matvec(&rhs_v, &mut a_v);
    }

    // outputs
    let every = set.every;
    let n_rec = set.n_steps / every + 1;
    let n_sec = set.sections.len();
    let n_vr = if set.record_vehicles { n_v } else { 0 };
    let has_elements = !track.element_matrices.is_empty();
    let n_fields = if set.field_every > 0 { set.n_steps / set.field_every + 1 } else { 0 };
    let mut h = Histories {
        n_records: n_rec,
        time: vec![0.0; n_rec],
        contact_force: vec![0.0; n_rec * n_w],
        wheel_displacement: vec![0.0; n_rec * n_w],
        wheel_velocity: vec![0.0; n_rec * n_w],
        wheel_acceleration: vec![0.0; n_rec * n_w],
        rail_displacement: vec![0.0; n_rec * n_w],
        rail_velocity: vec![0.0; n_rec * n_w],
        rail_acceleration: vec![0.0; n_rec * n_w],
        vehicle_displacement: vec![0.0; n_rec * n_vr],
        vehicle_velocity: vec![0.0; n_rec * n_vr],
        vehicle_acceleration: vec![0.0; n_rec * n_vr],
        section_displacement: vec![0.0; n_rec * n_sec],
        section_velocity: vec![0.0; n_rec * n_sec],
        section_acceleration: vec![0.0; n_rec * n_sec],
        section_curvature: vec![0.0; n_rec * n_sec],
        section_moment: vec![f64::NAN; n_rec * n_sec],
        n_fields,
        field_time: vec![0.0; n_fields],
        field_displacement: vec![0.0; n_fields * n_t],
        field_velocity: vec![0.0; n_fields * n_t],
        field_moment: vec![0.0; if has_elements { n_fields * (track.n_elements + 1) } else { 0 }],
        min_contact_force: wheels.iter().map(|w| w.static_load).collect(),
        min_contact_force_time: vec![0.0; n_w],
        events: Vec::new(),
        fallback_steps: 0,
        newton_iterations: 0,
        newton_max_iterations: 0,
    };
    // a section on an interior node reads its curvature as the mean of the two elements
    // there (w'' of cubic elements jumps at nodes), like the whole-track field output
    let sections: Vec<(Position, Option<Position>, Option<usize>)> = set
        .sections
        .iter()
        .map(|&x| {
            let p = Position::at(x, track);
            let at_node = matches!(locate(x, track.element_length, track.n_elements), Some((e, xi)) if e > 0 && xi < 1e-12);
            let left = if at_node {
                let mut q = Position::at(x, track);
                q.element = p.element - 1;
                let d = &track.element_dofs[4 * q.element..4 * q.element + 4];
                q.dofs = [d[0], d[1], d[2], d[3]];
                q.shape = hermite(1.0, track.element_length);
                for k in 0..4 {
                    if q.dofs[k] < 0 {
                        q.shape.n[k] = 0.0;
                        q.shape.dn[k] = 0.0;
                        q.shape.ddn[k] = 0.0;
                    }
                }
                Some(q)
            } else {
                None
            };
            let node = match locate(x, track.element_length, track.n_elements) {
                Some((e, xi)) if xi < 1e-12 => Some(e),
                Some((e, xi)) if xi > 1.0 - 1e-12 => Some(e + 1),
                _ => None,
            };
            (p, left, node.filter(|_| has_elements))
        })
        .collect();
    let mut f_all = vec![0.0; n_w];
    let record = |h: &mut Histories, r: usize, t: f64, pos: &[Position], f_all: &[f64], u_t: &[f64], v_t: &[f64], a_t: &[f64], u_v: &[f64], v_v: &[f64], a_v: &[f64]| {
        h.time[r] = t;
        for (j, w) in wheels.iter().enumerate() {
            let (ww, dw, ddw) = pos[j].interpolate(u_t);
            let (wt, dwt, _) = pos[j].interpolate(v_t);
            let (wtt, _, _) = pos[j].interpolate(a_t);
            let k = r * n_w + j;
            // the rail under the moving wheel: dW/dt = w_t + v w', d2W/dt2 = w_tt + 2 v w_t' + v^2 w''
            let rail_acc = wtt + 2.0 * v * dwt + v * v * ddw;
            h.contact_force[k] = w.static_load + f_all[j];
            h.rail_displacement[k] = ww;
            h.rail_velocity[k] = wt + v * dw;
            h.rail_acceleration[k] = rail_acc;
            match w.dof {
                Some(q) => {
                    h.wheel_displacement[k] = u_v[q];
                    h.wheel_velocity[k] = v_v[q];
                    h.wheel_acceleration[k] = a_v[q];
                }
                None => {
                    // a prescribed load rides on the rail
                    h.wheel_displacement[k] = ww;
                    h.wheel_velocity[k] = wt + v * dw;
                    h.wheel_acceleration[k] = rail_acc;
                }
            }
        }
        if n_vr > 0 {
            h.vehicle_displacement[r * n_vr..(r + 1) * n_vr].copy_from_slice(u_v);
            h.vehicle_velocity[r * n_vr..(r + 1) * n_vr].copy_from_slice(v_v);
            h.vehicle_acceleration[r * n_vr..(r + 1) * n_vr].copy_from_slice(a_v);
        }
        for (s, (p, left, node)) in sections.iter().enumerate() {
            let (w, _, mut curv) = p.interpolate(u_t);
            if let Some(q) = left {
                curv = 0.5 * (curv + q.interpolate(u_t).2);
            }
            let k = r * n_sec + s;
            if let Some(nd) = node {
                h.section_moment[k] = nodal_moment(track, *nd, u_t, v_t, a_t, wheels, pos, f_all);
            }
            h.section_displacement[k] = w;
            h.section_velocity[k] = p.interpolate(v_t).0;
            h.section_acceleration[k] = p.interpolate(a_t).0;
            h.section_curvature[k] = curv;
        }
    };
    for (i, &j) in coupled.iter().enumerate() {
        f_all[j] = f[i];
    }
    record(&mut h, 0, 0.0, &pos, &f_all, &u_t, &v_t, &a_t, &u_v, &v_v, &a_v);
    let n_nodes_all = track.n_elements + 1;
    let field_moments = |h: &mut Histories, r: usize, pos: &[Position], f_all: &[f64], u_t: &[f64], v_t: &[f64], a_t: &[f64]| {
        if has_elements {
            for nd in 0..n_nodes_all {
                h.field_moment[r * n_nodes_all + nd] = nodal_moment(track, nd, u_t, v_t, a_t, wheels, pos, f_all);
            }
        }
    };
    if n_fields > 0 {
        h.field_displacement[..n_t].copy_from_slice(&u_t);
        h.field_velocity[..n_t].copy_from_slice(&v_t);
        field_moments(&mut h, 0, &pos, &f_all, &u_t, &v_t, &a_t);
    }

    // node-to-DOF map and the cache of inverse columns
    let n_nodes = track.n_elements + 1;
    let mut node_dofs = vec![[-1i64; 2]; n_nodes];
    for e in 0..track.n_elements {
        node_dofs[e] = [track.element_dofs[4 * e], track.element_dofs[4 * e + 1]];
        node_dofs[e + 1] = [track.element_dofs[4 * e + 2], track.element_dofs[4 * e + 3]];
    }
    let mut cache = ColumnCache::new(node_dofs, track.element_length);

    // coupled wheels sorted by offset (front first), their constant vehicle couplings
    let mut coupled = coupled;
    coupled.sort_by(|&a, &b| wheels[a].offset.partial_cmp(&wheels[b].offset).unwrap());
    let mut f = vec![0.0; m];
    for (i, &j) in coupled.iter().enumerate() {
        f[i] = f_all[j];
    }
    let offsets: Vec<f64> = coupled.iter().map(|&j| wheels[j].offset).collect();
    let mut vv = vec![0.0; m * m];
    let mut block_lo = vec![usize::MAX; m];
    let mut block_hi = vec![0usize; m];
    for i in 0..m {
        let qi = wheels[coupled[i]].dof.unwrap();
        for j in 0..m {
            let qj = wheels[coupled[j]].dof.unwrap();
            vv[i * m + j] = a_v_inv.get(qi, qj);
            if a_v_inv.block_of[qi] == a_v_inv.block_of[qj] {
                block_lo[i] = block_lo[i].min(j);
                block_hi[i] = block_hi[i].max(j);
            }
        }
    }
    let fast_path = all_linear;

    // workspaces, allocated once
    let mut hacc_t = vec![0.0; n_t];
    let mut hvel_t = vec![0.0; n_t];
    let mut hacc_v = vec![0.0; n_v];
    let mut hvel_v = vec![0.0; n_v];
    let mut rhs_v = vec![0.0; n_v];
    let mut y_v = vec![0.0; n_v];
    let mut g0 = vec![0.0; m];
    let mut gd0 = vec![0.0; m];
    let mut gm = vec![0.0; m * m];
    let mut hm = vec![0.0; m * m];
    let mut jac = vec![0.0; m * m];
    let mut res = vec![0.0; m];
    let mut piv = vec![0usize; m];
    let mut work = vec![0.0; m];
    let mut j_lo = vec![0usize; m];
    let mut j_hi = vec![0usize; m];
    let mut fill_band = 0usize;
    let mut z_buf = vec![0.0; m * n_t];
    let mut f_trial = vec![0.0; m];
    let mut f_prev = f.clone();
    let mut in_loss = vec![false; m];
    let mut loss_start = vec![(0.0f64, 0.0f64); m];
    for i in 0..m {
        let j = coupled[i];
        let r = wheels[j].static_load + f[i];
        h.min_contact_force[j] = r;
        if r <= 0.0 {
            in_loss[i] = true;
            loss_start[i] = (0.0, set.lead_start - wheels[j].offset);
        }
    }
    let mut z_lo = vec![0usize; m];
    let mut z_len = vec![0usize; m];
    let mass_dia = Diagonals::from_sym(&track.mass);
    let damp_dia = Diagonals::from_sym(&track.damping);
    for i in 0..n_t {
        let (ha, hv) = nm.history(u_t[i], v_t[i], a_t[i]);
        hacc_t[i] = ha;
        hvel_t[i] = hv;
    }

    for step in 1..=set.n_steps {
        let t = step as f64 * nm.dt;
        place(t, &mut pos);
        for &j in &coupled {
            let p = &pos[j];
            if p.on_track {
                cache.ensure(p.element, &chol);
                cache.ensure(p.element + 1, &chol);
            }
        }
        // Newmark history terms (the track's were formed at the end of the previous step)
        for i in 0..n_v {
            let (ha, hv) = nm.history(u_v[i], v_v[i], a_v[i]);
            hacc_v[i] = ha;
            hvel_v[i] = hv;
        }
        // u_t becomes the right-hand side, then y = A^{-1} rhs
        matvec2_dia(&mass_dia, &hacc_t, &damp_dia, &hvel_t, &mut u_t);
        u_t.iter_mut().for_each(|x| *x = -*x);
        for (j, w) in wheels.iter().enumerate() {
            pos[j].spread(w.static_load, &mut u_t);
        }
        rhs_v.iter_mut().for_each(|x| *x = 0.0);
        m_v.matvec2_add(&hacc_v, &c_v, &hvel_v, &mut rhs_v);
        rhs_v.iter_mut().for_each(|x| *x = -*x);
        chol.solve_in_place(&mut u_t);
        a_v_inv.matvec(&rhs_v, &mut y_v);

        // which pairs of wheels interact this step (banded in front-to-back order)
        let reach = cache.radius + 2.0 * track.element_length;
        let mut band = 0usize;
        for i in 0..m {
            let mut lo = i;
            while lo > 0 && (offsets[i] - offsets[lo - 1]).abs() <= reach {
                lo -= 1;
            }
            let mut hi = i;
            while hi + 1 < m && (offsets[hi + 1] - offsets[i]).abs() <= reach {
                hi += 1;
            }
            j_lo[i] = lo.min(block_lo[i]);
            j_hi[i] = hi.max(block_hi[i]);
            band = band.max(i - j_lo[i]).max(j_hi[i] - i);
        }
        fill_band = fill_band.max(band);

        // z_i = A_track^{-1} N_i^T over its support: the rail response to a unit wheel force
        for i in 0..m {
            let p = &pos[coupled[i]];
            z_len[i] = 0;
            if !p.on_track {
                continue;
            }
            let (n0, n1) = (cache.get(p.element), cache.get(p.element + 1));
            let lo = n0.lo.min(n1.lo);
            let hi = (n0.lo + n0.len()).max(n1.lo + n1.len());
            if hi <= lo {
                continue;
            }
            let zi = &mut z_buf[i * n_t..i * n_t + (hi - lo)];
            zi.iter_mut().for_each(|x| *x = 0.0);
            for b in 0..4 {
                let nb = p.shape.n[b];
                let nc = if b < 2 { n0 } else { n1 };
                let colv = &nc.cols[b % 2];
                if nb == 0.0 || colv.is_empty() {
                    continue;
                }
                for (zz, c) in zi[nc.lo - lo..nc.lo - lo + colv.len()].iter_mut().zip(colv) {
                    *zz += nb * c;
                }
            }
            z_lo[i] = lo;
            z_len[i] = hi - lo;
        }

        // contact kinematics, affine in the contact forces
        for i in 0..m {
            let ji = coupled[i];
            let pi = &pos[ji];
            let qi = wheels[ji].dof.unwrap();
            let (wy, dwy, _) = pi.interpolate(&u_t);
            let (whv, _, _) = pi.interpolate(&hvel_t);
            g0[i] = y_v[qi] - wy;
            gd0[i] = nm.a1 * g0[i] + (hvel_v[qi] - whv) - v * dwy;
            for jj in j_lo[i]..=j_hi[i] {
                let (mut x, mut dx) = (0.0, 0.0);
                if pi.on_track && z_len[jj] > 0 {
                    let (lo, len) = (z_lo[jj], z_len[jj]);
                    let zj = &z_buf[jj * n_t..jj * n_t + len];
                    for a in 0..4 {
                        let d = pi.dofs[a];
                        if d < 0 {
                            continue;
                        }
                        let r = d as usize;
                        if r >= lo && r < lo + len {
                            let val = zj[r - lo];
                            x += pi.shape.n[a] * val;
                            dx += pi.shape.dn[a] * val;
                        }
                    }
                }
                let gij = -x - vv[i * m + jj];
                gm[i * m + jj] = gij;
                hm[i * m + jj] = nm.a1 * gij - v * dx;
            }
        }

        // Newton iteration on the contact forces (one exact step for the linear laws), from a
        // linear extrapolation of the last two steps' forces
        if !fast_path {
            for i in 0..m {
                let pred = 2.0 * f[i] - f_prev[i];
                f_prev[i] = f[i];
                f[i] = pred;
            }
        }
        let mut iters = 0;
        let mut stalled = false;
        let system = ContactSystem { m, j_lo: &j_lo, j_hi: &j_hi, gm: &gm, hm: &hm, g0: &g0, gd0: &gd0, coupled: &coupled, wheels };
        let mut res_max = system.newton(&f, fill_band, &mut res, &mut jac);
        loop {
            if !fast_path && res_max <= set.newton_tol * q_scale {
                break;
            }
            if iters >= set.newton_max_iter || stalled {
                // Newton stalls where a law is discontinuous (a damped linear spring landing)
                // or cycles between lift-off states: fall back to safeguarded Gauss-Seidel,
                // which brackets each wheel's force (its residual increases with its force).
                let tol_f = set.newton_tol * q_scale;
                match system.gauss_seidel(&mut f, tol_f) {
                    Ok(sweeps) => {
                        iters += sweeps;
                        h.fallback_steps += 1;
                        break;
                    }
                    Err(_) => {
                        let worst = (0..m).max_by(|&a, &b| res[a].abs().partial_cmp(&res[b].abs()).unwrap()).unwrap_or(0);
                        return Err(CoreError::NewtonFailed { step, time: t, wheel: coupled.get(worst).copied().unwrap_or(0), residual: res_max });
                    }
                }
            }
            iters += 1;
            if m > 0 && !banded_lu_solve(&mut jac, m, band, &mut res) {
                // a small pivot: rebuild the whole Jacobian and factor it with pivoting
                system.newton(&f, m, &mut res, &mut jac);
                if let Err(row) = dense::lu_factor(&mut jac, m, &mut piv) {
                    return Err(CoreError::Diverged { step, time: t, reason: format!("the contact Jacobian is singular at wheelset {}", coupled[row] + 1) });
                }
                dense::lu_solve(&jac, m, &piv, &mut res, &mut work);
            }
            if fast_path {
                for i in 0..m {
                    f[i] += res[i];
                }
                break;
            }
            // backtracking line search on the largest residual (the laws are only piecewise
            // smooth at lift-off and landing)
            let mut alpha = 1.0;
            let trial = loop {
                for i in 0..m {
                    f_trial[i] = f[i] + alpha * res[i];
                }
                let trial = system.residual_max(&f_trial);
                if trial < res_max || alpha < 1.0 / 64.0 {
                    break trial;
                }
                alpha *= 0.5;
            };
            stalled = trial >= res_max;
            if !stalled {
                f.copy_from_slice(&f_trial);
            }
            if trial <= set.newton_tol * q_scale {
                break;
            }
            res_max = system.newton(&f, fill_band, &mut res, &mut jac);
        }
        h.newton_iterations += iters;
        h.newton_max_iterations = h.newton_max_iterations.max(iters);

        // final displacements: u = y + sum_j f_j A^{-1} c_j
        for i in 0..m {
            let j = coupled[i];
            if !f[i].is_finite() || f[i].abs() > 1e6 * q_scale {
                return Err(CoreError::Diverged { step, time: t, reason: format!("the contact force of wheelset {} reached {:.4e} N", j + 1, f[i] + wheels[j].static_load) });
            }
            rhs_v[wheels[j].dof.unwrap()] -= f[i];
            let (lo, len) = (z_lo[i], z_len[i]);
            let fi = f[i];
            for (u, zz) in u_t[lo..lo + len].iter_mut().zip(&z_buf[i * n_t..i * n_t + len]) {
                *u += fi * zz;
            }
        }
        // contact-loss events (R <= 0) and the smallest contact force, at every step
        for i in 0..m {
            let j = coupled[i];
            let r = wheels[j].static_load + f[i];
            if r < h.min_contact_force[j] {
                h.min_contact_force[j] = r;
                h.min_contact_force_time[j] = t;
            }
            if r <= 0.0 && !in_loss[i] {
                in_loss[i] = true;
                loss_start[i] = (t, set.lead_start + v * t - wheels[j].offset);
            } else if r > 0.0 && in_loss[i] {
                in_loss[i] = false;
                h.events.push(LossEvent { wheel: j, start_time: loss_start[i].0, end_time: t, start_position: loss_start[i].1, ended: true });
            }
        }
        a_v_inv.matvec(&rhs_v, &mut u_v);
        // new track velocities and accelerations; hacc_t, hvel_t become the next step's history
        newmark_update(&nm, &u_t, &mut v_t, &mut a_t, &mut hacc_t, &mut hvel_t);
        for i in 0..n_v {
            a_v[i] = nm.a0 * u_v[i] + hacc_v[i];
            v_v[i] = nm.a1 * u_v[i] + hvel_v[i];
        }
        if step % 64 == 0 || step == set.n_steps {
            let worst = u_t.iter().chain(u_v.iter()).fold(0.0f64, |acc, x| if x.is_finite() { acc.max(x.abs()) } else { f64::INFINITY });
            if !(worst <= set.divergence_limit) {
                return Err(CoreError::Diverged { step, time: t, reason: format!("a displacement reached {worst:e} m (limit {:e} m)", set.divergence_limit) });
            }
        }
        if step % 256 == 0 {
            if let Some(p) = &set.progress {
                p.store(step as u64, std::sync::atomic::Ordering::Relaxed);
            }
        }
        if step % every == 0 {
            for (i, &j) in coupled.iter().enumerate() {
                f_all[j] = f[i];
            }
            record(&mut h, step / every, t, &pos, &f_all, &u_t, &v_t, &a_t, &u_v, &v_v, &a_v);
        }
        if set.field_every > 0 && step % set.field_every == 0 {
            let r = step / set.field_every;
            for (i, &j) in coupled.iter().enumerate() {
                f_all[j] = f[i];
            }
            h.field_time[r] = t;
            h.field_displacement[r * n_t..(r + 1) * n_t].copy_from_slice(&u_t);
            h.field_velocity[r * n_t..(r + 1) * n_t].copy_from_slice(&v_t);
            field_moments(&mut h, r, &pos, &f_all, &u_t, &v_t, &a_t);
        }
    }
    if let Some(p) = &set.progress {
        p.store(set.n_steps as u64, std::sync::atomic::Ordering::Relaxed);
    }
    let t_end = set.n_steps as f64 * nm.dt;
    for i in 0..m {
        if in_loss[i] {
            let j = coupled[i];
            h.events.push(LossEvent { wheel: j, start_time: loss_start[i].0, end_time: t_end, start_position: loss_start[i].1, ended: false });
        }
    }
    h.events.sort_by(|a, b| a.start_time.partial_cmp(&b.start_time).unwrap().then(a.wheel.cmp(&b.wheel)));
    Ok(h)
}

/// Bending moment (sagging positive) at `node` from the equilibrium of one adjacent element:
/// the end forces `K_e u_e + C_e v_e + M_e a_e - (wheel forces on the element)` are what the
/// rest of the beam applies to it, and the rotation component at an element's left end is the
/// moment there (minus it at a right end). Both neighbours give the same value (their sum is
/// the assembled equation of the node's rotation); at a clamped end it is the reaction.
/// This converges much faster than `-EJ w''` of the cubic elements.
#[allow(clippy::too_many_arguments)]
fn nodal_moment(track: &Track, node: usize, u: &[f64], v: &[f64], a: &[f64], wheels: &[Wheel], pos: &[Position], f_all: &[f64]) -> f64 {
    let n_el = track.n_elements;
    let (e, row, sign) = if node < n_el { (node, 1, 1.0) } else { (n_el - 1, 3, -1.0) };
    let mats = &track.element_matrices[e * 48..(e + 1) * 48];
    let dofs = &track.element_dofs[4 * e..4 * e + 4];
    let mut f = 0.0;
    for b in 0..4 {
        if dofs[b] < 0 {
            continue;
        }
        let d = dofs[b] as usize;
        f += mats[row * 4 + b] * u[d] + mats[16 + row * 4 + b] * v[d] + mats[32 + row * 4 + b] * a[d];
    }
    for (j, w) in wheels.iter().enumerate() {
        let p = &pos[j];
        if p.on_track && p.element == e {
            // the full shape function: at a clamped end the load's moment is a reaction too
            let n = hermite(p.xi, track.element_length).n[row];
            f -= n * (w.static_load + f_all[j]);
        }
    }
    sign * f
}

/// The contact-force system of one step: `g = g0 + G f`, `gdot = gd0 + H f` over the coupled
/// wheels (rows banded in `j_lo..=j_hi`), closed by each wheel's contact law `f = F(g, gdot)`.
struct ContactSystem<'a> {
    m: usize,
    j_lo: &'a [usize],
    j_hi: &'a [usize],
    gm: &'a [f64],
    hm: &'a [f64],
    g0: &'a [f64],
    gd0: &'a [f64],
    coupled: &'a [usize],
    wheels: &'a [Wheel],
}

impl ContactSystem<'_> {
    /// Compression increment and rate of wheel `i` for the forces `f`, leaving out wheel
    /// `skip`'s own contribution when given.
    #[inline]
    fn kinematics(&self, i: usize, f: &[f64], skip: Option<usize>) -> (f64, f64) {
        let m = self.m;
        let (mut g, mut gd) = (self.g0[i], self.gd0[i]);
        for jj in self.j_lo[i]..=self.j_hi[i] {
            if Some(jj) != skip {
                g += self.gm[i * m + jj] * f[jj];
                gd += self.hm[i * m + jj] * f[jj];
            }
        }
        (g, gd)
    }

    #[inline]
    fn law(&self, i: usize) -> ContactLaw {
        self.wheels[self.coupled[i]].law
    }

    /// Newton residual `-(f - F)` and Jacobian `I - F_g G - F_gd H` at `f`; returns the largest
    /// residual. Each row is cleared over `clear` entries on both sides of the diagonal.
    fn newton(&self, f: &[f64], clear: usize, res: &mut [f64], jac: &mut [f64]) -> f64 {
        let m = self.m;
        let mut res_max: f64 = 0.0;
        for i in 0..m {
            let row_lo = i.saturating_sub(clear);
            let row_hi = (i + clear).min(m - 1);
            jac[i * m + row_lo..=i * m + row_hi].iter_mut().for_each(|x| *x = 0.0);
            let (g, gd) = self.kinematics(i, f, None);
            let e = self.law(i).eval(g, gd);
            res[i] = -(f[i] - e.force);
            res_max = res_max.max(res[i].abs());
            for jj in self.j_lo[i]..=self.j_hi[i] {
                jac[i * m + jj] = -e.d_force_d_compression * self.gm[i * m + jj] - e.d_force_d_rate * self.hm[i * m + jj];
            }
            jac[i * m + i] += 1.0;
        }
        res_max
    }

    /// Largest residual `|f - F(g, gdot)|` at `f`.
    fn residual_max(&self, f: &[f64]) -> f64 {
        (0..self.m).fold(0.0f64, |worst, i| {
            let (g, gd) = self.kinematics(i, f, None);
            worst.max((f[i] - self.law(i).eval(g, gd).force).abs())
        })
    }

    /// Nonlinear Gauss-Seidel over the wheels: each wheel's force solves its own equation with
    /// the others fixed, by Newton steps kept inside a bracket (bisection when a step leaves
    /// it). A wheel's residual `f - F` increases with its own force (more force compresses the
    /// contact less), so the bracket holds a root, or the point where a discontinuous law jumps
    /// across zero. Returns the number of sweeps.
    fn gauss_seidel(&self, f: &mut [f64], tol: f64) -> Result<usize, ()> {
        let m = self.m;
        for sweep in 1..=500 {
            let mut change: f64 = 0.0;
            for i in 0..m {
                let law = self.law(i);
                let q = self.wheels[self.coupled[i]].static_load;
                let (g_rest, gd_rest) = self.kinematics(i, f, Some(i));
                let (gii, hii) = (self.gm[i * m + i], self.hm[i * m + i]);
                let r = |x: f64| {
                    let e = law.eval(g_rest + gii * x, gd_rest + hii * x);
                    (x - e.force, 1.0 - e.d_force_d_compression * gii - e.d_force_d_rate * hii)
                };
                // R >= 0 for one-sided laws: f >= -Q; two-sided laws may need tension, so expand
                let mut lo = -q;
                let mut r_lo = r(lo).0;
                let mut down = 0;
                while r_lo > 0.0 && down < 60 {
                    lo -= q.max(1.0) * f64::powi(2.0, down);
                    r_lo = r(lo).0;
                    down += 1;
                }
                let mut hi = lo.max(lo - r_lo);
                let mut r_hi = r(hi).0;
                let mut expand = 0;
                while r_hi < 0.0 && expand < 60 {
                    hi += (hi - lo).max(q);
                    r_hi = r(hi).0;
                    expand += 1;
                }
                if r_lo > 0.0 || r_hi < 0.0 {
                    return Err(());
                }
                let mut x = f[i].clamp(lo, hi);
                for _ in 0..200 {
                    let (rx, dr) = r(x);
                    if rx.abs() <= tol {
                        break;
                    }
                    if rx < 0.0 {
                        lo = x;
                    } else {
                        hi = x;
                    }
                    if hi - lo <= tol {
                        x = 0.5 * (lo + hi);
                        break;
                    }
                    let newton = x - rx / dr;
                    x = if dr > 0.0 && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
                }
                change = change.max((x - f[i]).abs());
                f[i] = x;
            }
            if change <= tol {
                return Ok(sweep);
            }
        }
        Err(())
    }
}

/// Columns of `A_track^{-1}` at the two DOFs of one node, truncated to their support: entries
/// below `COLUMN_TOLERANCE` times the column's largest are dropped (they would change the
/// results below round-off).
struct NodeColumns {
    lo: usize,
    cols: [Vec<f64>; 2],
}

impl NodeColumns {
    fn len(&self) -> usize {
        self.cols[0].len().max(self.cols[1].len())
    }
}

const COLUMN_TOLERANCE: f64 = 1e-18;

/// Lazily computed inverse columns of every node a wheel has touched.
struct ColumnCache {
    nodes: Vec<Option<NodeColumns>>,
    node_dofs: Vec<[i64; 2]>,
    node_of_dof: Vec<usize>,
    element_length: f64,
    /// Largest support half-width over the cached nodes [m].
    radius: f64,
    work: [Vec<f64>; 2],
}

impl ColumnCache {
    fn new(node_dofs: Vec<[i64; 2]>, element_length: f64) -> Self {
        let n_dof = node_dofs.iter().flat_map(|d| d.iter()).filter(|&&d| d >= 0).count();
        let mut node_of_dof = vec![0; n_dof];
        for (k, d) in node_dofs.iter().enumerate() {
            for &x in d {
                if x >= 0 {
                    node_of_dof[x as usize] = k;
                }
            }
        }
        ColumnCache {
            nodes: (0..node_dofs.len()).map(|_| None).collect(),
            node_dofs,
            node_of_dof,
            element_length,
            radius: 0.0,
            work: [vec![0.0; n_dof], vec![0.0; n_dof]],
        }
    }

    /// Compute and store the node's columns the first time a wheel needs them (the only
    /// allocation of the time loop: once per node and run).
    fn ensure(&mut self, node: usize, chol: &BandCholesky) {
        if self.nodes[node].is_some() {
            return;
        }
        let n = self.work[0].len();
        let mut lo = n;
        let mut hi = 0;
        let mut present = [false; 2];
        for c in 0..2 {
            let d = self.node_dofs[node][c];
            if d < 0 {
                continue;
            }
            let work = &mut self.work[c];
            work.iter_mut().for_each(|x| *x = 0.0);
            work[d as usize] = 1.0;
            chol.solve_in_place(work);
            let peak = work.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let cut = COLUMN_TOLERANCE * peak;
            let first = work.iter().position(|x| x.abs() > cut).unwrap_or(d as usize);
            let last = work.iter().rposition(|x| x.abs() > cut).unwrap_or(d as usize);
            lo = lo.min(first);
            hi = hi.max(last + 1);
            present[c] = true;
        }
        if lo >= hi {
            self.nodes[node] = Some(NodeColumns { lo: 0, cols: [Vec::new(), Vec::new()] });
            return;
        }
        let cols = [0, 1].map(|c| if present[c] { self.work[c][lo..hi].to_vec() } else { Vec::new() });
        let x_node = node as f64 * self.element_length;
        let x_lo = self.node_of_dof[lo] as f64 * self.element_length;
        let x_hi = self.node_of_dof[hi - 1] as f64 * self.element_length;
        self.radius = self.radius.max(x_node - x_lo).max(x_hi - x_node);
        self.nodes[node] = Some(NodeColumns { lo, cols });
    }

    #[inline]
    fn get(&self, node: usize) -> &NodeColumns {
        self.nodes[node].as_ref().expect("node columns are computed before use")
    }
}

/// LU without pivoting restricted to a band of half-width `band`, then solve in place.
/// Returns false (leaving `a` partly factored) when a pivot is too small to trust.
fn banded_lu_solve(a: &mut [f64], m: usize, band: usize, b: &mut [f64]) -> bool {
    for k in 0..m {
        let hi = (k + band).min(m - 1);
        let piv = a[k * m + k];
        let scale = (k..=hi).fold(0.0f64, |s, j| s.max(a[k * m + j].abs()));
        if !(piv.abs() > 1e-10 * scale) {
            return false;
        }
        let inv = 1.0 / piv;
        for i in k + 1..=hi {
            let l = a[i * m + k] * inv;
            if l == 0.0 {
                continue;
            }
            a[i * m + k] = l;
            for j in k + 1..=hi {
                a[i * m + j] -= l * a[k * m + j];
            }
        }
    }
    for i in 0..m {
        let lo = i.saturating_sub(band);
        let mut s = b[i];
        for j in lo..i {
            s -= a[i * m + j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..m).rev() {
        let hi = (i + band).min(m - 1);
        let mut s = b[i];
        for j in i + 1..=hi {
            s -= a[i * m + j] * b[j];
        }
        b[i] = s / a[i * m + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4-element clamped beam (6 free DOFs) with a 1-DOF mass riding on a visco-elastic
    /// contact spring, written out as one dense coupled system per step.
    fn tiny_problem() -> (Track, Vehicles, Vec<Wheel>, Settings) {
        let (n_el, l, ej, m, k, c) = (4usize, 0.5f64, 1.0e5, 50.0, 1.0e6, 2.0e3);
        let n_nodes = n_el + 1;
        let mut dof = vec![[-1i64; 2]; n_nodes];
        let mut next = 0;
        for (i, d) in dof.iter_mut().enumerate().take(n_nodes - 1).skip(1) {
            let _ = i;
            *d = [next, next + 1];
            next += 2;
        }
        let n = next as usize;
        let p = 3;
        let kb = |a: usize, b: usize| -> f64 {
            let km = [[12.0, 6.0 * l, -12.0, 6.0 * l], [6.0 * l, 4.0 * l * l, -6.0 * l, 2.0 * l * l], [-12.0, -6.0 * l, 12.0, -6.0 * l], [6.0 * l, 2.0 * l * l, -6.0 * l, 4.0 * l * l]];
            ej / (l * l * l) * km[a][b]
        };
        let mm = |a: usize, b: usize| -> f64 {
            let mm = [[156.0, 22.0 * l, 54.0, -13.0 * l], [22.0 * l, 4.0 * l * l, 13.0 * l, -3.0 * l * l], [54.0, 13.0 * l, 156.0, -22.0 * l], [-13.0 * l, -3.0 * l * l, -22.0 * l, 4.0 * l * l]];
            l / 420.0 * mm[a][b]
        };
        let (mut mass, mut damp, mut stiff) = (SymBand::zeros(n, p), SymBand::zeros(n, p), SymBand::zeros(n, p));
        let mut element_dofs = Vec::new();
        for e in 0..n_el {
            let d = [dof[e][0], dof[e][1], dof[e + 1][0], dof[e + 1][1]];
            element_dofs.extend_from_slice(&d);
            for a in 0..4 {
                for b in 0..4 {
                    if d[a] < 0 || d[b] < 0 || d[b] > d[a] {
                        continue;
                    }
                    let (i, j) = (d[a] as usize, d[b] as usize);
                    let slot = i * (p + 1) + (j + p - i);
                    mass.data[slot] += m * mm(a, b);
                    damp.data[slot] += c * mm(a, b);
                    stiff.data[slot] += kb(a, b) + k * mm(a, b);
                }
            }
        }
        let track = Track { mass, damping: damp, stiffness: stiff, element_length: l, n_elements: n_el, element_dofs, element_matrices: Vec::new() };
        let vehicles = Vehicles { block_sizes: vec![1], mass: vec![30.0], damping: vec![0.0], stiffness: vec![0.0] };
        let wheels = vec![Wheel { offset: 0.0, dof: Some(0), static_load: 3000.0, law: ContactLaw::Linear { stiffness: 2.0e7, damping: 5.0e2, static_load: 3000.0, one_sided: false } }];
        let settings = Settings {
            dt: 2e-4,
            beta: 0.25,
            gamma: 0.5,
            n_steps: 120,
            speed: 15.0,
            lead_start: -0.1,
            every: 1,
            sections: vec![0.75],
            field_every: 0,
            record_vehicles: true,
            newton_tol: 1e-12,
            newton_max_iter: 10,
            divergence_limit: 1.0,
            progress: None,
        };
        (track, vehicles, wheels, settings)
    }

    #[test]
    fn one_step_update_matches_the_dense_coupled_system() {
        let (track, veh, wheels, set) = tiny_problem();
        let out = simulate(&track, &veh, &wheels, &set, &InitialState::default()).unwrap();
        // dense reference: unknowns [track DOFs..., wheel]
        let nt = track.mass.n;
        let n = nt + 1;
        let nm = Newmark::new(set.dt, set.beta, set.gamma).unwrap();
        let (k_c, d_c) = (2.0e7, 5.0e2);
        let (mut u, mut ud, mut udd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for step in 1..=set.n_steps {
            let t = step as f64 * set.dt;
            let s = set.lead_start + set.speed * t;
            let mut nv = vec![0.0; n];
            let mut dnv = vec![0.0; n];
            if let Some((e, xi)) = locate(s, track.element_length, track.n_elements) {
                let sh = hermite(xi, track.element_length);
                for a in 0..4 {
                    let d = track.element_dofs[4 * e + a];
                    if d >= 0 {
                        nv[d as usize] += sh.n[a];
                        dnv[d as usize] += sh.dn[a];
                    }
                }
            }
            let mut mm = vec![0.0; n * n];
            let mut cc = vec![0.0; n * n];
            let mut kk = vec![0.0; n * n];
            for i in 0..nt {
                for j in 0..nt {
                    mm[i * n + j] = track.mass.get(i, j);
                    cc[i * n + j] = track.damping.get(i, j);
                    kk[i * n + j] = track.stiffness.get(i, j);
                }
            }
            mm[n * n - 1] = 30.0;
            // contact: R - Q = k (V - N.w) + d (V' - N.w' - v N'.w); rail +R N, wheel -(R - Q)
            let mut g = vec![0.0; n];
            for i in 0..nt {
                g[i] = -nv[i];
            }
            g[nt] = 1.0;
            let mut side = vec![0.0; n];
            for i in 0..nt {
                side[i] = -nv[i];
            }
            side[nt] = 1.0;
            for a in 0..n {
                for b in 0..n {
                    kk[a * n + b] += side[a] * (k_c * g[b] - d_c * set.speed * if b < nt { dnv[b] } else { 0.0 });
                    cc[a * n + b] += side[a] * d_c * g[b];
                }
            }
            let mut rhs = vec![0.0; n];
            for a in 0..n {
                rhs[a] = 3000.0 * nv[a];
                for b in 0..n {
                    rhs[a] += mm[a * n + b] * (nm.a0 * u[b] + nm.a2 * ud[b] + nm.a3 * udd[b]) + cc[a * n + b] * (nm.a1 * u[b] + nm.a4 * ud[b] + nm.a5 * udd[b]);
                }
            }
            let mut a_eff: Vec<f64> = (0..n * n).map(|i| kk[i] + nm.a0 * mm[i] + nm.a1 * cc[i]).collect();
            let mut piv = vec![0; n];
            let mut work = vec![0.0; n];
            dense::lu_factor(&mut a_eff, n, &mut piv).unwrap();
            dense::lu_solve(&a_eff, n, &piv, &mut rhs, &mut work);
            for i in 0..n {
                let a_new = nm.a0 * (rhs[i] - u[i]) - nm.a2 * ud[i] - nm.a3 * udd[i];
                ud[i] += set.dt * ((1.0 - set.gamma) * udd[i] + set.gamma * a_new);
                udd[i] = a_new;
                u[i] = rhs[i];
            }
            let w: f64 = (0..nt).map(|i| nv[i] * u[i]).sum();
            let wd: f64 = (0..nt).map(|i| nv[i] * ud[i] + set.speed * dnv[i] * u[i]).sum();
            let force = 3000.0 + k_c * (u[nt] - w) + d_c * (ud[nt] - wd);
            let scale = 3000.0;
            assert!((out.contact_force[step] - force).abs() < 1e-9 * scale, "step {step}: {} vs {force}", out.contact_force[step]);
            assert!((out.wheel_displacement[step] - u[nt]).abs() < 1e-9 * u[nt].abs().max(1e-9));
            assert!((out.rail_displacement[step] - w).abs() <= 1e-9 * w.abs().max(1e-12));
        }
        assert!(out.contact_force.iter().any(|&f| (f - 3000.0).abs() > 30.0), "the run must be dynamic");
    }

    #[test]
    fn bad_inputs_are_rejected_with_the_argument_name() {
        let (track, veh, wheels, mut set) = tiny_problem();
        set.sections = vec![5.0];
        match simulate(&track, &veh, &wheels, &set, &InitialState::default()) {
            Err(CoreError::Input { name, .. }) => assert_eq!(name, "sections"),
            other => panic!("{other:?}"),
        }
        let (track, veh, mut wheels, set) = tiny_problem();
        wheels[0].dof = Some(3);
        assert!(matches!(simulate(&track, &veh, &wheels, &set, &InitialState::default()), Err(CoreError::Input { .. })));
    }
}
