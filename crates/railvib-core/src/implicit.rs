//! The implicit stepper of the α family (Newmark, HHT-α, generalized-α).
//!
//! Track (banded, constant matrices) and vehicles (dense blocks) are coupled only through the
//! wheelset contact forces. With the constant effective matrix `A = K + c_m M + a1 C`
//! factorized once, every step is solved in the space of the `m` unknown dynamic contact
//! forces `f`:
//!
//! * `u = A^{-1}(b + sum_j c_j f_j)` where `c_j` spreads `f_j` onto the rail (downward) and
//!   onto wheelset `j` (upward); the rail part of `A^{-1} c_j` is `A^{-1} N_j^T`, a combination
//!   of the cached, support-truncated inverse columns of the DOFs the wheel acts on;
//! * the contact compressions and rates are then affine in `f` (`g = g0 + G f`,
//!   `gdot = gd0 + H f`) and the laws close the system ([`crate::contact_solve`]);
//! * one more pass gives `u`, then the Newmark relations give `v` and `a`.
//!
//! The rail velocity under a moving wheel includes the convective term `v dw/dx`, so the
//! visco-elastic law gives non-symmetric coupling.
//!
//! The one-sided sleeper–ballast contacts of hanging sleepers are unknowns of the same system
//! (after the wheels): a force `F` pushes the sleeper up and the ballast down (`-Dᵀ F`, with
//! `delta = D u - gap` the contact's compression), so the factorized matrix stays constant.

use crate::banded::BandCholesky;
use crate::columns::ColumnCache;
use crate::contact::ContactLaw;
use crate::contact_solve::{banded_lu_solve, ContactSystem};
use crate::dense;
use crate::integrator::AlphaSet;
use crate::kernels::{alpha_history, alpha_update, axpy, matvec2_dia, matvec_add_dia, newmark_history, Diagonals};
use crate::problem::Problem;
use crate::state::State;
use crate::stepper::{StepReport, Stepper};
use crate::track::{RailPoint, MAX_POINT_DOFS};
use crate::vehicles::{BlockDiag, Sparse};
use crate::CoreError;

pub struct ImplicitStepper<'a> {
    problem: &'a Problem,
    set: AlphaSet,
    chol: BandCholesky,
    /// The track's and vehicles' matrices negated (the right-hand side is `-(M h_a + C h_v)`,
    /// formed in one pass); `-K` only for members with `α_f > 0` (the `K u_n` history).
    neg_mass: Diagonals,
    neg_damping: Diagonals,
    neg_stiffness: Option<Diagonals>,
    neg_m_v: Sparse,
    neg_c_v: Sparse,
    neg_k_v: Sparse,
    a_v_inv: BlockDiag,
    /// Per coupled wheel (by wheel index), its vehicle block's first DOF and the column
    /// `A_v^{-1} e_q` over that block, contiguous.
    wheel_columns: Vec<(usize, Vec<f64>)>,
    /// Coupled wheels, front first, and their offsets.
    coupled: Vec<usize>,
    offsets: Vec<f64>,
    /// Hanging supports (rows after the wheels), their compression operators, and every
    /// row's law and static load.
    hang: Vec<usize>,
    hang_points: Vec<RailPoint>,
    laws: Vec<ContactLaw>,
    loads: Vec<f64>,
    /// Vehicle coupling of the contact forces: `(A_v^{-1})[q_i, q_j]`.
    vv: Vec<f64>,
    block_lo: Vec<usize>,
    block_hi: Vec<usize>,
    cache: ColumnCache,
    q_scale: f64,
    w: Work,
}

