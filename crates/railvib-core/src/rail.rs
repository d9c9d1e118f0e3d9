//! The rail beam and its two-node element, shared by every track model.
//!
//! * Euler–Bernoulli: cubic Hermite shapes, the classical stiffness and consistent mass.
//! * Timoshenko: the *interdependent interpolation element* (IIE; Reddy 1997, Friedman &
//!   Kosmatka 1993). Its displacement shapes are the cubics that solve the homogeneous
//!   Timoshenko equations (so the element is exact for end loads, and the shear strain is
//!   constant over it), with the shear parameter `Φ = 12 EJ / (κ G A l²)`. Because the shapes
//!   depend on `Φ`, a slender element (`Φ → 0`) becomes the Hermite element exactly: there is
//!   no shear locking, unlike equal-order linear interpolation. The mass matrix holds the
//!   translational `m ∫ N_wᵀ N_w` and the rotary `ρJ ∫ N_ψᵀ N_ψ` parts (4-point Gauss, exact).
//!
//! Element DOFs `[w1, ψ1, w2, ψ2]`: `ψ` is the rotation of the cross-section (`w'` for
//! Euler–Bernoulli). Displacements are positive downward. Kelvin–Voigt rail damping is
//! `mu K_e` (bending and shear).

use crate::shape::{hermite, locate, Shape};
use crate::track::{PointLoad, RailPoint, TrackMotion};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RailTheory {
    EulerBernoulli,
    /// `shear_stiffness = κ G A`, `rotary_inertia = ρ J` per unit length (all rails).
    Timoshenko { shear_stiffness: f64, rotary_inertia: f64 },
}

/// The rail beam (all rails of the model in parallel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RailBeam {
    /// `EJ` [N m²].
    pub bending_stiffness: f64,
    /// `m` [kg/m].
    pub mass_per_length: f64,
    /// Kelvin–Voigt retardation time `mu` [s].
    pub retardation_time: f64,
    pub theory: RailTheory,
}

impl RailBeam {
    pub fn euler_bernoulli(bending_stiffness: f64, mass_per_length: f64, retardation_time: f64) -> Self {
        RailBeam { bending_stiffness, mass_per_length, retardation_time, theory: RailTheory::EulerBernoulli }
    }

    /// `Err((field, message))` for a value out of range.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (name, x) in [("track.bending_stiffness", self.bending_stiffness), ("track.mass_per_length", self.mass_per_length)] {
            if !(x > 0.0 && x.is_finite()) {
                return Err((name, format!("{x} must be positive and finite")));
            }
        }
        if !(self.retardation_time >= 0.0 && self.retardation_time.is_finite()) {
            return Err(("track.retardation_time", format!("{} must be >= 0 and finite", self.retardation_time)));
        }
        if let RailTheory::Timoshenko { shear_stiffness, rotary_inertia } = self.theory {
            if !(shear_stiffness > 0.0 && shear_stiffness.is_finite()) {
                return Err(("track.shear_stiffness", format!("{shear_stiffness} must be positive and finite")));
            }
            if !(rotary_inertia >= 0.0 && rotary_inertia.is_finite()) {
                return Err(("track.rotary_inertia", format!("{rotary_inertia} must be >= 0 and finite")));
            }
        }
        Ok(())
    }

    pub fn element(&self, l: f64) -> RailElement {
        let (phi, rho_j) = match self.theory {
            RailTheory::EulerBernoulli => (0.0, 0.0),
            RailTheory::Timoshenko { shear_stiffness, rotary_inertia } => (12.0 * self.bending_stiffness / (shear_stiffness * l * l), rotary_inertia),
        };
        RailElement { l, ej: self.bending_stiffness, m: self.mass_per_length, phi, rho_j }
    }
}

/// One rail element of length `l`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RailElement {
    pub l: f64,
    pub ej: f64,
    pub m: f64,
    /// Shear parameter `Φ = 12 EJ / (κ G A l²)` (0: Euler–Bernoulli).
    pub phi: f64,
    /// Rotary inertia `ρJ` per unit length (0: Euler–Bernoulli).
    pub rho_j: f64,
}

