//! The reference track model: a rail beam (both rails; Euler–Bernoulli or Timoshenko, see
//! [`crate::rail`]) on a damped Winkler foundation, on a uniform mesh.
//!
//! ```text
//! EJ (w'''' + mu dw''''/dt) + k(x) w + c(x) dw/dt + m d2w/dt2 = sum_j R_j delta(x - s_j)
//! ```
//!
//! Consistent mass, consistent foundation stiffness and damping (`∫ N^T N` over each
//! piecewise-constant foundation segment, exactly integrated even where a segment boundary
//! falls inside an element), Kelvin–Voigt rail damping `mu EJ K_bending`. Clamped ends hold
//! `w` and `w'`, pinned ends `w`. Element DOFs `[w1, w1', w2, w2']`.

use crate::banded::SymBand;
use crate::absorbing::MeshPart;
use crate::rail::{gauss8, joints_on_mesh, number_rail_node, weighted_shape_integral, MomentRow, RailBeam, RailJoint, RailMesh};
use crate::track::{DofKey, GroundLink, LineMap, PointLoad, RailPoint, TrackModel, TrackMotion};
use crate::CoreError;

pub const HALF_BANDWIDTH: usize = 3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// `w = w' = 0` at both ends.
    Clamped,
    /// `w = 0` at both ends.
    Pinned,
}

/// How the foundation passes from the previous segment's values to a segment's: at once at
/// its start, or over a ramp of `length` centred on its start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Ramp {
    Step,
    Linear { length: f64 },
    /// `(1 - cos(pi s)) / 2` over the ramp, `s` from 0 to 1.
    Cosine { length: f64 },
}

impl Ramp {
    fn length(&self) -> f64 {
        match *self {
            Ramp::Step => 0.0,
            Ramp::Linear { length } | Ramp::Cosine { length } => length,
        }
    }

    /// Weight of the new segment's value at `s` in [0, 1] along the ramp.
    #[inline]
    fn weight(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        match self {
            Ramp::Step => (s > 0.0) as u8 as f64,
            Ramp::Linear { .. } => s,
            Ramp::Cosine { .. } => 0.5 * (1.0 - (std::f64::consts::PI * s).cos()),
        }
    }
}

/// Foundation stiffness and damping per unit length on `[start, end)` [m, N/m², N s/m²], and
/// the ramp by which the foundation passes into it from the previous segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoundationSegment {
    pub start: f64,
    pub end: f64,
    pub stiffness: f64,
    pub damping: f64,
    pub ramp: Ramp,
}

/// What defines a Winkler track: the beam, its mesh, its foundation and its ends.
#[derive(Clone, Debug, PartialEq)]
pub struct WinklerSpec {
    pub length: f64,
    pub n_elements: usize,
    /// The rail beam (`EJ`, `m`, `mu`, theory).
    pub rail: RailBeam,
    /// Segments in order, tiling `[0, length]`.
    pub foundation: Vec<FoundationSegment>,
    pub boundary: Boundary,
    /// Rail joints (hinges) at nodes of the line, in any order.
    pub joints: Vec<RailJoint>,
}

/// The most elements a track may have (a 1,000 km line at 0.1 m elements).
pub const MAX_ELEMENTS: usize = 10_000_000;

/// The assembled beam.
#[derive(Clone, Debug)]
pub struct WinklerBeam {
    pub spec: WinklerSpec,
    /// The part of the line meshed (the whole line unless windowed or with absorbing ends).
    pub part: MeshPart,
    pub element_length: f64,
    pub mass: SymBand,
    pub damping: SymBand,
    pub stiffness: SymBand,
    /// The rail elements and the node-to-DOF map (`[w, ψ]`, -1 where constrained).
    pub mesh: RailMesh,
    /// Foundation stiffness and damping matrices `∫ k N^T N`, `∫ c N^T N` of each element
    /// (row-major 4 x 4; an absorbing layer's dashpot and retardation in the damping), which
    /// differ from element to element.
    foundation_k: Vec<[f64; 16]>,
    foundation_c: Vec<[f64; 16]>,
    /// Moment recovery of every node as one row over its element's DOFs: coefficients of
    /// `u` (4), `v` (4) and `a` (4), the element's first free DOF when its four DOFs are
    /// consecutive (`usize::MAX` otherwise), and the DOFs (constrained ones with a zero row).
    moment_rows: Vec<([f64; 12], usize, [usize; 4])>,
    /// The run `lo..hi` of nodes whose element DOFs are consecutive (`first` + 2 (node - lo)
    /// onward), split into runs of identical rows (the foundation is piecewise constant): the
    /// whole-track recovery there vectorizes with its coefficients in registers.
    moment_runs: Vec<(usize, usize, [f64; 12])>,
    consecutive: (usize, usize, usize),
}