/// Workspaces, allocated once.
struct Work {
    ha_t: Vec<f64>,
    hv_t: Vec<f64>,
    hm_t: Vec<f64>,
    hc_t: Vec<f64>,
    hk_t: Vec<f64>,
    y_t: Vec<f64>,
    ha_v: Vec<f64>,
    hv_v: Vec<f64>,
    hm_v: Vec<f64>,
    hc_v: Vec<f64>,
    hk_v: Vec<f64>,
    rhs_v: Vec<f64>,
    y_v: Vec<f64>,
    points: Vec<RailPoint>,
    points_prev: Vec<RailPoint>,
    g0: Vec<f64>,
    gd0: Vec<f64>,
    gm: Vec<f64>,
    hm: Vec<f64>,
    jac: Vec<f64>,
    res: Vec<f64>,
    piv: Vec<usize>,
    lu_work: Vec<f64>,
    j_lo: Vec<usize>,
    j_hi: Vec<usize>,
    /// Half-bandwidth of this step's contact system, and the largest so far (rows are cleared
    /// over the latter).
    band: usize,
    fill_band: usize,
    /// Per unknown, the DOFs its point acts on and a count of their changes; per pair
    /// `i * m + j` (`j >= i`), the block `A^-1[dofs_i k, dofs_j l]` (row-major, zero beyond
    /// the points' DOFs and outside the columns' supports) and the counts it was taken at: a
    /// block is gathered from the cached columns again only when a point has moved on to
    /// other DOFs (a wheel crosses an element in tens of steps).
    point_dofs: Vec<(usize, [usize; MAX_POINT_DOFS])>,
    point_version: Vec<u32>,
    /// Per coupled wheel, this step's profile `(r, dr/dx)` under it.
    profile: Vec<(f64, f64)>,
    pair_block: Vec<[f64; MAX_POINT_DOFS * MAX_POINT_DOFS]>,
    pair_version: Vec<(u32, u32)>,

    f: Vec<f64>,
    f_prev: Vec<f64>,
    f_trial: Vec<f64>,
}

