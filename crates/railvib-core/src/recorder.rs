//! The recorder: driven by the output plan, it observes the state after every step and keeps
//! decimated histories, whole-track snapshots, per-step minima and contact-loss events, and
//! per-node envelopes of displacement and bending moment accumulated at every step.
//!
//! Everything it returns is a [`NamedArray`]: adding an output means adding it here and to
//! the Python result schema, nothing else.

use crate::problem::Problem;
use crate::state::State;
use crate::track::{LineMap, PointLoad, RailPoint, TrackMotion};

/// One output array, row-major over `shape`.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedArray {
    pub name: &'static str,
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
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

/// Totals over the run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    pub steps: usize,
    /// Steps whose contact forces needed the Gauss-Seidel fallback.
    pub fallback_steps: usize,
    /// Newton iterations summed over all steps, and the most in one step.
    pub newton_iterations: usize,
    pub newton_max_iterations: usize,
    /// The most track DOFs the model had at once (a co-moving window's), and how many times
    /// the window moved.
    pub track_dofs_max: usize,
    pub window_shifts: usize,
    /// The longest cached inverse column of the run, in DOFs (its support).
    pub column_dofs_max: usize,
}

/// Everything a run returns.
#[derive(Clone, Debug, Default)]
pub struct Output {
    pub arrays: Vec<NamedArray>,
    pub events: Vec<LossEvent>,
    pub stats: RunStats,
}

impl Output {
    pub fn get(&self, name: &str) -> Option<&NamedArray> {
        self.arrays.iter().find(|a| a.name == name)
    }

    /// The data of an array that must exist.
    pub fn data(&self, name: &str) -> &[f64] {
        &self.get(name).unwrap_or_else(|| panic!("no output array named {name}")).data
    }
}

/// Per-node running extremes and when they occurred.
struct Envelope {
    max: Vec<f64>,
    max_time: Vec<f64>,
    min: Vec<f64>,
    min_time: Vec<f64>,
}

impl Envelope {
    fn new(n: usize) -> Self {
        Envelope { max: vec![f64::NEG_INFINITY; n], max_time: vec![0.0; n], min: vec![f64::INFINITY; n], min_time: vec![0.0; n] }
    }

    /// Update the entries `g0..` with `values`.
    #[inline]
    fn update(&mut self, values: &[f64], g0: usize, t: f64) {
        let g = g0..g0 + values.len();
        envelope_update(values, t, &mut self.max[g.clone()], &mut self.max_time[g.clone()], &mut self.min[g.clone()], &mut self.min_time[g]);
    }

    /// The envelopes; entries never observed (outside every window of the run, where the
    /// model holds the track at rest) are 0 at t = 0.
    fn into_arrays(self) -> [Vec<f64>; 4] {
        let (mut max, mut min) = (self.max, self.min);
        for (a, b) in max.iter_mut().zip(min.iter_mut()) {
            if *a == f64::NEG_INFINITY {
                (*a, *b) = (0.0, 0.0);
            }
        }
        [max, self.max_time, min, self.min_time]
    }
}

/// Running extremes and their times. With AVX, four entries at a time: a block none of whose
/// values leaves its extremes (most blocks at most steps) costs its two compares only.
fn envelope_update(values: &[f64], t: f64, max: &mut [f64], max_time: &mut [f64], min: &mut [f64], min_time: &mut [f64]) {
    let n = values.len();
    let (max, max_time, min, min_time) = (&mut max[..n], &mut max_time[..n], &mut min[..n], &mut min_time[..n]);
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX, checked just above; every slice has n entries.
            let done = unsafe { envelope_blocks_avx(values, t, max, max_time, min, min_time) };
            envelope_entries(done, values, t, max, max_time, min, min_time);
            return;
        }
    }
    envelope_entries(0, values, t, max, max_time, min, min_time);
}

/// The entries from `from` on, one at a time (selects rather than branches: it vectorizes).
#[inline(always)]
fn envelope_entries(from: usize, values: &[f64], t: f64, max: &mut [f64], max_time: &mut [f64], min: &mut [f64], min_time: &mut [f64]) {
    for i in from..values.len() {
        let x = values[i];
        let (up, down) = (x > max[i], x < min[i]);
        max_time[i] = if up { t } else { max_time[i] };
        min_time[i] = if down { t } else { min_time[i] };
        max[i] = if up { x } else { max[i] };
        min[i] = if down { x } else { min[i] };
    }
}