impl WinklerSpec {
    /// Foundation stiffness and damping per unit length at `x` (ramps included).
    pub fn foundation_at(&self, x: f64) -> (f64, f64) {
        let f = &self.foundation;
        let mut i = f.partition_point(|s| s.start <= x).max(1) - 1;
        // inside the ramp into the next segment?
        if i + 1 < f.len() {
            let half = 0.5 * f[i + 1].ramp.length();
            if x >= f[i + 1].start - half {
                i += 1;
            }
        }
        let seg = &f[i];
        let half = 0.5 * seg.ramp.length();
        if i > 0 && half > 0.0 && x < seg.start + half {
            let w = seg.ramp.weight((x - (seg.start - half)) / (2.0 * half));
            let prev = &f[i - 1];
            return (prev.stiffness + w * (seg.stiffness - prev.stiffness), prev.damping + w * (seg.damping - prev.damping));
        }
        (seg.stiffness, seg.damping)
    }

    /// Where the foundation's formula changes: segment starts and the ends of every ramp.
    fn breakpoints(&self) -> Vec<f64> {
        let mut b = Vec::new();
        for s in &self.foundation {
            let half = 0.5 * s.ramp.length();
            b.extend([s.start - half, s.start, s.start + half]);
        }
        b.push(self.length);
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }

    pub fn validate(&self) -> Result<(), CoreError> {
        let bad = |name: &str, msg: String| Err(CoreError::input(name, msg));
        if !(self.length > 0.0 && self.length.is_finite()) {
            return bad("track.length", format!("{} must be positive and finite", self.length));
        }
        if self.n_elements == 0 || self.n_elements > MAX_ELEMENTS {
            return bad("track.n_elements", format!("{} must be between 1 and {MAX_ELEMENTS}", self.n_elements));
        }
        if self.boundary == Boundary::Clamped && self.n_elements < 2 {
            return bad("track.n_elements", "a clamped track needs at least 2 elements (one element has no free DOF)".into());
        }
        if let Err((name, msg)) = self.rail.check() {
            return bad(name, msg);
        }
        if self.foundation.is_empty() {
            return bad("track.foundation", "needs at least one segment".into());
        }
        let tol = 1e-9 * self.length;
        let mut expected = 0.0;
        for (i, s) in self.foundation.iter().enumerate() {
            let ramp_ok = match s.ramp {
                Ramp::Step => true,
                _ => i > 0 && s.ramp.length() > 0.0 && 0.5 * s.ramp.length() <= (s.end - s.start) && 0.5 * s.ramp.length() <= self.foundation[i - 1].end - self.foundation[i - 1].start,
            };
            let ok = ramp_ok && s.end > s.start && (s.start - expected).abs() <= tol && s.stiffness >= 0.0 && s.damping >= 0.0;
            if !(ok && s.stiffness.is_finite() && s.damping.is_finite()) {
                return bad(&format!("track.foundation[{i}]"), format!("{s:?}: segments must tile [0, length] in order with finite k, c >= 0"));
            }
            expected = s.end;
        }
        if (expected - self.length).abs() > tol {
            return bad("track.foundation", format!("ends at {expected} m, not at the track length {} m", self.length));
        }
        Ok(())
    }
}