impl<'a> ImplicitStepper<'a> {
    pub fn new(problem: &'a Problem, set: &AlphaSet) -> Result<Self, CoreError> {
        let t = problem.track.as_ref();
        let (cm, cc) = (set.mass_coefficient(), set.damping_coefficient());
        let a_track = t.stiffness().add_scaled(cm, t.mass()).add_scaled(cc, t.damping());
        let chol = BandCholesky::factor(&a_track, "track effective matrix K + c_m M + a1 C")?;
        let veh = &problem.vehicles;
        let a_v_inv = veh.effective_inverse(cm, cc)?;
        let coupled = problem.coupled_wheels();
        let hang: Vec<usize> = t.hanging().to_vec();
        let hang_points: Vec<RailPoint> = hang.iter().map(|&i| t.supports()[i].contact_point()).collect();
        let mut laws: Vec<ContactLaw> = coupled.iter().map(|&j| problem.wheels[j].law).collect();
        laws.extend(hang.iter().map(|&i| t.supports()[i].contact_law().expect("a hanging support has a one-sided law")));
        let mut loads: Vec<f64> = coupled.iter().map(|&j| problem.wheels[j].static_load).collect();
        loads.resize(laws.len(), 0.0);
        // the wheels' vehicle coupling (the first m rows of the contact system)
        let m = coupled.len();
        let offsets: Vec<f64> = coupled.iter().map(|&j| problem.wheels[j].offset).collect();
        let mut vv = vec![0.0; m * m];
        let mut block_lo = vec![usize::MAX; m];
        let mut block_hi = vec![0usize; m];
        for i in 0..m {
            let qi = problem.wheels[coupled[i]].dof.unwrap();
            for j in 0..m {
                let qj = problem.wheels[coupled[j]].dof.unwrap();
                vv[i * m + j] = a_v_inv.get(qi, qj);
                if a_v_inv.block_of[qi] == a_v_inv.block_of[qj] {
                    block_lo[i] = block_lo[i].min(j);
                    block_hi[i] = block_hi[i].max(j);
                }
            }
        }
        let (n_t, n_v, n_w) = (t.n_dof(), veh.n_dof(), problem.wheels.len());
        let m = laws.len();
        let alpha = !set.is_newmark();
        let opt = |n: usize| if alpha { vec![0.0; n] } else { Vec::new() };
        let w = Work {
            ha_t: vec![0.0; n_t],
            hv_t: vec![0.0; n_t],
            hm_t: opt(n_t),
            hc_t: opt(n_t),
            hk_t: opt(n_t),
            y_t: vec![0.0; n_t],
            ha_v: vec![0.0; n_v],
            hv_v: vec![0.0; n_v],
            hm_v: opt(n_v),
            hc_v: opt(n_v),
            hk_v: opt(n_v),
            rhs_v: vec![0.0; n_v],
            y_v: vec![0.0; n_v],
            points: vec![RailPoint::default(); n_w],
            points_prev: vec![RailPoint::default(); n_w],
            g0: vec![0.0; m],
            gd0: vec![0.0; m],
            gm: vec![0.0; m * m],
            hm: vec![0.0; m * m],
            jac: vec![0.0; m * m],
            res: vec![0.0; m],
            piv: vec![0; m],
            lu_work: vec![0.0; m],
            j_lo: vec![0; m],
            j_hi: vec![0; m],
            band: 0,
            fill_band: 0,
            point_dofs: vec![(usize::MAX, [0; MAX_POINT_DOFS]); m],
            point_version: vec![0; m],
            profile: vec![(0.0, 0.0); m],
            pair_block: vec![[0.0; MAX_POINT_DOFS * MAX_POINT_DOFS]; m * m],
            pair_version: vec![(u32::MAX, u32::MAX); m * m],

            f: vec![0.0; m],
            f_prev: vec![0.0; m],
            f_trial: vec![0.0; m],
        };
        Ok(ImplicitStepper {
            problem,
            set: *set,
            chol,
            neg_mass: Diagonals::from_sym(t.mass()).negated(),
            neg_damping: Diagonals::from_sym(t.damping()).negated(),
            neg_stiffness: alpha.then(|| Diagonals::from_sym(t.stiffness()).negated()),
            neg_m_v: Sparse::of(&veh.mass_blocks()).negated(),
            neg_c_v: Sparse::of(&veh.damping_blocks()).negated(),
            neg_k_v: Sparse::of(&veh.stiffness_blocks()).negated(),
            wheel_columns: problem
                .wheels
                .iter()
                .map(|wh| match wh.dof {
                    Some(q) => {
                        let b = a_v_inv.block_of[q];
                        let (o, sz, st) = (a_v_inv.offsets[b], a_v_inv.sizes[b], a_v_inv.starts[b]);
                        (o, (0..sz).map(|r| a_v_inv.data[st + r * sz + (q - o)]).collect())
                    }
                    None => (0, Vec::new()),
                })
                .collect(),
            a_v_inv,
            coupled,
            offsets,
            hang,
            hang_points,
            laws,
            loads,
            vv,
            block_lo,
            block_hi,
            cache: ColumnCache::new(n_t),
            q_scale: problem.force_scale(),
            w,
        })
    }

