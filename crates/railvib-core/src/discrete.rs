//! The discretely supported layered track (Zhai's model): the rail beam (both rails;
//! Euler–Bernoulli or Timoshenko elements, [`crate::rail`]) on supports every `spacing`
//! metres, each a rail pad (spring and dashpot) on a sleeper mass on ballast (spring and
//! dashpot, to a ballast mass or to rigid ground) on the subgrade (spring and dashpot), with
//! optional shear springs and dashpots between neighbouring ballast masses. Every value is per
//! support for the whole modelled beam.
//!
//! Support `i` sits at `(i + 1/2) spacing` on a rail node (`elements_per_spacing` is even);
//! the rail ends (clamped or pinned) lie midway between supports. DOFs are numbered along the
//! track, node by node: `w, ψ` of the rail node, then the sleeper and ballast of a support node,
//! which keeps the matrices banded (half-bandwidth 5, or `2 n + 2` with ballast shear
//! coupling for `n` elements per spacing). A hanging sleeper's (gap > 0) sleeper–ballast
//! contact is one-sided: it is left out of the matrices and solved with the wheel contacts.

use crate::banded::SymBand;
use crate::absorbing::MeshPart;
use crate::rail::{joints_on_mesh, number_rail_node, weighted_shape_integral, MomentRow, RailBeam, RailJoint, RailMesh};
use crate::track::{DofKey, GroundLink, LineMap, PointLoad, RailPoint, Support, TrackModel, TrackMotion};
use crate::winkler::{Boundary, MAX_ELEMENTS};
use crate::CoreError;

/// The layers of one support [N/m, N s/m, kg, m].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SupportLayers {
    pub pad_stiffness: f64,
    pub pad_damping: f64,
    pub sleeper_mass: f64,
    pub ballast_stiffness: f64,
    pub ballast_damping: f64,
    /// 0: no ballast DOF (the sleeper rests on the ballast spring on rigid ground).
    pub ballast_mass: f64,
    pub subgrade_stiffness: f64,
    pub subgrade_damping: f64,
    /// Shear coupling to the next support's ballast (the link uses the mean of the two).
    pub shear_stiffness: f64,
    pub shear_damping: f64,
    /// Void between sleeper and ballast [m] (> 0: a hanging sleeper).
    pub gap: f64,
    /// Rail pad mass [kg], lumped half on the rail at the support and half on the sleeper
    /// (0: a massless pad, the usual model).
    pub pad_mass: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteSpec {
    pub length: f64,
    pub spacing: f64,
    pub elements_per_spacing: usize,
    pub rail: RailBeam,
    /// One per support, `length / spacing` of them.
    pub supports: Vec<SupportLayers>,
    pub boundary: Boundary,
    /// Rail joints (hinges) at nodes of the line, in any order.
    pub joints: Vec<RailJoint>,
}

impl DiscreteSpec {
    pub fn n_supports(&self) -> usize {
        (self.length / self.spacing).round() as usize
    }

