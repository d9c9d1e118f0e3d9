//! Lazily computed columns of the inverse effective track matrix, one per DOF a wheel acts
//! on, truncated to their support: the rail response to a unit force on that DOF.

use crate::banded::BandCholesky;
use crate::track::{RailPoint, TrackModel};

/// Entries below this fraction of a column's largest are dropped (they would change the
/// results below round-off).
const COLUMN_TOLERANCE: f64 = 1e-18;

/// One column of `A^{-1}` over `[lo, lo + data.len())`.
pub struct Column {
    pub lo: usize,
    pub data: Vec<f64>,
    /// Position of the column's own DOF [m].
    pub position: f64,
}

pub struct ColumnCache {
    cols: Vec<Option<Column>>,
    work: Vec<f64>,
    /// Largest distance from a cached column's DOF to the ends of its support [m].
    pub radius: f64,
}

impl ColumnCache {
    pub fn new(n_dof: usize) -> Self {
        ColumnCache { cols: (0..n_dof).map(|_| None).collect(), work: vec![0.0; n_dof], radius: 0.0 }
    }

    /// Compute and keep the column of `dof` the first time it is needed (the only allocation
    /// of the time loop: once per DOF and run).
    pub fn ensure(&mut self, dof: usize, chol: &BandCholesky, track: &dyn TrackModel) {
        if self.cols[dof].is_some() {
            return;
        }
        let w = &mut self.work;
        w.iter_mut().for_each(|x| *x = 0.0);
        w[dof] = 1.0;
        chol.solve_in_place(w);
        let peak = w.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let cut = COLUMN_TOLERANCE * peak;
        let lo = w.iter().position(|x| x.abs() > cut).unwrap_or(dof);
        let hi = w.iter().rposition(|x| x.abs() > cut).unwrap_or(dof) + 1;
        let position = track.dof_position(dof);
        self.radius = self.radius.max(position - track.dof_position(lo)).max(track.dof_position(hi - 1) - position);
        self.cols[dof] = Some(Column { lo, data: w[lo..hi].to_vec(), position });
    }

    /// The longest cached column, in DOFs.
    pub fn longest(&self) -> usize {
        self.cols.iter().flatten().map(|c| c.data.len()).max().unwrap_or(0)
    }

    /// Ensure every column of a rail point.
    pub fn ensure_point(&mut self, p: &RailPoint, chol: &BandCholesky, track: &dyn TrackModel) {
        for k in 0..p.len {
            self.ensure(p.dofs[k], chol, track);
        }
    }

    #[inline]
    pub fn get(&self, dof: usize) -> &Column {
        self.cols[dof].as_ref().expect("columns are computed before use")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rail::RailBeam;
    use crate::winkler::{Boundary, FoundationSegment, Ramp, WinklerBeam, WinklerSpec};

    #[test]
    fn a_column_is_the_inverse_applied_to_a_unit_vector_and_decays() {
        let spec = WinklerSpec { length: 30.0, n_elements: 60, rail: RailBeam::euler_bernoulli(1.28e7, 120.0, 0.0), foundation: vec![FoundationSegment { start: 0.0, end: 30.0, stiffness: 1.3e8, damping: 0.0, ramp: Ramp::Step }], boundary: Boundary::Clamped, joints: Vec::new() };
        let beam = WinklerBeam::assemble(spec).unwrap();
        let chol = BandCholesky::factor(&beam.stiffness, "K").unwrap();
        let mut cache = ColumnCache::new(beam.n_dof());
        let d = 40;
        cache.ensure(d, &chol, &beam);
        let c = cache.get(d);
        let mut full = vec![0.0; beam.n_dof()];
        full[c.lo..c.lo + c.data.len()].copy_from_slice(&c.data);
        let mut back = vec![0.0; beam.n_dof()];
        beam.stiffness.matvec(&full, &mut back);
        for (i, x) in back.iter().enumerate() {
            assert!((x - if i == d { 1.0 } else { 0.0 }).abs() < 1e-9, "{i}: {x}");
        }
        assert_eq!(c.position, beam.dof_position(d));
        assert!(cache.radius > 0.0 && cache.radius <= 30.0);
        let p = beam.rail_point(c.position + 0.2);
        cache.ensure_point(&p, &chol, &beam);
        assert!((0..p.len).all(|k| cache.get(p.dofs[k]).position == beam.dof_position(p.dofs[k])));
    }
}