/// The whole blocks of four; returns the entries done. All slices must have `values.len()`
/// entries.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn envelope_blocks_avx(values: &[f64], t: f64, max: &mut [f64], max_time: &mut [f64], min: &mut [f64], min_time: &mut [f64]) -> usize {
    use std::arch::x86_64::*;
    let n = values.len();
    assert!(max.len() == n && max_time.len() == n && min.len() == n && min_time.len() == n);
    let tv = _mm256_set1_pd(t);
    let blocks = n / 4;
    for b in 0..blocks {
        let i = 4 * b;
        // SAFETY (every access): i + 4 <= n, the length of every slice (asserted above)
        let x = _mm256_loadu_pd(values.as_ptr().add(i));
        let hi = _mm256_loadu_pd(max.as_ptr().add(i));
        let lo = _mm256_loadu_pd(min.as_ptr().add(i));
        let up = _mm256_cmp_pd::<_CMP_GT_OQ>(x, hi);
        let down = _mm256_cmp_pd::<_CMP_LT_OQ>(x, lo);
        if _mm256_movemask_pd(_mm256_or_pd(up, down)) == 0 {
            continue;
        }
        _mm256_storeu_pd(max.as_mut_ptr().add(i), _mm256_blendv_pd(hi, x, up));
        _mm256_storeu_pd(min.as_mut_ptr().add(i), _mm256_blendv_pd(lo, x, down));
        let (mt, nt) = (_mm256_loadu_pd(max_time.as_ptr().add(i)), _mm256_loadu_pd(min_time.as_ptr().add(i)));
        _mm256_storeu_pd(max_time.as_mut_ptr().add(i), _mm256_blendv_pd(mt, tv, up));
        _mm256_storeu_pd(min_time.as_mut_ptr().add(i), _mm256_blendv_pd(nt, tv, down));
    }
    4 * blocks
}