    pub fn validate(&self) -> Result<(), CoreError> {
        let bad = |name: &str, msg: String| Err(CoreError::input(name, msg));
        if !(self.length > 0.0 && self.length.is_finite()) {
            return bad("track.length", format!("{} must be positive and finite", self.length));
        }
        if !(self.spacing > 0.0 && self.spacing.is_finite()) {
            return bad("track.supports.spacing", format!("{} must be positive and finite", self.spacing));
        }
        let n = self.length / self.spacing;
        if (n - n.round()).abs() > 1e-9 * n.max(1.0) || n.round() < 2.0 {
            return bad("track.supports.spacing", format!("{} m must divide the track length {} m into at least 2 spacings", self.spacing, self.length));
        }
        let e = self.elements_per_spacing;
        if e < 2 || !e.is_multiple_of(2) {
            return bad("track.supports.elements_per_spacing", format!("{e} must be even and at least 2 (each support sits on the node midway through its spacing)"));
        }
        if (n.round() as usize).saturating_mul(e) > MAX_ELEMENTS {
            return bad("track.supports.elements_per_spacing", format!("gives more than {MAX_ELEMENTS} rail elements"));
        }
        if self.supports.len() != self.n_supports() {
            return bad("track.supports", format!("has {} supports, the track needs {} (one per spacing)", self.supports.len(), self.n_supports()));
        }
        if let Err((name, msg)) = self.rail.check() {
            return bad(name, msg);
        }
        let with_ballast = self.supports[0].ballast_mass > 0.0;
        for (i, s) in self.supports.iter().enumerate() {
            let v = [s.pad_stiffness, s.pad_damping, s.sleeper_mass, s.ballast_stiffness, s.ballast_damping, s.ballast_mass, s.subgrade_stiffness, s.subgrade_damping, s.shear_stiffness, s.shear_damping, s.gap, s.pad_mass];
            let name = format!("track.supports[{i}]");
            if v.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                return bad(&name, format!("{s:?}: every value must be finite and >= 0"));
            }
            if !(s.pad_stiffness > 0.0 && s.sleeper_mass > 0.0 && s.ballast_stiffness > 0.0) {
                return bad(&name, "pad stiffness, sleeper mass and ballast stiffness must be > 0".into());
            }
            if (s.ballast_mass > 0.0) != with_ballast {
                return bad(&name, "the ballast mass must be > 0 at every support or 0 at every support".into());
            }
            if with_ballast && !(s.subgrade_stiffness > 0.0) {
                return bad(&name, "a ballast mass needs a subgrade stiffness > 0".into());
            }
            if !with_ballast && (s.subgrade_stiffness > 0.0 || s.subgrade_damping > 0.0 || s.shear_stiffness > 0.0 || s.shear_damping > 0.0) {
                return bad(&name, "subgrade and ballast shear act on the ballast mass, which is 0 (no ballast DOF)".into());
            }
        }
        Ok(())
    }
}

#[derive(Clone, Debug)]
pub struct DiscreteTrack {
    pub spec: DiscreteSpec,
    /// The part of the line meshed (the whole line unless windowed or with absorbing ends).
    pub part: MeshPart,
    pub mesh: RailMesh,
    pub mass: SymBand,
    pub damping: SymBand,
    pub stiffness: SymBand,
    supports: Vec<Support>,
    hanging: Vec<usize>,
    dof_pos: Vec<f64>,
    /// An absorbing layer's damping matrix of every rail element (empty without layers).
    layer_c: Vec<[f64; 16]>,
    /// Moment recovery of every node: coefficients of `u`, `v`, `a` over its element's DOFs.
    moment_rows: Vec<MomentRow>,
}

/// Symmetric banded assembly by entries.
struct Assembly {
    p: usize,
    k: SymBand,
    c: SymBand,
    m: SymBand,
}

impl Assembly {
    #[inline]
    fn add(band: &mut SymBand, p: usize, i: usize, j: usize, x: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        debug_assert!(i - j <= p);
        band.data[i * (p + 1) + (j + p - i)] += x;
    }

    /// A spring `k` and dashpot `c` between DOFs `a` and `b` (`None`: rigid ground).
    fn link(&mut self, a: usize, b: Option<usize>, k: f64, c: f64) {
        let p = self.p;
        Self::add(&mut self.k, p, a, a, k);
        Self::add(&mut self.c, p, a, a, c);
        if let Some(b) = b {
            Self::add(&mut self.k, p, b, b, k);
            Self::add(&mut self.c, p, b, b, c);
            Self::add(&mut self.k, p, a, b, -k);
            Self::add(&mut self.c, p, a, b, -c);
        }
    }
}

impl DiscreteTrack {
    /// Assemble the whole line.
    pub fn assemble(spec: DiscreteSpec) -> Result<Self, CoreError> {
        let cells = spec.n_supports();
        Self::assemble_part(spec, MeshPart::whole(cells))
    }

    /// The layers of the line's support `g` (a support beyond the line's ends, in an
    /// absorbing layer, has the end support's layers, bonded).
    fn line_support(spec: &DiscreteSpec, g: i64) -> SupportLayers {
        let n = spec.supports.len() as i64;
        let s = spec.supports[g.clamp(0, n - 1) as usize];
        if (0..n).contains(&g) {
            s
        } else {
            SupportLayers { gap: 0.0, ..s }
        }
    }