    /// Right-hand sides of the track and vehicles without the unknown contact forces, solved:
    /// `y_t = A^{-1} b_t`, `y_v = A_v^{-1} b_v`; keeps `rhs_v` for the final vehicle solve.
    fn free_response(&mut self, state: &State, t1: f64) {
        let p = self.problem;
        let s = &self.set;
        let w = &mut self.w;
        let (tr, ve) = (&state.track, &state.vehicles);
        let wf = s.force_weight();
        w.rhs_v.iter_mut().for_each(|x| *x = 0.0);
        if let Some(neg_stiffness) = &self.neg_stiffness {
            alpha_history(s, &tr.u, &tr.v, &tr.a, &mut w.ha_t, &mut w.hv_t, &mut w.hm_t, &mut w.hc_t, &mut w.hk_t);
            matvec2_dia(&self.neg_mass, &w.hm_t, &self.neg_damping, &w.hc_t, &mut w.y_t);
            matvec_add_dia(neg_stiffness, &w.hk_t, &mut w.y_t);
            alpha_history(s, &ve.u, &ve.v, &ve.a, &mut w.ha_v, &mut w.hv_v, &mut w.hm_v, &mut w.hc_v, &mut w.hk_v);
            self.neg_m_v.matvec_add(&w.hm_v, &mut w.rhs_v);
            self.neg_c_v.matvec_add(&w.hc_v, &mut w.rhs_v);
            self.neg_k_v.matvec_add(&w.hk_v, &mut w.rhs_v);
        } else {
            newmark_history(s, &tr.u, &tr.v, &tr.a, &mut w.ha_t, &mut w.hv_t);
            matvec2_dia(&self.neg_mass, &w.ha_t, &self.neg_damping, &w.hv_t, &mut w.y_t);
            newmark_history(s, &ve.u, &ve.v, &ve.a, &mut w.ha_v, &mut w.hv_v);
            self.neg_m_v.matvec_add(&w.ha_v, &mut w.rhs_v);
            self.neg_c_v.matvec_add(&w.hv_v, &mut w.rhs_v);
        }
        p.rail_points(t1, &mut w.points);
        for (j, wh) in p.wheels.iter().enumerate() {
            w.points[j].spread(wh.static_load, &mut w.y_t);
        }
        if wf != 0.0 {
            // the previous step's forces, weighted: F_{n+1} + w_F F_n
            p.rail_points(state.time, &mut w.points_prev);
            for (j, wh) in p.wheels.iter().enumerate() {
                w.points_prev[j].spread(wf * (wh.static_load + state.contact_force[j]), &mut w.y_t);
                if let Some(q) = wh.dof {
                    w.rhs_v[q] -= wf * state.contact_force[j];
                }
            }
            for (k, pt) in self.hang_points.iter().enumerate() {
                pt.spread(-wf * state.support_force[k], &mut w.y_t);
            }
        }
        self.chol.solve_in_place(&mut w.y_t);
        self.a_v_inv.matvec(&w.rhs_v, &mut w.y_v);
    }

    /// Which pairs of wheels interact this step (banded in front-to-back order); the inverse
    /// columns of every DOF a wheel acts on are cached.
    fn couplings(&mut self) {
        let p = self.problem;
        let w = &mut self.w;
        let m = self.coupled.len();
        let mut moved = false;
        for i in 0..m {
            let pt = &w.points[self.coupled[i]];
            let dofs = (pt.len, pt.dofs);
            if w.point_dofs[i] != dofs {
                // on to other DOFs: their columns, and a new count for the pairs' blocks
                self.cache.ensure_point(pt, &self.chol, p.track.as_ref());
                w.point_dofs[i] = dofs;
                w.point_version[i] = w.point_version[i].wrapping_add(1);
                moved = true;
            }
        }
        if !self.hang.is_empty() {
            // hanging sleepers: a dense system over wheels and supports (a few rows)
            for (k, pt) in self.hang_points.iter().enumerate() {
                if w.point_dofs[m + k] != (pt.len, pt.dofs) {
                    self.cache.ensure_point(pt, &self.chol, p.track.as_ref());
                    w.point_dofs[m + k] = (pt.len, pt.dofs);
                }
            }
            let all = self.laws.len();
            w.j_lo.iter_mut().for_each(|x| *x = 0);
            w.j_hi.iter_mut().for_each(|x| *x = all - 1);
            w.band = all - 1;
            w.fill_band = all - 1;
            return;
        }
        if !moved {
            return; // the same DOFs as the step before: the same band
        }
        // a point acts on DOFs of its own element's nodes, none farther from it than one
        // element (at a clamped end all of them at one node): a pair farther apart than this
        // reach has no column entry at the other's DOFs, its coupling is exactly zero
        let point_reach = p.track.line().node_spacing;
        let reach = self.cache.radius + 2.0 * point_reach;
        let mut band = 0usize;
        for i in 0..m {
            let mut lo = i;
            while lo > 0 && (self.offsets[i] - self.offsets[lo - 1]).abs() <= reach {
                lo -= 1;
            }
            let mut hi = i;
            while hi + 1 < m && (self.offsets[hi + 1] - self.offsets[i]).abs() <= reach {
                hi += 1;
            }
            w.j_lo[i] = lo.min(self.block_lo[i]);
            w.j_hi[i] = hi.max(self.block_hi[i]);
        }
        // a symmetric band (j in i's rows <=> i in j's: the kinematics fills both entries of a
        // pair from one side)
        for i in 0..m {
            for jj in w.j_lo[i]..i {
                w.j_hi[jj] = w.j_hi[jj].max(i);
            }
        }
        for i in 0..m {
            for jj in i + 1..=w.j_hi[i] {
                w.j_lo[jj] = w.j_lo[jj].min(i);
            }
        }
        for i in 0..m {
            band = band.max(i - w.j_lo[i]).max(w.j_hi[i] - i);
        }
        w.band = band;
        w.fill_band = w.fill_band.max(band);
    }