/// The recorder keeps its arrays over the line (its nodes and supports), whatever part of it
/// the track model meshes: a co-moving window's model changes during a run
/// ([`Recorder::retarget`]), the recorded arrays do not.
pub struct Recorder {
    n_rec: usize,
    n_fields: usize,
    /// Where the current model sits on the line, and its number of nodes.
    line: LineMap,
    n_nodes: usize,
    n_vr: usize,
    h: Vec<(&'static str, usize, Vec<f64>)>,
    points: Vec<RailPoint>,
    section_points: Vec<RailPoint>,
    /// The node of each section on one (its moment is then the whole-track recovery's).
    section_nodes: Vec<Option<usize>>,
    /// `nodal` holds this step's nodal moments.
    moments_fresh: bool,
    loads: Vec<PointLoad>,
    nodal: Vec<f64>,
    work: Vec<f64>,
    displacement: Option<Envelope>,
    moment: Option<Envelope>,
    /// Discrete supports: this step's pad force, ballast force, sleeper displacement and
    /// acceleration at every support of the model, their envelopes over the line's supports,
    /// and the hanging sleepers' contacts (by line support).
    support_values: [Vec<f64>; 4],
    support_envelopes: Option<[Envelope; 4]>,
    gap_closed: Vec<bool>,
    gap_close_time: Vec<f64>,
    gap_closures: Vec<f64>,
    gap_events: Vec<(usize, f64, f64, bool)>,
    /// Bridge decks: midspan histories, bearing forces and the deck nodes' envelopes.
    deck: Option<DeckRecorder>,
    /// The bending moment at the fatigue sections at every step, and their nodes.
    fatigue: Vec<f64>,
    fatigue_nodes: Vec<Option<usize>>,
    min_force: Vec<f64>,
    min_force_time: Vec<f64>,
    min_force_position: Vec<f64>,
    in_loss: Vec<bool>,
    loss_start: Vec<(f64, f64)>,
    events: Vec<LossEvent>,
    stats: RunStats,
}

// history slots, in the order of `Recorder::h`
const TIME: usize = 0;
const CONTACT: usize = 1;
const WHEEL_U: usize = 2;
const WHEEL_V: usize = 3;
const WHEEL_A: usize = 4;
const RAIL_U: usize = 5;
const RAIL_V: usize = 6;
const RAIL_A: usize = 7;
const VEH_U: usize = 8;
const VEH_V: usize = 9;
const VEH_A: usize = 10;
const SEC_U: usize = 11;
const SEC_V: usize = 12;
const SEC_A: usize = 13;
const SEC_M: usize = 14;
const WHEEL_X: usize = 15;
const WHEEL_R: usize = 16;
const SUP_PAD: usize = 17;
const SUP_BALLAST: usize = 18;
const SUP_U: usize = 19;
const SUP_A: usize = 20;
const SUP_CLOSED: usize = 21;
const FIELD_T: usize = 22;
const FIELD_U: usize = 23;
const FIELD_V: usize = 24;
const FIELD_M: usize = 25;
const FIELD_W: usize = 26;

impl Recorder {
    pub fn new(problem: &Problem) -> Self {
        let plan = &problem.output;
        let n_steps = problem.n_steps;
        let n_rec = n_steps / plan.every + 1;
        let n_fields = n_steps.checked_div(plan.field_every).map_or(0, |n| n + 1);
        let n_w = problem.wheels.len();
        let n_s = plan.sections.len();
        let n_vr = if plan.record_vehicles { problem.vehicles.n_dof() } else { 0 };
        let n_t = problem.track.n_dof();
        let line = problem.track.line();
        let n_line = line.line_nodes;
        let n_rs = plan.supports.len();
        let n_sup = line.line_supports;
        let per_record = [
            ("time", 1),
            ("contact_force", n_w),
            ("wheel_displacement", n_w),
            ("wheel_velocity", n_w),
            ("wheel_acceleration", n_w),
            ("rail_displacement", n_w),
            ("rail_velocity", n_w),
            ("rail_acceleration", n_w),
            ("vehicle_displacement", n_vr),
            ("vehicle_velocity", n_vr),
            ("vehicle_acceleration", n_vr),
            ("section_displacement", n_s),
            ("section_velocity", n_s),
            ("section_acceleration", n_s),
            ("section_moment", n_s),
            ("wheel_position", n_w),
            ("irregularity_under_wheel", n_w),
            ("support_pad_force", n_rs),
            ("support_ballast_force", n_rs),
            ("support_sleeper_displacement", n_rs),
            ("support_sleeper_acceleration", n_rs),
            ("support_gap_closed", n_rs),
        ];
        let per_field = [("field_time", 1), ("field_displacement", n_t), ("field_velocity", n_t), ("field_moment", n_line), ("field_node_displacement", n_line)];
        let mut h: Vec<(&'static str, usize, Vec<f64>)> = per_record.iter().map(|&(n, w)| (n, w, vec![0.0; n_rec * w])).collect();
        h.extend(per_field.iter().map(|&(n, w)| (n, w, vec![0.0; n_fields * w])));
        let env = plan.envelopes;
        let mut rec = Recorder {
            n_rec,
            n_fields,
            line,
            n_nodes: 0,
            n_vr,
            h,
            points: vec![RailPoint::default(); n_w],
            section_points: Vec::new(),
            section_nodes: Vec::new(),
            moments_fresh: false,
            loads: Vec::with_capacity(n_w),
            nodal: Vec::new(),
            work: Vec::new(),
            displacement: env.then(|| Envelope::new(n_line)),
            moment: env.then(|| Envelope::new(n_line)),
            support_values: std::array::from_fn(|_| Vec::new()),
            support_envelopes: (env && n_sup > 0).then(|| std::array::from_fn(|_| Envelope::new(n_sup))),
            gap_closed: vec![false; n_sup],
            gap_close_time: vec![0.0; n_sup],
            gap_closures: vec![0.0; n_sup],
            gap_events: Vec::new(),
            deck: problem.track.deck().map(|d| DeckRecorder::new(d, n_rec, env)),
            fatigue: Vec::with_capacity((n_steps + 1) * plan.fatigue_sections.len()),
            fatigue_nodes: Vec::new(),
            min_force: problem.wheels.iter().map(|w| w.static_load).collect(),
            min_force_time: vec![0.0; n_w],
            min_force_position: (0..n_w).map(|j| problem.wheel_position(j, 0.0)).collect(),
            in_loss: vec![false; n_w],
            loss_start: vec![(0.0, 0.0); n_w],
            events: Vec::new(),
            stats: RunStats::default(),
        };
        rec.retarget(problem, 0.0);
        rec
    }

    /// Point the recorder at the problem's current track model (after a window's move at time
    /// `time`): the sections' rail points and nodes, the model's nodes and supports on the line;
    /// a hanging sleeper left behind with its gap closed ends its closure there.
    pub fn retarget(&mut self, p: &Problem, time: f64) {
        let t = p.track.as_ref();
        self.line = t.line();
        let (k0, k1, g0) = self.line.support_overlap(t.supports().len());
        for g in 0..self.gap_closed.len() {
            if self.gap_closed[g] && !(g0..g0 + (k1 - k0)).contains(&g) {
                self.gap_events.push((g, self.gap_close_time[g], time, true));
                self.gap_closed[g] = false;
            }
        }
        self.n_nodes = t.node_positions().len();
        self.nodal.resize(self.n_nodes, 0.0);
        self.section_points = p.output.sections.iter().map(|&x| t.rail_point(x)).collect();
        self.section_nodes = p.output.sections.iter().map(|&x| t.node_at(x)).collect();
        self.fatigue_nodes = p.output.fatigue_sections.iter().map(|&x| t.node_at(x)).collect();
        for v in &mut self.support_values {
            v.clear();
            v.resize(t.supports().len(), 0.0);
        }
    }

    /// Observe the state after a step (and the initial state, step 0). `points` are the
    /// wheels' rail points at the state's time when the stepper has them (it computed them for
    /// the step), so that they are not computed again.
    pub fn observe(&mut self, p: &Problem, s: &State, points: Option<&[RailPoint]>) {
        let t = s.time;
        self.stats.steps = s.step;
        // minima and contact-loss events at every step
        for (j, w) in p.wheels.iter().enumerate() {
            if w.dof.is_none() {
                continue;
            }
            let r = w.static_load + s.contact_force[j];
            if r < self.min_force[j] {
                self.min_force[j] = r;
                self.min_force_time[j] = t;
                self.min_force_position[j] = p.wheel_position(j, t);
            }
            if r <= 0.0 && !self.in_loss[j] {
                self.in_loss[j] = true;
                self.loss_start[j] = (t, p.wheel_position(j, t));
            } else if r > 0.0 && self.in_loss[j] {
                self.in_loss[j] = false;
                self.events.push(LossEvent { wheel: j, start_time: self.loss_start[j].0, end_time: t, start_position: self.loss_start[j].1, ended: true });
            }
        }
        // hanging sleepers: each closing of the sleeper-ballast contact to its opening
        let sup_offset = self.line.support_offset;
        for (k, &i) in p.track.hanging().iter().enumerate() {
            let g = i as i64 + sup_offset;
            if !(0..self.gap_closed.len() as i64).contains(&g) {
                continue;
            }
            let g = g as usize;
            let closed = s.support_force[k] > 0.0;
            if closed && !self.gap_closed[g] {
                self.gap_close_time[g] = t;
                self.gap_closures[g] += 1.0;
            } else if !closed && self.gap_closed[g] {
                self.gap_events.push((g, self.gap_close_time[g], t, true));
            }
            self.gap_closed[g] = closed;
        }
        let record = s.step.is_multiple_of(p.output.every) && s.step / p.output.every < self.n_rec;
        if !self.support_values[0].is_empty() && (record || self.support_envelopes.is_some()) {
            let motion = TrackMotion { u: &s.track.u, v: &s.track.v, a: &s.track.a };
            let [pad, ballast, su, sa] = &mut self.support_values;
            for (i, sup) in p.track.supports().iter().enumerate() {
                pad[i] = sup.pad_force(motion);
                ballast[i] = sup.ballast_force(motion);
                su[i] = s.track.u[sup.sleeper];
                sa[i] = s.track.a[sup.sleeper];
            }
            if let Some(envs) = &mut self.support_envelopes {
                let (k0, k1, g0) = self.line.support_overlap(self.support_values[0].len());
                for (e, values) in envs.iter_mut().zip(&self.support_values) {
                    e.update(&values[k0..k1], g0, t);
                }
            }
        }
        if let Some(rec) = &mut self.deck {
            // (the model is asked only where it has decks: no call per step without them)
            if let Some(layout) = p.track.deck() {
                rec.observe(layout, s, record.then(|| s.step / p.output.every));
            }
        }
        let field = p.output.field_every > 0 && s.step.is_multiple_of(p.output.field_every) && s.step / p.output.field_every < self.n_fields;
        let envelopes = self.displacement.is_some();
        let fatigue = !self.fatigue_nodes.is_empty();
        if !(record || field || envelopes || fatigue) {
            return;
        }
        self.loads.clear();
        let lead = p.motion.position(0.0, t);
        for (j, w) in p.wheels.iter().enumerate() {
            self.loads.push(PointLoad { x: lead - w.offset, force: w.static_load + s.contact_force[j] });
        }
        let motion = TrackMotion { u: &s.track.u, v: &s.track.v, a: &s.track.a };
        self.moments_fresh = false;
        if let (Some(d), Some(m)) = (&mut self.displacement, &mut self.moment) {
            let (k0, k1, g0) = self.line.node_overlap(self.n_nodes);
            p.track.nodal_displacements(&s.track.u, &mut self.nodal);
            d.update(&self.nodal[k0..k1], g0, t);
            p.track.nodal_moments(motion, &self.loads, &mut self.nodal, &mut self.work);
            m.update(&self.nodal[k0..k1], g0, t);
            self.moments_fresh = true;
        }
        if fatigue {
            for (k, &x) in p.output.fatigue_sections.iter().enumerate() {
                let m = match self.fatigue_nodes[k] {
                    Some(node) if self.moments_fresh => self.nodal[node],
                    _ => p.track.moment_at(x, motion, &self.loads),
                };
                self.fatigue.push(m);
            }
        }
        if record {
            self.record(p, s, s.step / p.output.every, motion, points);
        }
        if field {
            let r = s.step / p.output.field_every;
            let n_t = s.track.u.len();
            self.h[FIELD_T].2[r] = t;
            self.h[FIELD_U].2[r * n_t..(r + 1) * n_t].copy_from_slice(&s.track.u);
            self.h[FIELD_V].2[r * n_t..(r + 1) * n_t].copy_from_slice(&s.track.v);
            // over the line's nodes (an absorbing layer's are not the line's)
            let nn = self.line.line_nodes;
            let (k0, k1, g0) = self.line.node_overlap(self.n_nodes);
            let (fm, fw) = (r * nn + g0, r * nn + g0 + (k1 - k0));
            p.track.nodal_moments(motion, &self.loads, &mut self.nodal, &mut self.work);
            self.h[FIELD_M].2[fm..fw].copy_from_slice(&self.nodal[k0..k1]);
            p.track.nodal_displacements(&s.track.u, &mut self.nodal);
            self.h[FIELD_W].2[fm..fw].copy_from_slice(&self.nodal[k0..k1]);
            self.moments_fresh = false;
        }
    }

    fn record(&mut self, p: &Problem, s: &State, r: usize, motion: TrackMotion<'_>, points: Option<&[RailPoint]>) {
        let v = p.motion.speed_at(s.time);
        let n_w = p.wheels.len();
        let points = match points {
            Some(given) => given,
            None => {
                p.rail_points(s.time, &mut self.points);
                &self.points
            }
        };
        let smooth = p.excitation.is_smooth();
        self.h[TIME].2[r] = s.time;
        for (j, w) in p.wheels.iter().enumerate() {
            let pt = &points[j];
            let (ww, dw, ddw) = pt.interpolate(&s.track.u);
            let (wt, dwt, _) = pt.interpolate(&s.track.v);
            let wtt = pt.value(&s.track.a);
            // the rail under the moving wheel: dW/dt = w_t + v w', d2W/dt2 = w_tt + 2 v w_t' + v^2 w''
            let (rail_v, rail_a) = (wt + v * dw, wtt + 2.0 * v * dwt + v * v * ddw);
            let k = r * n_w + j;
            self.h[CONTACT].2[k] = w.static_load + s.contact_force[j];
            self.h[WHEEL_X].2[k] = pt.x;
            self.h[WHEEL_R].2[k] = if smooth { 0.0 } else { p.excitation.profile(j, pt.x, s.time).0 };
            self.h[RAIL_U].2[k] = ww;
            self.h[RAIL_V].2[k] = rail_v;
            self.h[RAIL_A].2[k] = rail_a;
            let (a, b, c) = match w.dof {
                Some(q) => (s.vehicles.u[q], s.vehicles.v[q], s.vehicles.a[q]),
                None => (ww, rail_v, rail_a), // a prescribed load rides on the rail
            };
            self.h[WHEEL_U].2[k] = a;
            self.h[WHEEL_V].2[k] = b;
            self.h[WHEEL_A].2[k] = c;
        }
        let n_vr = self.n_vr;
        if n_vr > 0 {
            self.h[VEH_U].2[r * n_vr..(r + 1) * n_vr].copy_from_slice(&s.vehicles.u);
            self.h[VEH_V].2[r * n_vr..(r + 1) * n_vr].copy_from_slice(&s.vehicles.v);
            self.h[VEH_A].2[r * n_vr..(r + 1) * n_vr].copy_from_slice(&s.vehicles.a);
        }
        let n_rs = p.output.supports.len();
        for (c, &g) in p.output.supports.iter().enumerate() {
            let k = r * n_rs + c;
            // the line's support g in the model (outside the window: at rest, a gap open)
            let local = g as i64 - self.line.support_offset;
            let Some(sup) = usize::try_from(local).ok().and_then(|i| p.track.supports().get(i).map(|s| (i, s))) else {
                for slot in [SUP_PAD, SUP_BALLAST, SUP_U, SUP_A] {
                    self.h[slot].2[k] = 0.0;
                }
                self.h[SUP_CLOSED].2[k] = (p.track.line_support_gap(g) == 0.0) as u8 as f64;
                continue;
            };
            let (i, sup) = sup;
            for (slot, values) in [SUP_PAD, SUP_BALLAST, SUP_U, SUP_A].into_iter().zip(&self.support_values) {
                self.h[slot].2[k] = values[i];
            }
            self.h[SUP_CLOSED].2[k] = (sup.gap == 0.0 || self.support_values[1][i] > 0.0) as u8 as f64;
        }
        let n_s = p.output.sections.len();
        for (i, &x) in p.output.sections.iter().enumerate() {
            let pt = &self.section_points[i];
            let k = r * n_s + i;
            self.h[SEC_U].2[k] = pt.value(&s.track.u);
            self.h[SEC_V].2[k] = pt.value(&s.track.v);
            self.h[SEC_A].2[k] = pt.value(&s.track.a);
            self.h[SEC_M].2[k] = match self.section_nodes[i] {
                Some(node) if self.moments_fresh => self.nodal[node],
                _ => p.track.moment_at(x, motion, &self.loads),
            };
        }
    }

    pub fn add_step_report(&mut self, report: &crate::stepper::StepReport) {
        self.stats.newton_iterations += report.newton_iterations;
        self.stats.newton_max_iterations = self.stats.newton_max_iterations.max(report.newton_iterations);
        self.stats.fallback_steps += report.fallback as usize;
    }

    /// Close open events at `t_end` and hand over every array.
    pub fn finish(mut self, p: &Problem, t_end: f64) -> Output {
        for j in 0..p.wheels.len() {
            if self.in_loss[j] {
                self.events.push(LossEvent { wheel: j, start_time: self.loss_start[j].0, end_time: t_end, start_position: self.loss_start[j].1, ended: false });
            }
        }
        self.events.sort_by(|a, b| a.start_time.total_cmp(&b.start_time).then(a.wheel.cmp(&b.wheel)));
        for g in 0..self.gap_closed.len() {
            if self.gap_closed[g] {
                self.gap_events.push((g, self.gap_close_time[g], t_end, false));
            }
        }
        self.gap_events.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        let (n_rec, n_fields) = (self.n_rec, self.n_fields);
        let mut arrays: Vec<NamedArray> = Vec::new();
        for (k, (name, width, data)) in self.h.into_iter().enumerate() {
            let rows = if k >= FIELD_T { n_fields } else { n_rec };
            let shape = if width == 1 && (k == TIME || k == FIELD_T) { vec![rows] } else { vec![rows, width] };
            arrays.push(NamedArray { name, shape, data });
        }
        let n_w = p.wheels.len();
        arrays.push(NamedArray { name: "min_contact_force", shape: vec![n_w], data: self.min_force });
        arrays.push(NamedArray { name: "min_contact_force_time", shape: vec![n_w], data: self.min_force_time });
        arrays.push(NamedArray { name: "min_contact_force_position", shape: vec![n_w], data: self.min_force_position });
        let line = self.line;
        let rail: Vec<f64> = (0..line.line_nodes).map(|g| p.excitation.rail(0).map_or(0.0, |r| r.eval(g as f64 * line.node_spacing).0)).collect();
        arrays.push(NamedArray { name: "rail_irregularity", shape: vec![rail.len()], data: rail });
        let nn = line.line_nodes;
        for (prefix, env) in [("displacement", self.displacement), ("moment", self.moment)] {
            if let Some(e) = env {
                let names: [&'static str; 4] = if prefix == "displacement" {
                    ["node_displacement_max", "node_displacement_max_time", "node_displacement_min", "node_displacement_min_time"]
                } else {
                    ["node_moment_max", "node_moment_max_time", "node_moment_min", "node_moment_min_time"]
                };
                for (name, data) in names.into_iter().zip(e.into_arrays()) {
                    arrays.push(NamedArray { name, shape: vec![nn], data });
                }
            }
        }
        let n_fs = p.output.fatigue_sections.len();
        arrays.push(NamedArray { name: "fatigue_moment", shape: vec![self.fatigue.len() / n_fs.max(1), n_fs], data: self.fatigue });
        let n_sup = line.line_supports;
        if n_sup > 0 {
            let x: Vec<f64> = (0..n_sup).map(|g| (g as f64 + 0.5) * line.support_spacing).collect();
            arrays.push(NamedArray { name: "support_position", shape: vec![n_sup], data: x });
            arrays.push(NamedArray { name: "support_gap_closures", shape: vec![n_sup], data: self.gap_closures });
            let ev = &self.gap_events;
            let n_ev = ev.len();
            arrays.push(NamedArray { name: "gap_event_support", shape: vec![n_ev], data: ev.iter().map(|e| e.0 as f64).collect() });
            arrays.push(NamedArray { name: "gap_event_close_time", shape: vec![n_ev], data: ev.iter().map(|e| e.1).collect() });
            arrays.push(NamedArray { name: "gap_event_open_time", shape: vec![n_ev], data: ev.iter().map(|e| e.2).collect() });
            arrays.push(NamedArray { name: "gap_event_ended", shape: vec![n_ev], data: ev.iter().map(|e| e.3 as u8 as f64).collect() });
        }
        if let Some(envs) = self.support_envelopes {
            const NAMES: [[&str; 4]; 4] = [
                ["support_pad_force_max", "support_pad_force_max_time", "support_pad_force_min", "support_pad_force_min_time"],
                ["support_ballast_force_max", "support_ballast_force_max_time", "support_ballast_force_min", "support_ballast_force_min_time"],
                ["support_sleeper_displacement_max", "support_sleeper_displacement_max_time", "support_sleeper_displacement_min", "support_sleeper_displacement_min_time"],
                ["support_sleeper_acceleration_max", "support_sleeper_acceleration_max_time", "support_sleeper_acceleration_min", "support_sleeper_acceleration_min_time"],
            ];
            for (names, e) in NAMES.iter().zip(envs) {
                for (&name, data) in names.iter().zip(e.into_arrays()) {
                    arrays.push(NamedArray { name, shape: vec![n_sup], data });
                }
            }
        }
        if let (Some(rec), Some(layout)) = (self.deck, p.track.deck()) {
            rec.finish(layout, &mut arrays);
        }
        Output { arrays, events: self.events, stats: self.stats }
    }
}

/// What a run records of its bridge decks: displacement and acceleration at every span's
/// midspan and every bearing's force (histories), and the envelopes of the deck nodes'
/// displacement and acceleration and of the bearing forces over every step.
struct DeckRecorder {
    n_mid: usize,
    n_bear: usize,
    midspan_u: Vec<f64>,
    midspan_a: Vec<f64>,
    bearing: Vec<f64>,
    values: [Vec<f64>; 3],
    envelopes: Option<[Envelope; 3]>,
}

impl DeckRecorder {
    fn new(d: &crate::bridge::DeckLayout, n_rec: usize, envelopes: bool) -> Self {
        let (n_mid, n_bear, n_nodes) = (d.midspans.len(), d.bearings.len(), d.nodes.len());
        DeckRecorder {
            n_mid,
            n_bear,
            midspan_u: vec![0.0; n_rec * n_mid],
            midspan_a: vec![0.0; n_rec * n_mid],
            bearing: vec![0.0; n_rec * n_bear],
            values: [vec![0.0; n_nodes], vec![0.0; n_nodes], vec![0.0; n_bear]],
            envelopes: envelopes.then(|| [Envelope::new(n_nodes), Envelope::new(n_nodes), Envelope::new(n_bear)]),
        }
    }