    /// Assemble one part of the line (cells = support spacings): a co-moving window, or the
    /// line with absorbing layers beyond its ends.
    pub fn assemble_part(spec: DiscreteSpec, part: MeshPart) -> Result<Self, CoreError> {
        spec.validate()?;
        part.validate(2)?;
        let n_sup = part.count;
        let per = spec.elements_per_spacing;
        if n_sup.saturating_mul(per) > MAX_ELEMENTS {
            return Err(CoreError::input("track.supports.elements_per_spacing", format!("the mesh has more than {MAX_ELEMENTS} rail elements")));
        }
        let n_el = n_sup * per;
        let l = spec.spacing / per as f64;
        let origin = part.first as f64 * spec.spacing;
        let layers: Vec<SupportLayers> = (0..n_sup).map(|i| Self::line_support(&spec, part.first + i as i64)).collect();
        let n_nodes = n_el + 1;
        let with_ballast = layers[0].ballast_mass > 0.0;
        let mut node_dofs = vec![[-1i64; 2]; n_nodes];
        let mut sleeper = vec![0usize; n_sup];
        let mut ballast = vec![None; n_sup];
        let mut dof_pos = Vec::new();
        let joints = joints_on_mesh(&spec.joints, origin, l, n_nodes);
        let mut joint_dofs = Vec::with_capacity(joints.len());
        for (k, d) in node_dofs.iter_mut().enumerate() {
            let x = origin + k as f64 * l;
            let end = k == 0 || k == n_nodes - 1;
            let joint = joints.iter().find(|j| j.0 == k).map(|j| &j.1);
            let (left, right, after) = number_rail_node(joint, end, spec.boundary == Boundary::Clamped, dof_pos.len() as i64);
            *d = left;
            if let Some(right) = right {
                joint_dofs.push((k, right));
            }
            dof_pos.resize(after as usize, x);
            if k % per == per / 2 {
                let i = k / per;
                sleeper[i] = dof_pos.len();
                dof_pos.push(x);
                if with_ballast {
                    ballast[i] = Some(dof_pos.len());
                    dof_pos.push(x);
                }
            }
        }
        let n = dof_pos.len();
        let mesh = RailMesh::new(spec.rail.element(l), n_el, origin, node_dofs, joint_dofs);
        // half-bandwidth: rail elements, pads and ballast, and the ballast shear links
        let mut p = 0usize;
        for e in 0..n_el {
            let d: Vec<i64> = mesh.element_dofs(e).into_iter().filter(|&x| x >= 0).collect();
            if let (Some(lo), Some(hi)) = (d.iter().min(), d.iter().max()) {
                p = p.max((hi - lo) as usize);
            }
        }
        let shear = layers.iter().any(|s| s.shear_stiffness > 0.0 || s.shear_damping > 0.0);
        for i in 0..n_sup {
            let rail = mesh.node_dofs[i * per + per / 2][0] as usize;
            p = p.max(sleeper[i] - rail);
            if let Some(b) = ballast[i] {
                p = p.max(b - rail);
                if shear && i + 1 < n_sup {
                    p = p.max(ballast[i + 1].unwrap() - b);
                }
            }
        }
        let mut asm = Assembly { p, k: SymBand::zeros(n, p), c: SymBand::zeros(n, p), m: SymBand::zeros(n, p) };
        let (ke, me) = (mesh.element.stiffness(), mesh.element.mass());
        let mu = spec.rail.retardation_time;
        // an absorbing layer's damping of each rail element (empty without layers)
        let mut layer_c = Vec::new();
        if part.has_layers() {
            let h = spec.spacing;
            for e in 0..n_el {
                let (x0, x1) = (e as f64 * l, (e + 1) as f64 * l);
                let (mut unused, mut c) = ([0.0; 16], [0.0; 16]);
                weighted_shape_integral(&mesh.element, 0.0, l, |x| (0.0, part.dashpot_at(x0 + x, h)), &mut unused, &mut c);
                let mu_layer = part.retardation_of(x0, x1, h);
                layer_c.push(std::array::from_fn(|k| c[k] + mu_layer * ke[k]));
            }
        }
        for e in 0..n_el {
            let d = mesh.element_dofs(e);
            for a in 0..4 {
                for b in 0..=a {
                    if d[a] < 0 || d[b] < 0 {
                        continue;
                    }
                    let (i, j) = (d[a] as usize, d[b] as usize);
                    let extra = layer_c.get(e).map_or(0.0, |c: &[f64; 16]| c[a * 4 + b]);
                    Assembly::add(&mut asm.k, p, i, j, ke[a * 4 + b]);
                    Assembly::add(&mut asm.c, p, i, j, mu * ke[a * 4 + b] + extra);
                    Assembly::add(&mut asm.m, p, i, j, me[a * 4 + b]);
                }
            }
        }
        mesh.joint_springs(&joints, |a, b, x| Assembly::add(&mut asm.k, p, a, b, x));
        let mut supports = Vec::with_capacity(n_sup);
        let mut hanging = Vec::new();
        for (i, s) in layers.iter().enumerate() {
            let node = i * per + per / 2;
            let rail = mesh.node_dofs[node][0] as usize;
            asm.link(rail, Some(sleeper[i]), s.pad_stiffness, s.pad_damping);
            Assembly::add(&mut asm.m, p, sleeper[i], sleeper[i], s.sleeper_mass + 0.5 * s.pad_mass);
            if s.pad_mass > 0.0 {
                // the pad's other half moves with the rail's foot at the support
                Assembly::add(&mut asm.m, p, rail, rail, 0.5 * s.pad_mass);
            }
            if s.gap > 0.0 {
                hanging.push(i);
            } else {
                asm.link(sleeper[i], ballast[i], s.ballast_stiffness, s.ballast_damping);
            }
            if let Some(b) = ballast[i] {
                Assembly::add(&mut asm.m, p, b, b, s.ballast_mass);
                asm.link(b, None, s.subgrade_stiffness, s.subgrade_damping);
                if i + 1 < n_sup {
                    let next = &layers[i + 1];
                    let (kw, cw) = (0.5 * (s.shear_stiffness + next.shear_stiffness), 0.5 * (s.shear_damping + next.shear_damping));
                    if kw > 0.0 || cw > 0.0 {
                        asm.link(b, ballast[i + 1], kw, cw);
                    }
                }
            }
            supports.push(Support {
                x: origin + node as f64 * l,
                rail,
                sleeper: sleeper[i],
                ballast: ballast[i],
                pad_stiffness: s.pad_stiffness,
                pad_damping: s.pad_damping,
                ballast_stiffness: s.ballast_stiffness,
                ballast_damping: s.ballast_damping,
                gap: s.gap,
            });
        }
        let mut t = DiscreteTrack { spec, part, mesh, mass: asm.m, damping: asm.c, stiffness: asm.k, supports, hanging, dof_pos, layer_c, moment_rows: Vec::new() };
        t.moment_rows = (0..n_nodes).map(|node| t.moment_row(node)).collect();
        Ok(t)
    }