const GAUSS4_X: [f64; 4] = [-0.861_136_311_594_052_6, -0.339_981_043_584_856_3, 0.339_981_043_584_856_3, 0.861_136_311_594_052_6];
const GAUSS4_W: [f64; 4] = [0.347_854_845_137_453_9, 0.652_145_154_862_546_1, 0.652_145_154_862_546_1, 0.347_854_845_137_453_9];

impl RailElement {
    /// Displacement shapes `N_w` at `xi` in [0, 1] and their x-derivatives.
    #[inline(always)]
    pub fn shape(&self, xi: f64) -> Shape {
        let (l, p) = (self.l, self.phi);
        if p == 0.0 {
            return hermite(xi, l);
        }
        let mu = 1.0 / (1.0 + p);
        let (x2, x3) = (xi * xi, xi * xi * xi);
        Shape {
            n: [
                mu * (1.0 - 3.0 * x2 + 2.0 * x3 + p * (1.0 - xi)),
                mu * l * (xi - 2.0 * x2 + x3 + 0.5 * p * (xi - x2)),
                mu * (3.0 * x2 - 2.0 * x3 + p * xi),
                mu * l * (x3 - x2 + 0.5 * p * (x2 - xi)),
            ],
            dn: [
                mu * (6.0 * x2 - 6.0 * xi - p) / l,
                mu * (1.0 - 4.0 * xi + 3.0 * x2 + 0.5 * p * (1.0 - 2.0 * xi)),
                mu * (6.0 * xi - 6.0 * x2 + p) / l,
                mu * (3.0 * x2 - 2.0 * xi + 0.5 * p * (2.0 * xi - 1.0)),
            ],
            // w'' = ψ' in this element (the shear strain is constant)
            ddn: [mu * (12.0 * xi - 6.0) / (l * l), mu * (6.0 * xi - 4.0 - p) / l, mu * (6.0 - 12.0 * xi) / (l * l), mu * (6.0 * xi - 2.0 + p) / l],
        }
    }

    /// Rotation shapes `N_ψ` at `xi` (`N_w'` for Euler–Bernoulli).
    #[inline]
    pub fn rotation_shape(&self, xi: f64) -> [f64; 4] {
        let (l, p) = (self.l, self.phi);
        let mu = 1.0 / (1.0 + p);
        let x2 = xi * xi;
        [mu * 6.0 * (x2 - xi) / l, mu * (1.0 - 4.0 * xi + 3.0 * x2 + p * (1.0 - xi)), mu * 6.0 * (xi - x2) / l, mu * (3.0 * x2 - 2.0 * xi + p * xi)]
    }

    /// `EJ / ((1 + Φ) l³) [[12, 6l, -12, 6l], [6l, (4+Φ)l², -6l, (2-Φ)l²], ...]` (bending and
    /// shear; Euler–Bernoulli at `Φ = 0`).
    pub fn stiffness(&self) -> [f64; 16] {
        let (l, p) = (self.l, self.phi);
        let c = self.ej / ((1.0 + p) * l * l * l);
        let (a, b) = (6.0 * l, l * l);
        let (d, o) = ((4.0 + p) * b, (2.0 - p) * b);
        [12.0, a, -12.0, a, a, d, -a, o, -12.0, -a, 12.0, -a, a, o, -a, d].map(|x| c * x)
    }

    /// Consistent mass: `m l / 420 [[156, 22l, 54, -13l], ...]` for Euler–Bernoulli, else
    /// `∫ m N_wᵀ N_w + ρJ N_ψᵀ N_ψ dx` by 4-point Gauss (exact for these degrees).
    pub fn mass(&self) -> [f64; 16] {
        let l = self.l;
        if self.phi == 0.0 && self.rho_j == 0.0 {
            let c = self.m * l / 420.0;
            let b = l * l;
            return [156.0, 22.0 * l, 54.0, -13.0 * l, 22.0 * l, 4.0 * b, 13.0 * l, -3.0 * b, 54.0, 13.0 * l, 156.0, -22.0 * l, -13.0 * l, -3.0 * b, -22.0 * l, 4.0 * b].map(|x| c * x);
        }
        let mut out = [0.0; 16];
        for q in 0..4 {
            let xi = 0.5 * (GAUSS4_X[q] + 1.0);
            let (n, r) = (self.shape(xi).n, self.rotation_shape(xi));
            let w = 0.5 * GAUSS4_W[q] * l;
            for i in 0..4 {
                for j in 0..4 {
                    out[i * 4 + j] += w * (self.m * n[i] * n[j] + self.rho_j * r[i] * r[j]);
                }
            }
        }
        out
    }