    fn observe(&mut self, d: &crate::bridge::DeckLayout, s: &State, record: Option<usize>) {
        let motion = TrackMotion { u: &s.track.u, v: &s.track.v, a: &s.track.a };
        if record.is_none() && self.envelopes.is_none() {
            return;
        }
        let [wu, wa, fb] = &mut self.values;
        for (b, bearing) in d.bearings.iter().enumerate() {
            fb[b] = bearing.force(motion);
        }
        if let Some(envs) = &mut self.envelopes {
            for (k, node) in d.nodes.iter().enumerate() {
                (wu[k], wa[k]) = node.w.map_or((0.0, 0.0), |dof| (s.track.u[dof], s.track.a[dof]));
            }
            for (e, v) in envs.iter_mut().zip(&self.values) {
                e.update(v, 0, s.time);
            }
        }
        if let Some(r) = record {
            for (i, (_, _, pt)) in d.midspans.iter().enumerate() {
                self.midspan_u[r * self.n_mid + i] = pt.value(&s.track.u);
                self.midspan_a[r * self.n_mid + i] = pt.value(&s.track.a);
            }
            self.bearing[r * self.n_bear..(r + 1) * self.n_bear].copy_from_slice(&self.values[2]);
        }
    }

    fn finish(self, d: &crate::bridge::DeckLayout, arrays: &mut Vec<NamedArray>) {
        let rows = self.midspan_u.len() / self.n_mid.max(1);
        let (n_mid, n_bear, n_nodes) = (self.n_mid, self.n_bear, d.nodes.len());
        let mut push = |name: &'static str, shape: Vec<usize>, data: Vec<f64>| arrays.push(NamedArray { name, shape, data });
        push("deck_node_position", vec![n_nodes], d.nodes.iter().map(|n| n.x).collect());
        push("deck_node_bridge", vec![n_nodes], d.nodes.iter().map(|n| n.bridge as f64).collect());
        push("deck_midspan_position", vec![n_mid], d.midspans.iter().map(|m| m.0).collect());
        push("deck_midspan_bridge", vec![n_mid], d.midspans.iter().map(|m| m.1 as f64).collect());
        push("bearing_position", vec![n_bear], d.bearings.iter().map(|b| b.x).collect());
        push("bearing_bridge", vec![n_bear], d.bearings.iter().map(|b| b.bridge as f64).collect());
        push("deck_displacement", vec![rows, n_mid], self.midspan_u);
        push("deck_acceleration", vec![rows, n_mid], self.midspan_a);
        push("bearing_force", vec![self.bearing.len() / n_bear.max(1), n_bear], self.bearing);
        if let Some(envs) = self.envelopes {
            const NAMES: [[&str; 4]; 3] = [
                ["deck_displacement_max", "deck_displacement_max_time", "deck_displacement_min", "deck_displacement_min_time"],
                ["deck_acceleration_max", "deck_acceleration_max_time", "deck_acceleration_min", "deck_acceleration_min_time"],
                ["bearing_force_max", "bearing_force_max_time", "bearing_force_min", "bearing_force_min_time"],
            ];
            for (names, (e, n)) in NAMES.iter().zip(envs.into_iter().zip([n_nodes, n_nodes, n_bear])) {
                for (&name, data) in names.iter().zip(e.into_arrays()) {
                    push(name, vec![n], data);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{OutputPlan, SolverSettings, TrainMotion, Wheel};
    use crate::rail::RailBeam;
    use crate::winkler::{Boundary, FoundationSegment, Ramp, WinklerBeam, WinklerSpec};
    use crate::{ContactLaw, Dofs, Problem, Vehicles};

    #[test]
    fn running_extremes_and_their_times_are_those_of_the_whole_history() {
        // 13 entries (three blocks of four and one left over), values that rise, fall, repeat
        // and stand still, against the extremes taken over the whole history afterwards
        let n = 13;
        let steps = 200;
        let value = |i: usize, k: usize| ((i as f64 * 0.7 + k as f64 * 0.05 * (1.0 + i as f64 * 0.1)).sin() * (k as f64 / 50.0).min(2.0)).round_ties_even() * if i == 5 { 0.0 } else { 1.0 } + 0.01 * (k % 7) as f64 * (i % 3) as f64;
        let (mut max, mut max_t, mut min, mut min_t) = (vec![f64::NEG_INFINITY; n], vec![0.0; n], vec![f64::INFINITY; n], vec![0.0; n]);
        for k in 0..steps {
            let v: Vec<f64> = (0..n).map(|i| value(i, k)).collect();
            envelope_update(&v, k as f64, &mut max, &mut max_t, &mut min, &mut min_t);
        }
        for i in 0..n {
            let history: Vec<f64> = (0..steps).map(|k| value(i, k)).collect();
            let hi = history.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lo = history.iter().copied().fold(f64::INFINITY, f64::min);
            // the first time each extreme is reached (a later equal value does not move it)
            let (t_hi, t_lo) = (history.iter().position(|&x| x == hi).unwrap() as f64, history.iter().position(|&x| x == lo).unwrap() as f64);
            assert_eq!((max[i], max_t[i], min[i], min_t[i]), (hi, t_hi, lo, t_lo), "entry {i}");
        }
    }

    #[test]
    fn events_minima_envelopes_and_decimation_from_a_scripted_run() {
        let spec = WinklerSpec { length: 4.0, n_elements: 8, rail: RailBeam::euler_bernoulli(1e5, 50.0, 0.0), foundation: vec![FoundationSegment { start: 0.0, end: 4.0, stiffness: 1e6, damping: 0.0, ramp: Ramp::Step }], boundary: Boundary::Clamped, joints: Vec::new() };
        let veh = Vehicles { block_sizes: vec![1], mass: vec![20.0], damping: vec![0.0], stiffness: vec![0.0] };
        let law = ContactLaw::Linear { stiffness: 1e7, damping: 0.0, static_load: 1e3, one_sided: true };
        let plan = OutputPlan { every: 2, sections: vec![1.0], field_every: 3, record_vehicles: true, envelopes: true, supports: vec![], fatigue_sections: vec![] };
        let p = Problem::new(Box::new(WinklerBeam::assemble(spec).unwrap()), veh, vec![Wheel { offset: 0.0, dof: Some(0), static_load: 1e3, law }], TrainMotion { speed: 1.0, lead_start: 1.0, acceleration: 0.0, table: None }, plan, SolverSettings::default(), 6).unwrap();
        let mut rec = Recorder::new(&p);
        let n = p.track.n_dof();
        let node_dof = p.track.rail_point(2.0).dofs[0]; // the w DOF of the node at 2 m
        // contact forces R = Q + f: 1000, 500, -, -, 800, 900, 1000 (lost at steps 2 and 3)
        let forces = [0.0, -500.0, -1e3, -1e3, -200.0, -100.0, 0.0];
        for (step, &f) in forces.iter().enumerate() {
            let mut s = State { step, time: step as f64 * 0.125, track: Dofs::zeros(n), vehicles: Dofs::zeros(1), contact_force: vec![f], previous_contact_force: vec![f], ..Default::default() };
            s.track.u[node_dof] = if step == 4 { 2e-3 } else { 1e-4 * step as f64 };
            rec.observe(&p, &s, None);
        }
        let out = rec.finish(&p, 0.75);
        assert_eq!(out.events, vec![LossEvent { wheel: 0, start_time: 0.25, end_time: 0.5, start_position: 1.25, ended: true }]);
        assert_eq!(out.data("min_contact_force"), &[0.0]);
        assert_eq!(out.data("min_contact_force_time"), &[0.25]);
        assert_eq!(out.data("time"), &[0.0, 0.25, 0.5, 0.75]);
        assert_eq!(out.data("contact_force"), &[1e3, 0.0, 800.0, 1e3]);
        assert_eq!(out.data("field_time"), &[0.0, 0.375, 0.75]);
        assert_eq!(out.get("field_displacement").unwrap().shape, vec![3, n]);
        let (wmax, tmax) = (out.data("node_displacement_max"), out.data("node_displacement_max_time"));
        assert_eq!((wmax[4], tmax[4]), (2e-3, 0.5));
        assert_eq!(out.data("node_displacement_min")[4], 0.0);
        assert_eq!(out.data("wheel_position"), &[1.0, 1.25, 1.5, 1.75]);
    }
}