    /// `g0`, `gd0`, `G`, `H` of the contact system. Unknown `j` loads the track with
    /// `sigma_j P_jᵀ f_j` (`sigma = 1` for a wheel, `-1` for a hanging sleeper), so the responses
    /// are `sigma_j x_ij` with `x_ij = P_i A^{-1} P_jᵀ` from the cached columns.
    fn kinematics(&mut self, t1: f64) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports AVX2 and FMA, checked just above.
                unsafe { self.kinematics_avx(t1) };
                return;
            }
        }
        self.kinematics_any(t1)
    }

    /// The kinematics compiled for AVX2 and FMA (the pairs' contractions four wide).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn kinematics_avx(&mut self, t1: f64) {
        self.kinematics_any(t1)
    }

    #[inline(always)]
    fn kinematics_any(&mut self, t1: f64) {
        if self.hang.is_empty() {
            self.kinematics_of::<false>(t1)
        } else {
            self.kinematics_of::<true>(t1)
        }
    }

    /// The kinematics with (`HANGING`) or without hanging-sleeper rows, compiled apart so that
    /// the wheels-only loop carries no test for the other kind of row.
    #[inline(always)]
    fn kinematics_of<const HANGING: bool>(&mut self, t1: f64) {
        let p = self.problem;
        let s = &self.set;
        let w = &mut self.w;
        let n_w = self.coupled.len();
        let m = self.laws.len();
        let v = p.motion.speed_at(t1);
        let smooth = p.excitation.is_smooth();
        let supports = p.track.supports();
        if !smooth {
            // every wheel's rail and wheel profile first, in a loop of their own: their
            // samples lie far apart in memory (a line's profile), and the misses overlap
            for i in 0..n_w {
                let ji = self.coupled[i];
                w.profile[i] = p.excitation.profile(ji, w.points[ji].x, t1);
            }
        }
        for i in 0..m {
            let wheel_row = !HANGING || i < n_w;
            let pi = if wheel_row { &w.points[self.coupled[i]] } else { &self.hang_points[i - n_w] };
            let (wy, dwy, _) = pi.interpolate(&w.y_t);
            let whv = pi.value(&w.hv_t);
            if wheel_row {
                let ji = self.coupled[i];
                let qi = p.wheels[ji].dof.unwrap();
                let (r, dr) = if smooth { (0.0, 0.0) } else { w.profile[i] };
                let g_free = w.y_v[qi] - wy;
                w.g0[i] = g_free - r;
                w.gd0[i] = s.a1 * g_free + (w.hv_v[qi] - whv) - v * dwy - v * dr;
            } else {
                w.g0[i] = wy - supports[self.hang[i - n_w]].gap;
                w.gd0[i] = s.a1 * wy + whv;
            }
        }
        // the responses of every pair from one block of the cached columns: A^-1 is symmetric,
        // so x_ij = x_ji, and the convective rates N_i' A^-1 N_j^T and N_j' A^-1 N_i^T are the
        // same block's other contractions (the band is symmetric: see `couplings`)
        for i in 0..m {
            let wheel_i = !HANGING || i < n_w;
            let pi = if wheel_i { &w.points[self.coupled[i]] } else { &self.hang_points[i - n_w] };
            for jj in i..=w.j_hi[i] {
                let wheel_j = !HANGING || jj < n_w;
                let pj = if wheel_j { &w.points[self.coupled[jj]] } else { &self.hang_points[jj - n_w] };
                // x = N_i B N_j, dx_ij = N_i' B N_j, dx_ji = N_i B N_j' over B[k][l] = A^-1[dof_i k, dof_j l]
                let slot = i * m + jj;
                let at = (w.point_version[i], w.point_version[jj]);
                if w.pair_version[slot] != at {
                    w.pair_block[slot] = pair_block(&self.cache, pi, pj);
                    w.pair_version[slot] = at;
                }
                let (x, dx_ij, dx_ji) = contract(&w.pair_block[slot], pi, pj);
                // unknown j loads the track with sigma_j P_jᵀ f_j
                let entry = |row: usize, wheel_row: bool, col: usize, wheel_col: bool, dx: f64| {
                    let sigma = if wheel_col { 1.0 } else { -1.0 };
                    if wheel_row {
                        let vv = if wheel_col { self.vv[row * n_w + col] } else { 0.0 };
                        let g = -sigma * x - vv;
                        (g, s.a1 * g - sigma * v * dx)
                    } else {
                        (sigma * x, s.a1 * sigma * x)
                    }
                };
                (w.gm[i * m + jj], w.hm[i * m + jj]) = entry(i, wheel_i, jj, wheel_j, dx_ij);
                if jj != i {
                    (w.gm[jj * m + i], w.hm[jj * m + i]) = entry(jj, wheel_j, i, wheel_i, dx_ji);
                }
            }
        }
    }

    /// Solve the contact system for `w.f`; returns (iterations, used the fallback).
    fn solve_contact(&mut self, step: usize, t1: f64) -> Result<(usize, bool), CoreError> {
        let p = self.problem;
        let w = &mut self.w;
        let m = self.laws.len();
        let n_w = self.coupled.len();
        let fast_path = self.laws.iter().all(|law| law.is_linear());
        if !fast_path {
            // predictor: linear extrapolation of the last two steps' forces
            for i in 0..m {
                w.f[i] = 2.0 * w.f[i] - w.f_prev[i];
            }
        }
        let tol = p.solver.newton_tol * self.q_scale;
        let system = ContactSystem { m, j_lo: &w.j_lo, j_hi: &w.j_hi, gm: &w.gm, hm: &w.hm, g0: &w.g0, gd0: &w.gd0, laws: &self.laws, loads: &self.loads };
        let band = w.band;
        let mut iters = 0;
        let mut stalled = false;
        let mut res_max = system.newton(&w.f, w.fill_band, &mut w.res, &mut w.jac);
        loop {
            if !fast_path && res_max <= tol {
                return Ok((iters, false));
            }
            if iters >= p.solver.newton_max_iter || stalled {
                // Newton stalls where a law is discontinuous (a damped linear spring landing)
                // or cycles between lift-off states: safeguarded Gauss-Seidel brackets each
                // wheel's force (its residual increases with its force).
                return match system.gauss_seidel(&mut w.f, tol) {
                    Ok(sweeps) => Ok((iters + sweeps, true)),
                    Err(_) => {
                        let worst = (0..m).max_by(|&a, &b| w.res[a].abs().total_cmp(&w.res[b].abs())).unwrap_or(0);
                        if worst >= n_w {
                            let sup = self.hang[worst - n_w];
                            return Err(CoreError::Diverged { step, time: t1, reason: format!("the sleeper-ballast contact of hanging support {sup} did not converge (residual {res_max:e} N)") });
                        }
                        Err(CoreError::NewtonFailed { step, time: t1, wheel: self.coupled.get(worst).copied().unwrap_or(0), residual: res_max })
                    }
                };
            }
            iters += 1;
            if m > 0 && !banded_lu_solve(&mut w.jac, m, band, &mut w.res) {
                // a small pivot: rebuild the whole Jacobian and factor it with pivoting
                system.newton(&w.f, m, &mut w.res, &mut w.jac);
                if let Err(row) = dense::lu_factor(&mut w.jac, m, &mut w.piv) {
                    let what = if row < n_w { format!("wheelset {}", self.coupled[row] + 1) } else { format!("hanging support {}", self.hang[row - n_w]) };
                    return Err(CoreError::Diverged { step, time: t1, reason: format!("the contact Jacobian is singular at {what}") });
                }
                dense::lu_solve(&w.jac, m, &w.piv, &mut w.res, &mut w.lu_work);
            }
            if fast_path {
                for i in 0..m {
                    w.f[i] += w.res[i];
                }
                return Ok((iters, false));
            }
            // backtracking line search on the largest residual (the laws are only piecewise
            // smooth at lift-off and landing)
            let mut alpha = 1.0;
            let trial = loop {
                for i in 0..m {
                    w.f_trial[i] = w.f[i] + alpha * w.res[i];
                }
                let trial = system.residual_max(&w.f_trial);
                if trial < res_max || alpha < 1.0 / 64.0 {
                    break trial;
                }
                alpha *= 0.5;
            };
            stalled = trial >= res_max;
            if !stalled {
                w.f.copy_from_slice(&w.f_trial);
            }
            if trial <= tol {
                return Ok((iters, false));
            }
            res_max = system.newton(&w.f, w.fill_band, &mut w.res, &mut w.jac);
        }
    }
}