    /// `∫_a^b N_wᵀ N_w dx` over the local sub-interval `[a, b]` (4-point Gauss: exact).
    pub fn shape_integral(&self, a: f64, b: f64) -> [f64; 16] {
        let mut out = [0.0; 16];
        for q in 0..4 {
            let x = a + (b - a) * 0.5 * (GAUSS4_X[q] + 1.0);
            let n = self.shape(x / self.l).n;
            let w = 0.5 * GAUSS4_W[q] * (b - a);
            for i in 0..4 {
                for j in 0..4 {
                    out[i * 4 + j] += w * n[i] * n[j];
                }
            }
        }
        out
    }
}

/// The 8-point Gauss–Legendre points and weights on `[a, b]`.
pub fn gauss8(a: f64, b: f64) -> impl Iterator<Item = (f64, f64)> {
    const X: [f64; 8] = [-0.960_289_856_497_536_2, -0.796_666_477_413_626_7, -0.525_532_409_916_329, -0.183_434_642_495_649_8, 0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_2];
    const W: [f64; 8] = [0.101_228_536_290_376_3, 0.222_381_034_453_374_5, 0.313_706_645_877_887_3, 0.362_683_783_378_362, 0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];
    (0..8).map(move |q| (a + (b - a) * 0.5 * (X[q] + 1.0), 0.5 * W[q] * (b - a)))
}

/// `∫_a^b k(x) N^T N dx` and `∫_a^b c(x) N^T N dx` added to `kf`, `cf` (8-point Gauss–Legendre).
pub fn weighted_shape_integral(el: &RailElement, a: f64, b: f64, kc: impl Fn(f64) -> (f64, f64), kf: &mut [f64; 16], cf: &mut [f64; 16]) {
    for (x, w) in gauss8(a, b) {
        let n = el.shape(x / el.l).n;
        let (k, c) = kc(x);
        for i in 0..4 {
            for j in 0..4 {
                kf[i * 4 + j] += w * k * n[i] * n[j];
                cf[i * 4 + j] += w * c * n[i] * n[j];
            }
        }
    }
}

/// A rail joint at a node of the line: a hinge between the rail ends left and right of `x`
/// with a rotational spring (`rotational_stiffness` [N m/rad] between their rotations; 0: a
/// free hinge, infinite: continuous) and a shear spring (`shear_stiffness` [N/m] between their
/// displacements; infinite: no slip).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RailJoint {
    pub x: f64,
    pub rotational_stiffness: f64,
    pub shear_stiffness: f64,
}

impl RailJoint {
    /// Number a joint node's DOFs from `next` (an interior node: `w` and `ψ` free): the left
    /// and right rail ends' `[w, ψ]` (a tied component, of infinite stiffness, shared) and the
    /// next free index. The order keeps each element's four DOFs within 3 of each other (a
    /// shared `w` comes after the left end's `ψ`), so that the half-bandwidth stays 3.
    pub fn number(&self, n: i64) -> ([i64; 2], [i64; 2], i64) {
        match (self.shear_stiffness.is_finite(), self.rotational_stiffness.is_finite()) {
            (true, true) => ([n, n + 1], [n + 2, n + 3], n + 4),
            (false, true) => ([n + 1, n], [n + 1, n + 2], n + 3),
            (true, false) => ([n, n + 1], [n + 2, n + 1], n + 3),
            (false, false) => ([n, n + 1], [n, n + 1], n + 2),
        }
    }

