//! The track-model seam: everything the rest of the core may know about a track.
//!
//! A track model owns its constant banded matrices over its free DOFs and answers three
//! questions: where a wheel at `x` acts ([`TrackModel::rail_point`]: the DOFs and the shape
//! values `N, N', N''` of the rail displacement there), where each DOF sits along the track
//! ([`TrackModel::dof_position`], for the support of inverse columns), and the recovery of
//! section results (bending moments). Nothing else in the core assumes Hermite elements, a
//! uniform mesh, or that every DOF is a rail DOF: a layered discrete track or a Timoshenko
//! rail is another implementation of this trait.

use crate::banded::SymBand;

/// The most DOFs the rail displacement at one point may depend on.
pub const MAX_POINT_DOFS: usize = 4;

/// The rail displacement at one point as a combination of free DOFs:
/// `w(x) = sum_k n[k] u[dofs[k]]`, with `dn`, `ddn` the first and second x-derivatives.
/// Off the deformable track (`len == 0`) the rail is rigid: everything is zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RailPoint {
    pub x: f64,
    pub len: usize,
    pub dofs: [usize; MAX_POINT_DOFS],
    pub n: [f64; MAX_POINT_DOFS],
    pub dn: [f64; MAX_POINT_DOFS],
    pub ddn: [f64; MAX_POINT_DOFS],
}

impl RailPoint {
    /// A point on rigid track (or where every DOF is constrained).
    pub fn rigid(x: f64) -> Self {
        RailPoint { x, ..Default::default() }
    }

    pub fn on_track(&self) -> bool {
        self.len > 0
    }

    /// `(w, w', w'')` at the point for a track DOF vector `u`.
    #[inline]
    pub fn interpolate(&self, u: &[f64]) -> (f64, f64, f64) {
        let (mut w, mut dw, mut ddw) = (0.0, 0.0, 0.0);
        for k in 0..self.len {
            let x = u[self.dofs[k]];
            w += self.n[k] * x;
            dw += self.dn[k] * x;
            ddw += self.ddn[k] * x;
        }
        (w, dw, ddw)
    }

    /// `w` only.
    #[inline]
    pub fn value(&self, u: &[f64]) -> f64 {
        (0..self.len).map(|k| self.n[k] * u[self.dofs[k]]).sum()
    }

    /// Add a downward point force `value` at the point to the load vector `rhs` (`N^T value`).
    #[inline]
    pub fn spread(&self, value: f64, rhs: &mut [f64]) {
        for k in 0..self.len {
            rhs[self.dofs[k]] += self.n[k] * value;
        }
    }
}

/// A downward point force on the rail (a wheel's total contact force) [m, N].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLoad {
    pub x: f64,
    pub force: f64,
}

/// Displacement, velocity and acceleration of the track DOFs at one time.
#[derive(Clone, Copy, Debug)]
pub struct TrackMotion<'a> {
    pub u: &'a [f64],
    pub v: &'a [f64],
    pub a: &'a [f64],
}

pub trait TrackModel: Send + Sync {
    /// Number of free DOFs.
    fn n_dof(&self) -> usize;
    fn mass(&self) -> &SymBand;
    fn damping(&self) -> &SymBand;
    fn stiffness(&self) -> &SymBand;
    /// Position of a DOF along the track [m] (a rail node's, a sleeper's, ...).
    fn dof_position(&self, dof: usize) -> f64;
    /// Where a wheel at `x` acts on the rail; rigid off the deformable track.
    fn rail_point(&self, x: f64) -> RailPoint;
    /// Extent of the deformable track `[start, end]` [m].
    fn extent(&self) -> (f64, f64);

    /// Positions of the nodes where section results are recovered along the whole track.
    fn node_positions(&self) -> Vec<f64>;
    /// Rail displacement at every node (0 at constrained ones) into `out`.
    fn nodal_displacements(&self, u: &[f64], out: &mut [f64]);
    /// Bending moment (sagging positive) at every node, from the motion and the wheel loads;
    /// `work` is scratch space the caller keeps between calls (no allocation per step).
    fn nodal_moments(&self, motion: TrackMotion<'_>, loads: &[PointLoad], out: &mut [f64], work: &mut Vec<f64>);
    /// The node at `x`, if `x` is (to round-off) on one.
    fn node_at(&self, x: f64) -> Option<usize>;
    /// Bending moment at a fixed section `x`.
    fn moment_at(&self, x: f64, motion: TrackMotion<'_>, loads: &[PointLoad]) -> f64;
}