/// `(N_i B N_jᵀ, N_i' B N_jᵀ, N_i B N_j'ᵀ)` of a pair's block.
#[inline(always)]
fn contract(b: &[f64; MAX_POINT_DOFS * MAX_POINT_DOFS], pi: &RailPoint, pj: &RailPoint) -> (f64, f64, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { contract_avx(b, pi, pj) };
        }
    }
    // the rows of B times N_i and N_i', then their products with N_j and N_j'
    let (mut tn, mut tdn) = ([0.0; MAX_POINT_DOFS], [0.0; MAX_POINT_DOFS]);
    for k in 0..MAX_POINT_DOFS {
        for l in 0..MAX_POINT_DOFS {
            tn[l] += pi.n[k] * b[k * MAX_POINT_DOFS + l];
            tdn[l] += pi.dn[k] * b[k * MAX_POINT_DOFS + l];
        }
    }
    let (mut x, mut dx_ij, mut dx_ji) = (0.0, 0.0, 0.0);
    for l in 0..MAX_POINT_DOFS {
        x += pj.n[l] * tn[l];
        dx_ij += pj.n[l] * tdn[l];
        dx_ji += pj.dn[l] * tn[l];
    }
    (x, dx_ij, dx_ji)
}

/// [`contract`] four wide: a row of B per register.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn contract_avx(b: &[f64; MAX_POINT_DOFS * MAX_POINT_DOFS], pi: &RailPoint, pj: &RailPoint) -> (f64, f64, f64) {
    use std::arch::x86_64::*;
    const _: () = assert!(MAX_POINT_DOFS == 4, "one AVX register per row of a pair's block");
    let (mut tn, mut tdn) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    for k in 0..4 {
        // SAFETY: row k of the 4 x 4 block
        let row = _mm256_loadu_pd(b.as_ptr().add(4 * k));
        tn = _mm256_fmadd_pd(_mm256_set1_pd(pi.n[k]), row, tn);
        tdn = _mm256_fmadd_pd(_mm256_set1_pd(pi.dn[k]), row, tdn);
    }
    let (nj, dnj) = (_mm256_loadu_pd(pj.n.as_ptr()), _mm256_loadu_pd(pj.dn.as_ptr()));
    let sum = |v: __m256d| {
        let h = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd::<1>(v));
        _mm_cvtsd_f64(_mm_add_sd(h, _mm_unpackhi_pd(h, h)))
    };
    (sum(_mm256_mul_pd(nj, tn)), sum(_mm256_mul_pd(nj, tdn)), sum(_mm256_mul_pd(dnj, tn)))
}