    /// Add the joint's springs between the left and right copies to a stiffness matrix through
    /// `add(i, j, value)` (both triangles' entries, each once).
    pub fn springs(&self, left: [i64; 2], right: [i64; 2], mut add: impl FnMut(usize, usize, f64)) {
        for (slot, k) in [(0, self.shear_stiffness), (1, self.rotational_stiffness)] {
            let (a, b) = (left[slot], right[slot]);
            if a >= 0 && b >= 0 && a != b && k > 0.0 {
                let (a, b) = (a as usize, b as usize);
                add(a, a, k);
                add(b, b, k);
                add(b.max(a), b.min(a), -k);
            }
        }
    }
}

/// Number one rail node's DOFs from `next`: `[w, ψ]` (-1 where held: `w` at an end node,
/// `ψ` too at a clamped one), at a joint also the right rail end's, and the next free index.
pub fn number_rail_node(joint: Option<&RailJoint>, end: bool, clamped: bool, next: i64) -> ([i64; 2], Option<[i64; 2]>, i64) {
    if let Some(j) = joint {
        let (left, right, after) = j.number(next);
        return (left, Some(right), after);
    }
    let (mut d, mut n) = ([-1i64; 2], next);
    if !end {
        d[0] = n;
        n += 1;
    }
    if !(end && clamped) {
        d[1] = n;
        n += 1;
    }
    (d, None, n)
}

/// The line nodes of the joints a mesh of nodes every `l` from `origin` (n_nodes of them) has
/// strictly inside it: `(mesh node, joint)` in order.
pub fn joints_on_mesh(joints: &[RailJoint], origin: f64, l: f64, n_nodes: usize) -> Vec<(usize, RailJoint)> {
    let mut out: Vec<(usize, RailJoint)> = joints
        .iter()
        .filter_map(|j| {
            let k = ((j.x - origin) / l).round();
            (k >= 1.0 && (k as usize) + 1 < n_nodes).then_some((k as usize, *j))
        })
        .collect();
    out.sort_by_key(|e| e.0);
    out
}

/// A uniform mesh of rail elements over `[origin, origin + n_elements l]` and its node-to-DOF
/// map: the part of a track model that says where a wheel acts on the rail. Positions are the
/// line's: `origin` is where the mesh's first node lies on it (negative in an absorbing layer
/// before the line's start, or anywhere along it for a co-moving window).
#[derive(Clone, Debug)]
pub struct RailMesh {
    pub element: RailElement,
    pub n_elements: usize,
    pub origin: f64,
    /// `[w, ψ]` free-DOF index of every node, -1 where constrained (at a joint: the rail end
    /// left of it).
    pub node_dofs: Vec<[i64; 2]>,
    /// The rail ends right of the joints: `(node, [w, ψ])` in node order (the element starting
    /// at the node takes them).
    pub joint_dofs: Vec<(usize, [i64; 2])>,
    /// The nodes' displacement DOFs as runs `(first node, nodes, first DOF, stride)` of
    /// evenly spaced DOFs (constrained nodes in none): the nodal displacements a strided copy.
    w_runs: Vec<(usize, usize, usize, usize)>,
}

impl RailMesh {
    pub fn new(element: RailElement, n_elements: usize, origin: f64, node_dofs: Vec<[i64; 2]>, joint_dofs: Vec<(usize, [i64; 2])>) -> Self {
        let mut w_runs: Vec<(usize, usize, usize, usize)> = Vec::new();
        for (k, d) in node_dofs.iter().enumerate() {
            let Ok(dof) = usize::try_from(d[0]) else { continue };
            match w_runs.last_mut() {
                // the next node of the run, its DOF one stride on
                Some((first, count, base, stride)) if *first + *count == k && (*count == 1 && dof > *base || *count > 1 && dof == *base + *count * *stride) => {
                    if *count == 1 {
                        *stride = dof - *base;
                    }
                    *count += 1;
                }
                _ => w_runs.push((k, 1, dof, 1)),
            }
        }
        RailMesh { element, n_elements, origin, node_dofs, joint_dofs, w_runs }
    }