impl WinklerBeam {
    /// Assemble the banded matrices of the whole line over the free DOFs (O(n_elements)).
    pub fn assemble(spec: WinklerSpec) -> Result<Self, CoreError> {
        let cells = spec.n_elements;
        Self::assemble_part(spec, MeshPart::whole(cells))
    }

    /// Assemble one part of the line (cells = rail elements of `length / n_elements`): a
    /// co-moving window, or the line with absorbing layers beyond its ends.
    pub fn assemble_part(spec: WinklerSpec, part: MeshPart) -> Result<Self, CoreError> {
        spec.validate()?;
        part.validate(if spec.boundary == Boundary::Clamped { 2 } else { 1 })?;
        let n_el = part.count;
        if n_el > MAX_ELEMENTS {
            return Err(CoreError::input("track.n_elements", format!("the mesh has {n_el} elements, more than {MAX_ELEMENTS}")));
        }
        let l = spec.length / spec.n_elements as f64;
        let origin = part.first as f64 * l;
        let n_nodes = n_el + 1;
        let mut node_dofs = vec![[0i64; 2]; n_nodes];
        let joints = joints_on_mesh(&spec.joints, origin, l, n_nodes);
        let mut joint_dofs = Vec::with_capacity(joints.len());
        let mut next = 0i64;
        for (i, d) in node_dofs.iter_mut().enumerate() {
            let joint = joints.iter().find(|j| j.0 == i).map(|j| &j.1);
            let (left, right, after) = number_rail_node(joint, i == 0 || i == n_nodes - 1, spec.boundary == Boundary::Clamped, next);
            *d = left;
            if let Some(right) = right {
                joint_dofs.push((i, right));
            }
            next = after;
        }
        let n = next as usize;
        let p = HALF_BANDWIDTH;
        let (mut mass, mut damping, mut stiffness) = (SymBand::zeros(n, p), SymBand::zeros(n, p), SymBand::zeros(n, p));
        let mesh = RailMesh::new(spec.rail.element(l), n_el, origin, node_dofs, joint_dofs);
        let element = mesh.element;
        let kb = element.stiffness();
        let me = element.mass();
        let unit = element.shape_integral(0.0, l); // ∫ N^T N over a whole element
        let mu = spec.rail.retardation_time;
        let mut foundation_k = Vec::with_capacity(n_el);
        let mut foundation_c = Vec::with_capacity(n_el);
        // the foundation (line coordinates) and the layers' dashpot (mesh coordinates)
        let support = |x: f64| {
            let (k, c) = spec.foundation_at(x);
            (k, c + part.dashpot_at(x - origin, l))
        };
        let mut breaks: Vec<f64> = spec.breakpoints().into_iter().map(|x| x - origin).chain(part.breakpoints(l)).collect();
        breaks.sort_by(f64::total_cmp);
        let mut b0 = 0;
        for e in 0..n_el {
            let (x0, x1) = (e as f64 * l, (e + 1) as f64 * l);
            let (mut kf, mut cf) = ([0.0; 16], [0.0; 16]);
            // sub-intervals of the element on which the foundation has one formula
            while b0 < breaks.len() && breaks[b0] <= x0 {
                b0 += 1;
            }
            let mut a = x0;
            let mut bi = b0;
            while a < x1 - 1e-12 * l {
                let b = if bi < breaks.len() && breaks[bi] < x1 { breaks[bi] } else { x1 };
                bi += 1;
                if b <= a + 1e-12 * l {
                    continue;
                }
                let mid = 0.5 * (a + b);
                let (k_mid, c_mid) = support(origin + mid);
                let (k_a, c_a) = support(origin + a + 1e-9 * (b - a));
                let (k_b, c_b) = support(origin + b - 1e-9 * (b - a));
                if k_a == k_mid && k_b == k_mid && c_a == c_mid && c_b == c_mid {
                    // constant: the exact integral of N^T N
                    let integral = if a <= x0 + 1e-12 * l && b >= x1 - 1e-12 * l { unit } else { element.shape_integral(a - x0, b - x0) };
                    for k in 0..16 {
                        kf[k] += k_mid * integral[k];
                        cf[k] += c_mid * integral[k];
                    }
                } else {
                    // a ramp or a layer: 8-point Gauss on the sub-interval (exact for a linear
                    // ramp and the quadratic layer grading, 1e-12 for a cosine)
                    weighted_shape_integral(&element, a - x0, b - x0, |x| support(origin + x0 + x), &mut kf, &mut cf);
                }
                a = b;
            }
            // the layer's added rail retardation, kept with the element's own damping
            let mu_layer = part.retardation_of(x0, x1, l);
            for k in 0..16 {
                cf[k] += mu_layer * kb[k];
            }
            let d = mesh.element_dofs(e);
            for a in 0..4 {
                if d[a] < 0 {
                    continue;
                }
                for b in 0..4 {
                    if d[b] < 0 || d[b] > d[a] {
                        continue;
                    }
                    let (i, j) = (d[a] as usize, d[b] as usize);
                    let slot = i * (p + 1) + (j + p - i);
                    let k = a * 4 + b;
                    mass.data[slot] += me[k];
                    damping.data[slot] += cf[k] + mu * kb[k];
                    stiffness.data[slot] += kb[k] + kf[k];
                }
            }
            foundation_k.push(kf);
            foundation_c.push(cf);
        }
        mesh.joint_springs(&joints, |a, b, x| stiffness.data[a * (p + 1) + (b + p - a)] += x);
        let mut beam = WinklerBeam { spec, part, element_length: l, mass, damping, stiffness, mesh, foundation_k, foundation_c, moment_rows: Vec::new(), moment_runs: Vec::new(), consecutive: (0, 0, 0) };
        beam.moment_rows = (0..n_nodes).map(|node| beam.moment_row(node)).collect();
        // nodes 1..n_el-1 have consecutive element DOFs 2 apart in both boundary layouts
        let lo = (1..n_el).find(|&e| beam.moment_rows[e].1 != usize::MAX).unwrap_or(n_el);
        let mut hi = lo;
        while hi < n_el && beam.moment_rows[hi].1 == beam.moment_rows[lo].1 + 2 * (hi - lo) {
            hi += 1;
        }
        beam.consecutive = (lo, hi, if hi > lo { beam.moment_rows[lo].1 } else { 0 });
        let mut a = lo;
        while a < hi {
            let mut b = a + 1;
            while b < hi && beam.moment_rows[b].0 == beam.moment_rows[a].0 {
                b += 1;
            }
            beam.moment_runs.push((a, b, beam.moment_rows[a].0));
            a = b;
        }
        Ok(beam)
    }