/// `B[k][l] = A^-1[dofs_i k, dofs_j l]` from the cached columns of `pj`'s DOFs (zero beyond
/// either point's DOFs and outside a column's support).
fn pair_block(cache: &ColumnCache, pi: &RailPoint, pj: &RailPoint) -> [f64; MAX_POINT_DOFS * MAX_POINT_DOFS] {
    let mut b = [0.0; MAX_POINT_DOFS * MAX_POINT_DOFS];
    for l in 0..pj.len {
        let col = cache.get(pj.dofs[l]);
        for k in 0..pi.len {
            if let Some(&val) = pi.dofs[k].checked_sub(col.lo).and_then(|d| col.data.get(d)) {
                b[k * MAX_POINT_DOFS + l] = val;
            }
        }
    }
    b
}

impl Stepper for ImplicitStepper<'_> {
    fn column_support(&self) -> usize {
        self.cache.longest()
    }

    fn rail_points(&self) -> Option<&[RailPoint]> {
        Some(&self.w.points)
    }

    fn step(&mut self, state: &mut State) -> Result<StepReport, CoreError> {
        let p = self.problem;
        let step = state.step + 1;
        let t1 = step as f64 * self.set.dt;
        let n_w = self.coupled.len();
        for i in 0..n_w {
            let j = self.coupled[i];
            self.w.f[i] = state.contact_force[j];
            self.w.f_prev[i] = state.previous_contact_force[j];
        }
        for k in 0..self.hang.len() {
            self.w.f[n_w + k] = state.support_force[k];
            self.w.f_prev[n_w + k] = state.previous_support_force[k];
        }
        self.free_response(state, t1);
        self.couplings();
        self.kinematics(t1);
        let (iters, fallback) = self.solve_contact(step, t1)?;

        // final displacements: u = y + sum_j f_j A^{-1} N_j^T, a sum of the cached columns
        // (track), and A_v^{-1}(b_v - f) (vehicles)
        let w = &mut self.w;
        state.previous_contact_force.copy_from_slice(&state.contact_force);
        state.previous_support_force.copy_from_slice(&state.support_force);
        for (k, pt) in self.hang_points.iter().enumerate() {
            let fk = w.f[n_w + k];
            if !fk.is_finite() || fk.abs() > 1e6 * self.q_scale {
                return Err(CoreError::Diverged { step, time: t1, reason: format!("the sleeper-ballast force of hanging support {} reached {fk:.4e} N", self.hang[k]) });
            }
            for l in 0..pt.len {
                let col = self.cache.get(pt.dofs[l]);
                axpy(-fk * pt.n[l], &col.data, &mut w.y_t[col.lo..col.lo + col.data.len()]);
            }
            state.support_force[k] = fk;
        }
        for i in 0..n_w {
            let j = self.coupled[i];
            let fi = w.f[i];
            if !fi.is_finite() || fi.abs() > 1e6 * self.q_scale {
                return Err(CoreError::Diverged { step, time: t1, reason: format!("the contact force of wheelset {} reached {:.4e} N", j + 1, fi + p.wheels[j].static_load) });
            }
            // the vehicles: u_v = y_v - f_i A_v^{-1} e_q over the wheelset's block
            let (o, col) = &self.wheel_columns[j];
            axpy(-fi, col, &mut w.y_v[*o..*o + col.len()]);
            let pt = &w.points[j];
            for k in 0..pt.len {
                let col = self.cache.get(pt.dofs[k]);
                axpy(fi * pt.n[k], &col.data, &mut w.y_t[col.lo..col.lo + col.data.len()]);
            }
            state.contact_force[j] = fi;
        }
        let s = &self.set;
        let tr = &mut state.track;
        std::mem::swap(&mut tr.u, &mut w.y_t);
        let mut worst = alpha_update(s, &tr.u, &w.ha_t, &w.hv_t, &mut tr.v, &mut tr.a);
        let ve = &mut state.vehicles;
        std::mem::swap(&mut ve.u, &mut w.y_v);
        worst = worst.max(alpha_update(s, &ve.u, &w.ha_v, &w.hv_v, &mut ve.v, &mut ve.a));
        state.step = step;
        state.time = t1;
        if !(worst <= p.solver.divergence_limit) {
            return Err(CoreError::Diverged { step, time: t1, reason: format!("a displacement reached {worst:e} m (limit {:e} m)", p.solver.divergence_limit) });
        }
        Ok(StepReport { newton_iterations: iters, fallback })
    }
}