    pub fn element_length(&self) -> f64 {
        self.element.l
    }

    /// Free-DOF indices `[w1, ψ1, w2, ψ2]` of element `e`, -1 where constrained.
    #[inline]
    pub fn element_dofs(&self, e: usize) -> [i64; 4] {
        let (mut a, b) = (self.node_dofs[e], self.node_dofs[e + 1]);
        if !self.joint_dofs.is_empty() {
            if let Ok(i) = self.joint_dofs.binary_search_by_key(&e, |j| j.0) {
                a = self.joint_dofs[i].1;
            }
        }
        [a[0], a[1], b[0], b[1]]
    }

    /// Add the springs of `joints` (as `joints_on_mesh` gives them, one per entry of
    /// `joint_dofs`) between each joint's rail ends through `add(i, j, value)`.
    pub fn joint_springs(&self, joints: &[(usize, RailJoint)], mut add: impl FnMut(usize, usize, f64)) {
        for ((k, j), (_, right)) in joints.iter().zip(&self.joint_dofs) {
            j.springs(self.node_dofs[*k], *right, &mut add);
        }
    }

    /// The highest free DOF index at node `k` (both rail ends at a joint; -1 if none).
    pub fn node_top_dof(&self, k: usize) -> i64 {
        let d = self.node_dofs[k];
        let mut top = d[0].max(d[1]);
        if let Ok(i) = self.joint_dofs.binary_search_by_key(&k, |j| j.0) {
            top = top.max(self.joint_dofs[i].1[0]).max(self.joint_dofs[i].1[1]);
        }
        top
    }

    #[inline]
    pub fn locate(&self, x: f64) -> Option<(usize, f64)> {
        locate(x - self.origin, self.element.l, self.n_elements)
    }

    #[inline]
    pub fn rail_point(&self, x: f64) -> RailPoint {
        let Some((e, xi)) = self.locate(x) else {
            return RailPoint::rigid(x);
        };
        let s = self.element.shape(xi);
        let dofs = self.element_dofs(e);
        let mut p = RailPoint::rigid(x);
        for k in 0..4 {
            if dofs[k] >= 0 {
                let i = p.len;
                p.dofs[i] = dofs[k] as usize;
                p.n[i] = s.n[k];
                p.dn[i] = s.dn[k];
                p.ddn[i] = s.ddn[k];
                p.len += 1;
            }
        }
        p
    }

    pub fn node_positions(&self) -> Vec<f64> {
        (0..=self.n_elements).map(|i| self.origin + i as f64 * self.element.l).collect()
    }

    /// The line node of the mesh's first node.
    pub fn node_offset(&self) -> i64 {
        (self.origin / self.element.l).round() as i64
    }

    /// The keys of the rail DOFs (`(line node, 0 | 1)`), written into `keys[dof]`.
    pub fn rail_dof_keys(&self, keys: &mut [crate::track::DofKey]) {
        let g0 = self.node_offset();
        for (k, d) in self.node_dofs.iter().enumerate() {
            for (slot, &dof) in d.iter().enumerate() {
                if dof >= 0 {
                    keys[dof as usize] = (g0 + k as i64, slot as u8);
                }
            }
        }
        // the rail ends right of the joints (where not tied to the left ones)
        for &(k, d) in &self.joint_dofs {
            for (slot, &dof) in d.iter().enumerate() {
                if dof >= 0 && dof != self.node_dofs[k][slot] {
                    keys[dof as usize] = (g0 + k as i64, 8 + slot as u8);
                }
            }
        }
    }

    pub fn nodal_displacements(&self, u: &[f64], out: &mut [f64]) {
        let n = self.node_dofs.len();
        let out = &mut out[..n];
        let mut next = 0; // the first node no run has written yet (constrained ones are 0)
        for &(first, count, base, stride) in &self.w_runs {
            out[next..first].iter_mut().for_each(|o| *o = 0.0);
            let to = &mut out[first..first + count];
            let from = &u[base..base + stride * (count - 1) + 1];
            if stride == 2 {
                // (the usual case, a beam's w and ψ: pairs of a length known at compile time)
                for (o, pair) in to.iter_mut().zip(from.chunks(2)) {
                    *o = pair[0];
                }
            } else {
                for (o, x) in to.iter_mut().zip(from.iter().step_by(stride)) {
                    *o = *x;
                }
            }
            next = first + count;
        }
        out[next..].iter_mut().for_each(|o| *o = 0.0);
    }