    /// The recovery row of a node ([`RailMesh::moment_row`], foundation included), and its
    /// element's first free DOF when its four DOFs are consecutive (`usize::MAX` otherwise).
    fn moment_row(&self, node: usize) -> ([f64; 12], usize, [usize; 4]) {
        let (e, _, _) = self.mesh.moment_side(node);
        let row = self.mesh.moment_row(node, &self.element_matrices(e));
        let d = self.element_dofs(e);
        let consecutive = (0..4).all(|b| d[b] == d[0] + b as i64) && d[0] >= 0;
        (row.coef, if consecutive { d[0] as usize } else { usize::MAX }, row.dofs)
    }

    pub fn n_elements(&self) -> usize {
        self.mesh.n_elements
    }

    /// Free-DOF indices `[w1, ψ1, w2, ψ2]` of element `e`, -1 where constrained.
    pub fn element_dofs(&self, e: usize) -> [i64; 4] {
        self.mesh.element_dofs(e)
    }

    /// Stiffness, damping and mass matrices of element `e` (row-major 4 x 4).
    pub fn element_matrices(&self, e: usize) -> [[f64; 16]; 3] {
        let kb = self.mesh.element.stiffness();
        let me = self.mesh.element.mass();
        let mu = self.spec.rail.retardation_time;
        let mut k = kb;
        let mut c = [0.0; 16];
        for i in 0..16 {
            k[i] += self.foundation_k[e][i];
            c[i] = self.foundation_c[e][i] + mu * kb[i];
        }
        [k, c, me]
    }