    /// The rail element matrices `K_e`, `C_e = mu K_e` (plus an absorbing layer's damping),
    /// `M_e` of element `e`.
    pub fn element_matrices(&self, e: usize) -> [[f64; 16]; 3] {
        let k = self.mesh.element.stiffness();
        let mu = self.spec.rail.retardation_time;
        let extra = self.layer_c.get(e).copied().unwrap_or([0.0; 16]);
        [k, std::array::from_fn(|i| mu * k[i] + extra[i]), self.mesh.element.mass()]
    }

    /// Node `node`'s moment-recovery row (the rail element alone: the supports act at nodes).
    fn moment_row(&self, node: usize) -> MomentRow {
        let (e, _, _) = self.mesh.moment_side(node);
        self.mesh.moment_row(node, &self.element_matrices(e))
    }
}

impl TrackModel for DiscreteTrack {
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
        self.dof_pos[dof]
    }
    fn rail_point(&self, x: f64) -> RailPoint {
        self.mesh.rail_point(x)
    }
    fn extent(&self) -> (f64, f64) {
        (self.mesh.origin, self.mesh.origin + self.part.count as f64 * self.spec.spacing)
    }
    fn node_positions(&self) -> Vec<f64> {
        self.mesh.node_positions()
    }
    fn line(&self) -> LineMap {
        let per = self.spec.elements_per_spacing;
        let n = self.spec.n_supports();
        LineMap { node_offset: self.part.first * per as i64, line_nodes: n * per + 1, node_spacing: self.mesh.element.l, support_offset: self.part.first, line_supports: n, support_spacing: self.spec.spacing }
    }
    fn dof_keys(&self) -> Vec<DofKey> {
        let mut keys = vec![(0, 0); self.n_dof()];
        self.mesh.rail_dof_keys(&mut keys);
        let (per, g0) = (self.spec.elements_per_spacing as i64, self.mesh.node_offset());
        for (i, s) in self.supports.iter().enumerate() {
            let node = g0 + i as i64 * per + per / 2;
            keys[s.sleeper] = (node, 2);
            if let Some(b) = s.ballast {
                keys[b] = (node, 3);
            }
        }
        keys
    }
    fn nodal_displacements(&self, u: &[f64], out: &mut [f64]) {
        self.mesh.nodal_displacements(u, out)
    }
    fn nodal_moments(&self, m: TrackMotion<'_>, loads: &[PointLoad], out: &mut [f64], _work: &mut Vec<f64>) {
        for (o, row) in out.iter_mut().zip(&self.moment_rows) {
            *o = row.apply(m);
        }
        self.mesh.subtract_loads(loads, out);
    }
    fn node_at(&self, x: f64) -> Option<usize> {
        self.mesh.node_at(x)
    }
    fn moment_at(&self, x: f64, m: TrackMotion<'_>, loads: &[PointLoad]) -> f64 {
        match self.node_at(x) {
            Some(node) => self.mesh.recovered_moment(node, &self.moment_rows[node], m, loads),
            None => self.mesh.moment_between(x, m, self.spec.rail.retardation_time),
        }
    }
    fn supports(&self) -> &[Support] {
        &self.supports
    }
    fn hanging(&self) -> &[usize] {
        &self.hanging
    }
    fn line_support_gap(&self, g: usize) -> f64 {
        self.spec.supports.get(g).map_or(0.0, |s| s.gap)
    }
    /// Each support's lowest layer in `[x0, x1]`: the subgrade under a ballast mass, else the
    /// ballast spring under the sleeper (a hanging sleeper's is its contact, not a link).
    fn ground_links(&self, x0: f64, x1: f64) -> Vec<GroundLink> {
        let tol = 1e-9 * self.spec.spacing;
        let mut out = Vec::new();
        for (i, s) in self.supports.iter().enumerate() {
            if s.x < x0 - tol || s.x > x1 + tol {
                continue;
            }
            let layers = Self::line_support(&self.spec, self.part.first + i as i64);
            let (dof, k, c) = match s.ballast {
                Some(b) => (b, layers.subgrade_stiffness, layers.subgrade_damping),
                None if s.gap > 0.0 => continue,
                None => (s.sleeper, layers.ballast_stiffness, layers.ballast_damping),
            };
            let mut top = RailPoint { x: s.x, len: 1, ..Default::default() };
            top.dofs[0] = dof;
            top.n[0] = 1.0;
            out.push(GroundLink { x: s.x, top, stiffness: k, damping: c });
        }
        out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::banded::BandCholesky;

    pub(crate) fn layers(gap: f64, ballast_mass: f64, shear: f64) -> SupportLayers {
        SupportLayers {
            pad_stiffness: 1.3e8,
            pad_damping: 1.5e5,
            sleeper_mass: 251.0,
            ballast_stiffness: 2.7e8,
            ballast_damping: 1.2e5,
            ballast_mass,
            subgrade_stiffness: if ballast_mass > 0.0 { 1.5e8 } else { 0.0 },
            subgrade_damping: if ballast_mass > 0.0 { 6e4 } else { 0.0 },
            shear_stiffness: shear,
            shear_damping: 0.0,
            gap,
            pad_mass: 0.0,
        }
    }

    pub(crate) fn spec(n_sup: usize, per: usize, supports: Vec<SupportLayers>) -> DiscreteSpec {
        DiscreteSpec { length: 0.6 * n_sup as f64, spacing: 0.6, elements_per_spacing: per, rail: RailBeam::euler_bernoulli(1.32e7, 121.0, 0.0), supports, boundary: Boundary::Clamped, joints: Vec::new() }
    }

    #[test]
    fn nodal_displacements_are_each_rail_nodes_own_dof() {
        // rail DOFs interleaved with sleeper (and ballast) DOFs: runs of another stride
        for (per, ballast_mass) in [(2, 0.0), (4, 0.0), (4, 500.0)] {
            let beam = DiscreteTrack::assemble(spec(10, per, vec![layers(0.0, ballast_mass, 0.0); 10])).unwrap();
            let u: Vec<f64> = (0..beam.n_dof()).map(|i| 1.0 + i as f64).collect();
            let mut out = vec![f64::NAN; beam.node_positions().len()];
            beam.nodal_displacements(&u, &mut out);
            let direct: Vec<f64> = beam.mesh.node_dofs.iter().map(|d| if d[0] >= 0 { u[d[0] as usize] } else { 0.0 }).collect();
            assert_eq!(out, direct, "{per} elements per spacing, ballast mass {ballast_mass}");
        }
    }

    #[test]
    fn layout_bandwidth_and_positions() {
        let t = DiscreteTrack::assemble(spec(10, 4, vec![layers(0.0, 500.0, 0.0); 10])).unwrap();
        // 41 nodes, 39 free rail nodes x 2 + 10 x (sleeper, ballast)
        assert_eq!(t.n_dof(), 78 + 20);
        assert_eq!(t.mass.p, 5);
        let with_shear = DiscreteTrack::assemble(spec(10, 4, vec![layers(0.0, 500.0, 8e7); 10])).unwrap();
        assert_eq!(with_shear.mass.p, 10);
        for (i, s) in t.supports().iter().enumerate() {
            assert!((s.x - 0.6 * (i as f64 + 0.5)).abs() < 1e-12);
            assert_eq!(t.dof_position(s.sleeper), s.x);
            assert_eq!(t.dof_position(s.rail), s.x);
        }
        for d in 1..t.n_dof() {
            assert!(t.dof_position(d) >= t.dof_position(d - 1));
        }
    }

    #[test]
    fn static_equilibrium_and_support_forces() {
        // a static load on the rail: the pad forces add up to it, and so do the ballast forces
        // (the track is long enough for the clamped ends to carry nothing): each sleeper is in
        // equilibrium between its pad and the ballast
        for (mb, shear) in [(0.0, 0.0), (500.0, 0.0), (500.0, 8e7)] {
            let t = DiscreteTrack::assemble(spec(80, 4, vec![layers(0.0, mb, shear); 80])).unwrap();
            let mut u = vec![0.0; t.n_dof()];
            t.rail_point(23.97).spread(1e5, &mut u);
            BandCholesky::factor(&t.stiffness, "K").unwrap().solve_in_place(&mut u);
            let z = vec![0.0; t.n_dof()];
            let m = TrackMotion { u: &u, v: &z, a: &z };
            let pads: f64 = t.supports().iter().map(|s| s.pad_force(m)).sum();
            let ballast: f64 = t.supports().iter().map(|s| s.ballast_force(m)).sum();
            assert!((pads - 1e5).abs() < 1e-6 * 1e5, "{pads}");
            assert!((ballast - 1e5).abs() < 1e-6 * 1e5, "{ballast}");
            for s in t.supports() {
                let pad = s.pad_force(m);
                let (d, _) = s.ballast_compression(m);
                assert!((pad - s.ballast_stiffness * d).abs() < 1e-6 * 1e5, "each sleeper in equilibrium");
            }
        }
    }

    #[test]
    fn hanging_supports_are_left_out_of_the_matrices() {
        let mut sup = vec![layers(0.0, 0.0, 0.0); 6];
        sup[2].gap = 1e-3;
        let t = DiscreteTrack::assemble(spec(6, 2, sup)).unwrap();
        assert_eq!(t.hanging(), &[2]);
        let s = t.supports()[2];
        // the sleeper's stiffness is the pad's only
        assert!((t.stiffness.get(s.sleeper, s.sleeper) - 1.3e8).abs() < 1e-6);
        let law = s.contact_law().unwrap();
        assert_eq!(law.eval(-1e-4, 0.0).force, 0.0);
        assert!((law.eval(1e-4, 0.0).force - 2.7e8 * 1e-4).abs() < 1e-6);
    }

    #[test]
    fn malformed_specs_name_the_field() {
        let name = |s: DiscreteSpec| match DiscreteTrack::assemble(s) {
            Err(CoreError::Input { name, .. }) => name,
            other => panic!("{:?}", other.err()),
        };
        assert_eq!(name(spec(6, 3, vec![layers(0.0, 0.0, 0.0); 6])), "track.supports.elements_per_spacing");
        assert_eq!(name(spec(6, 2, vec![layers(0.0, 0.0, 0.0); 5])), "track.supports");
        let mut mixed = vec![layers(0.0, 500.0, 0.0); 6];
        mixed[3] = layers(0.0, 0.0, 0.0);
        assert_eq!(name(spec(6, 2, mixed)), "track.supports[3]");
    }
}