    pub fn node_at(&self, x: f64) -> Option<usize> {
        let r = (x - self.origin) / self.element.l;
        let k = r.round();
        ((r - k).abs() < 1e-9 && k >= 0.0 && k as usize <= self.n_elements).then_some(k as usize)
    }

    /// `sum N_row(x_j) F_j` over the loads on element `e` (the full shape function: at a
    /// clamped end the load's moment is part of the reaction).
    #[inline]
    pub fn load_share(&self, e: usize, row: usize, loads: &[PointLoad]) -> f64 {
        let mut s = 0.0;
        for p in loads {
            if let Some((ep, xi)) = self.locate(p.x) {
                if ep == e {
                    s += self.element.shape(xi).n[row] * p.force;
                }
            }
        }
        s
    }

    /// The element whose equilibrium gives node `node`'s bending moment, its rotation row and
    /// sign: the element to the right (left-end row), the last node's from its left (minus the
    /// right-end row).
    #[inline]
    pub fn moment_side(&self, node: usize) -> (usize, usize, f64) {
        let n_el = self.n_elements;
        if node < n_el {
            (node, 1, 1.0)
        } else {
            (n_el - 1, 3, -1.0)
        }
    }

    /// Node `node`'s moment-recovery row from its element's `[K_e, C_e, M_e]` (row-major 4 x 4,
    /// everything that acts inside the element): the end forces `K_e u + C_e v + M_e a` minus
    /// the wheel loads on the element are what the rest of the track applies to it, and their
    /// rotation component is the moment. Both neighbours of a node give the same value (their
    /// sum is the node's assembled rotation equation); at a clamped end it is the reaction. This
    /// converges far faster than `-EJ w''` of cubic elements under a point load.
    pub fn moment_row(&self, node: usize, matrices: &[[f64; 16]; 3]) -> MomentRow {
        let (e, row, sign) = self.moment_side(node);
        let d = self.element_dofs(e);
        let mut r = MomentRow::default();
        for b in 0..4 {
            if d[b] >= 0 {
                r.dofs[b] = d[b] as usize;
                for (q, m) in matrices.iter().enumerate() {
                    r.coef[4 * q + b] = sign * m[row * 4 + b];
                }
            }
        }
        r
    }

    /// The moment at `node` from its recovery row and the wheel loads.
    pub fn recovered_moment(&self, node: usize, row: &MomentRow, m: TrackMotion<'_>, loads: &[PointLoad]) -> f64 {
        let (e, r, sign) = self.moment_side(node);
        row.apply(m) - sign * self.load_share(e, r, loads)
    }

    /// Take the wheel loads' shares off nodal moments computed from the rows alone.
    pub fn subtract_loads(&self, loads: &[PointLoad], out: &mut [f64]) {
        let n_el = self.n_elements;
        for p in loads {
            if let Some((e, xi)) = self.locate(p.x) {
                let n = self.element.shape(xi).n;
                out[e] -= n[1] * p.force;
                if e == n_el - 1 {
                    out[n_el] += n[3] * p.force;
                }
            }
        }
    }

    /// The moment at a point between nodes: `-EJ (w'' + mu w_t'')` (`EJ ψ'` on a Timoshenko
    /// element, where the shear strain is constant).
    pub fn moment_between(&self, x: f64, m: TrackMotion<'_>, retardation_time: f64) -> f64 {
        let p = self.rail_point(x);
        -self.element.ej * (p.interpolate(m.u).2 + retardation_time * p.interpolate(m.v).2)
    }
}