    /// Bending moment at `node` from the equilibrium of one adjacent element ([`RailMesh::moment_row`]).
    fn recovered_moment(&self, node: usize, m: TrackMotion<'_>, loads: &[PointLoad]) -> f64 {
        let (coef, _, dofs) = self.moment_rows[node];
        self.mesh.recovered_moment(node, &MomentRow { coef, dofs }, m, loads)
    }
}

impl TrackModel for WinklerBeam {
    fn n_dof(&self) -> usize {
        self.mass.n
    }
    fn mass(&self) -> &SymBand {
        &self.mass
    }
    fn damping(&self) -> &SymBand {
        &self.damping
    }
    fn stiffness(&self) -> &SymBand {
        &self.stiffness
    }

    fn dof_position(&self, dof: usize) -> f64 {
        // two DOFs per node except at constrained ends: search the (monotone) node map
        let nd = &self.mesh.node_dofs;
        let (mut lo, mut hi) = (0usize, nd.len() - 1);
        while lo < hi {
            let mid = (lo + hi) / 2;
            let top = self.mesh.node_top_dof(mid);
            if top < dof as i64 {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        self.mesh.origin + lo as f64 * self.element_length
    }

    fn rail_point(&self, x: f64) -> RailPoint {
        self.mesh.rail_point(x)
    }

    fn extent(&self) -> (f64, f64) {
        (self.mesh.origin, self.mesh.origin + self.mesh.n_elements as f64 * self.element_length)
    }

    fn node_positions(&self) -> Vec<f64> {
        self.mesh.node_positions()
    }

    fn line(&self) -> LineMap {
        LineMap { node_offset: self.part.first, line_nodes: self.spec.n_elements + 1, node_spacing: self.element_length, support_offset: 0, line_supports: 0, support_spacing: 0.0 }
    }

    fn dof_keys(&self) -> Vec<DofKey> {
        let mut keys = vec![(0, 0); self.n_dof()];
        self.mesh.rail_dof_keys(&mut keys);
        keys
    }

    /// The foundation over `[x0, x1]` as links at 8-point Gauss points of every element piece
    /// between the foundation's breakpoints (exact for piecewise-constant and linear values).
    fn ground_links(&self, x0: f64, x1: f64) -> Vec<GroundLink> {
        let (l, origin) = (self.element_length, self.mesh.origin);
        let breaks = self.spec.breakpoints();
        let mut out = Vec::new();
        for e in 0..self.mesh.n_elements {
            let (a0, b0) = (origin + e as f64 * l, origin + (e + 1) as f64 * l);
            let (a, b) = (a0.max(x0), b0.min(x1));
            if b - a <= 1e-12 * l {
                continue;
            }
            let mut cuts = vec![a];
            cuts.extend(breaks.iter().copied().filter(|&x| x > a && x < b));
            cuts.push(b);
            for w in cuts.windows(2) {
                for (x, weight) in gauss8(w[0], w[1]) {
                    let (k, c) = self.spec.foundation_at(x);
                    // inside element e: its rail point
                    out.push(GroundLink { x, top: self.mesh.rail_point(x), stiffness: weight * k, damping: weight * c });
                }
            }
        }
        out
    }

    fn nodal_displacements(&self, u: &[f64], out: &mut [f64]) {
        self.mesh.nodal_displacements(u, out)
    }

    fn nodal_moments(&self, m: TrackMotion<'_>, loads: &[PointLoad], out: &mut [f64], _work: &mut Vec<f64>) {
        let n_el = self.mesh.n_elements;
        // the interior run of elements whose four DOFs are consecutive, two apart per element
        let (lo, hi, first) = self.consecutive;
        for &(a, b, ref c) in &self.moment_runs {
            run_sum(&mut out[a..b], c, first + 2 * (a - lo), m.u, m.v, m.a);
        }
        for node in (0..lo).chain(hi..=n_el) {
            let (coef, _, dofs) = self.moment_rows[node];
            out[node] = MomentRow { coef, dofs }.apply(m);
        }
        self.mesh.subtract_loads(loads, out);
    }

    fn node_at(&self, x: f64) -> Option<usize> {
        self.mesh.node_at(x)
    }

    fn moment_at(&self, x: f64, m: TrackMotion<'_>, loads: &[PointLoad]) -> f64 {
        match self.node_at(x) {
            Some(node) => self.recovered_moment(node, m, loads),
            None => self.mesh.moment_between(x, m, self.spec.rail.retardation_time),
        }
    }
}

simd_kernel! {
    /// `out[k] = sum_b c_b (u, v, a)[first + 2k + b]` (b = 0..4) for a run of nodes with the
    /// same coefficients whose element DOFs are consecutive; stride-2 loads vectorize as
    /// shuffles and the coefficients stay in registers.
    fn run_sum(out: &mut [f64], c: &[f64; 12], first: usize, u: &[f64], v: &[f64], a: &[f64]) {
        let n = out.len();
        let span = first..first + 2 * n + 2;
        let (u, v, a) = (&u[span.clone()], &v[span.clone()], &a[span]);
        for k in 0..n {
            let (i, j) = (2 * k, 2 * k + 2);
            out[k] = (c[0] * u[i] + c[1] * u[i + 1] + c[2] * u[j] + c[3] * u[j + 1])
                + (c[4] * v[i] + c[5] * v[i + 1] + c[6] * v[j] + c[7] * v[j + 1])
                + (c[8] * a[i] + c[9] * a[i + 1] + c[10] * a[j] + c[11] * a[j + 1]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::banded::BandCholesky;
    use crate::rail::RailBeam;

    fn spec(n_el: usize, k: f64, boundary: Boundary) -> WinklerSpec {
        WinklerSpec {
            length: n_el as f64 * 0.5,
            n_elements: n_el,
            rail: RailBeam::euler_bernoulli(1.28e7, 120.0, 1e-4),
            foundation: vec![FoundationSegment { start: 0.0, end: n_el as f64 * 0.25, stiffness: k, damping: 1e5, ramp: Ramp::Step }, FoundationSegment { start: n_el as f64 * 0.25, end: n_el as f64 * 0.5, stiffness: 2.0 * k, damping: 2e5, ramp: Ramp::Step }],
            boundary,
        joints: Vec::new(),
        }
    }

    #[test]
    fn static_point_load_on_a_clamped_beam_is_exact() {
        // no foundation: a clamped-clamped beam under P at a: w(a) = P a^3 b^3 / (3 EJ L^3)
        let mut s = spec(10, 0.0, Boundary::Clamped);
        for f in &mut s.foundation {
            f.stiffness = 0.0;
        }
        let beam = WinklerBeam::assemble(s.clone()).unwrap();
        let a = 1.5; // on a node: cubic elements give the exact nodal solution
        let p = beam.rail_point(a);
        let mut rhs = vec![0.0; beam.n_dof()];
        p.spread(1e5, &mut rhs);
        BandCholesky::factor(&beam.stiffness, "K").unwrap().solve_in_place(&mut rhs);
        let (l, b) = (s.length, s.length - a);
        let exact = 1e5 * a.powi(3) * b.powi(3) / (3.0 * s.rail.bending_stiffness * l.powi(3));
        assert!((p.value(&rhs) - exact).abs() < 1e-10 * exact, "{} vs {exact}", p.value(&rhs));
    }

    #[test]
    fn dof_layout_and_positions() {
        let beam = WinklerBeam::assemble(spec(8, 1e8, Boundary::Clamped)).unwrap();
        assert_eq!(beam.n_dof(), 2 * 7);
        for d in 0..beam.n_dof() {
            assert!((beam.dof_position(d) - (d / 2 + 1) as f64 * 0.5).abs() < 1e-12);
        }
        let pinned = WinklerBeam::assemble(spec(8, 1e8, Boundary::Pinned)).unwrap();
        assert_eq!(pinned.n_dof(), 2 * 7 + 2);
        assert_eq!(pinned.dof_position(0), 0.0);
        assert_eq!(pinned.dof_position(pinned.n_dof() - 1), 4.0);
        assert!(!beam.rail_point(-0.1).on_track() && beam.rail_point(0.0).on_track());
        assert_eq!(beam.rail_point(0.2).len, 2); // left node fully clamped
    }

    #[test]
    fn joints_keep_the_half_bandwidth_and_positive_definite_matrices() {
        use crate::banded::BandCholesky;
        for (kr, ks) in [(0.0, f64::INFINITY), (1e6, f64::INFINITY), (f64::INFINITY, 1e9), (0.0, 1e9), (f64::INFINITY, f64::INFINITY)] {
            let mut s = spec(12, 1e8, Boundary::Clamped);
            s.joints = vec![crate::rail::RailJoint { x: 3.0, rotational_stiffness: kr, shear_stiffness: ks }];
            let beam = WinklerBeam::assemble(s).unwrap();
            let extra = ks.is_finite() as usize + kr.is_finite() as usize;
            assert_eq!(beam.n_dof(), 2 * 11 + extra);
            assert_eq!(beam.mass.p, HALF_BANDWIDTH);
            BandCholesky::factor(&beam.mass, "mass").unwrap();
            BandCholesky::factor(&beam.stiffness, "stiffness").unwrap();
            // every DOF's position is its node's (the joint's copies at the joint)
            for d in 0..beam.n_dof() {
                let x = beam.dof_position(d);
                assert!((x / 0.5 - (x / 0.5).round()).abs() < 1e-12);
            }
            let at_joint = (0..beam.n_dof()).filter(|&d| (beam.dof_position(d) - 3.0).abs() < 1e-12).count();
            assert_eq!(at_joint, 2 + extra);
        }
    }

    #[test]
    fn nodal_displacements_are_each_nodes_own_dof_with_joints_and_either_end() {
        // runs of evenly spaced DOFs broken by a joint's extra DOFs and by constrained ends
        for boundary in [Boundary::Clamped, Boundary::Pinned] {
            for joints in [vec![], vec![crate::rail::RailJoint { x: 2.0, rotational_stiffness: 1e6, shear_stiffness: 1e9 }, crate::rail::RailJoint { x: 4.5, rotational_stiffness: 0.0, shear_stiffness: f64::INFINITY }]] {
                let mut s = spec(14, 1e8, boundary);
                s.joints = joints;
                let beam = WinklerBeam::assemble(s).unwrap();
                let u: Vec<f64> = (0..beam.n_dof()).map(|i| 1.0 + i as f64).collect();
                let mut out = vec![f64::NAN; beam.node_positions().len()];
                beam.nodal_displacements(&u, &mut out);
                for (k, d) in beam.mesh.node_dofs.iter().enumerate() {
                    assert_eq!(out[k], if d[0] >= 0 { u[d[0] as usize] } else { 0.0 }, "{boundary:?}, node {k}");
                }
            }
        }
    }

    #[test]
    fn nodal_moments_agree_with_the_single_node_recovery() {
        for boundary in [Boundary::Clamped, Boundary::Pinned] {
            let beam = WinklerBeam::assemble(spec(12, 1e8, boundary)).unwrap();
            let n = beam.n_dof();
            let u: Vec<f64> = (0..n).map(|i| 1e-4 * ((i as f64) * 0.7).sin()).collect();
            let v: Vec<f64> = (0..n).map(|i| 1e-2 * ((i as f64) * 0.3).cos()).collect();
            let a: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.9).sin()).collect();
            let m = TrackMotion { u: &u, v: &v, a: &a };
            let loads = [PointLoad { x: 1.3, force: 1e5 }, PointLoad { x: 5.9, force: 7e4 }];
            let mut all = vec![0.0; 13];
            beam.nodal_moments(m, &loads, &mut all, &mut Vec::new());
            let scale = all.iter().fold(1.0f64, |s, x| s.max(x.abs()));
            for node in 0..=12 {
                let one = beam.moment_at(node as f64 * 0.5, m, &loads);
                assert!((one - all[node]).abs() < 1e-9 * scale, "{boundary:?} {node}: {one} vs {}", all[node]);
            }
        }
    }
}