/// One node's moment recovery: coefficients of `u` (4), `v` (4) and `a` (4) over its
/// element's DOFs (a constrained DOF has zero coefficients).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MomentRow {
    pub coef: [f64; 12],
    pub dofs: [usize; 4],
}

impl MomentRow {
    #[inline]
    pub fn apply(&self, m: TrackMotion<'_>) -> f64 {
        let (c, d) = (&self.coef, &self.dofs);
        (0..4).map(|b| c[b] * m.u[d[b]] + c[4 + b] * m.v[d[b]] + c[8 + b] * m.a[d[b]]).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timoshenko(l: f64, phi: f64, rho_j: f64) -> RailElement {
        RailElement { l, ej: 6.4e6, m: 60.0, phi, rho_j }
    }

    #[test]
    fn at_zero_shear_parameter_the_element_is_euler_bernoulli() {
        let eb = timoshenko(0.3, 0.0, 0.0);
        let tiny = timoshenko(0.3, 1e-13, 0.0);
        let (a, b) = (eb.mass(), tiny.mass());
        for k in 0..16 {
            assert!((a[k] - b[k]).abs() < 1e-9 * a[0], "mass {k}: {} vs {}", a[k], b[k]);
        }
        let (s, t) = (eb.shape(0.37), tiny.shape(0.37));
        for k in 0..4 {
            assert!((s.n[k] - t.n[k]).abs() < 1e-12 && (s.dn[k] - t.dn[k]).abs() < 1e-11 && (s.ddn[k] - t.ddn[k]).abs() < 1e-9);
        }
    }

    #[test]
    fn stiffness_is_the_energy_of_bending_and_constant_shear() {
        // K = ∫ EJ ψ'ᵀψ' + κGA γᵀγ with γ = N_w' - N_ψ constant over the element
        let (l, phi) = (0.25, 0.7);
        let e = timoshenko(l, phi, 0.0);
        let kga = 12.0 * e.ej / (phi * l * l);
        let k = e.stiffness();
        let mut energy = [0.0; 16];
        let h = 1e-6;
        for q in 0..4 {
            let xi = 0.5 * (GAUSS4_X[q] + 1.0);
            let (s, r) = (e.shape(xi), e.rotation_shape(xi));
            let (rp, rm) = (e.rotation_shape(xi + h), e.rotation_shape(xi - h));
            let dpsi: Vec<f64> = (0..4).map(|i| (rp[i] - rm[i]) / (2.0 * h * l)).collect();
            let gamma: Vec<f64> = (0..4).map(|i| s.dn[i] - r[i]).collect();
            for i in 0..4 {
                assert!((dpsi[i] - s.ddn[i]).abs() < 1e-6 * (1.0 / (l * l)), "w'' = ψ'");
                assert!((gamma[i] - [-phi / l, -phi / 2.0, phi / l, -phi / 2.0][i] / (1.0 + phi)).abs() < 1e-12 / l);
                for j in 0..4 {
                    energy[i * 4 + j] += 0.5 * GAUSS4_W[q] * l * (e.ej * dpsi[i] * dpsi[j] + kga * gamma[i] * gamma[j]);
                }
            }
        }
        for i in 0..16 {
            assert!((energy[i] - k[i]).abs() < 1e-6 * k[0].abs(), "{i}: {} vs {}", energy[i], k[i]);
        }
    }

    #[test]
    fn one_element_cantilever_is_exact_with_shear() {
        // tip load P on a cantilever of length L: w = P L³ / (3 EJ) + P L / (κGA)
        let (l, phi) = (0.5, 0.3);
        let e = timoshenko(l, phi, 0.0);
        let kga = 12.0 * e.ej / (phi * l * l);
        let k = e.stiffness();
        // free DOFs w2, ψ2: solve the 2x2 system for P on w2
        let (a, b, d) = (k[10], k[11], k[15]);
        let det = a * d - b * b;
        let w = d / det * 1e4;
        let exact = 1e4 * l.powi(3) / (3.0 * e.ej) + 1e4 * l / kga;
        assert!((w - exact).abs() < 1e-12 * exact, "{w} vs {exact}");
    }
}
