//! The part of a line a track model meshes, and the graded absorbing layers at its ends.
//!
//! A *line* is what the user defines (a Winkler foundation or discrete supports over
//! `[0, L]`, the rail, the ends); a track model meshes one *part* of it: cells
//! `first .. first + count`, where a cell is a rail element on a Winkler track and a support
//! spacing on a discrete one. Cells before 0 or past the line's end lie in an absorbing layer
//! beyond the line and carry the line's end properties.
//!
//! An absorbing layer is an *absorbing layer with increasing damping* (ALID: Rajagopal et al.,
//! Semblat et al.): over its cells the rail gets a dashpot to ground `c(s) = c_max s²` and a
//! Kelvin–Voigt retardation `mu(s) = mu_max s²`, with `s` the depth into the layer (0 at its
//! inner edge, 1 at the mesh end, which keeps the boundary condition of the line's ends).
//! The grading is smooth, so an incoming bending wave is damped on its way in and out rather
//! than reflected by the change of impedance; the dashpot takes the long waves near the
//! foundation's cut-off frequency, the retardation (a damping ratio that grows with frequency)
//! the short fast ones. Stiffness and mass are the line's: the static deflection basin of a
//! wheel runs into the layer undisturbed. See `docs/choices.md` for the choice and its measured
//! reflection.

use crate::CoreError;

/// The damping at the outer end of an absorbing layer.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LayerDamping {
    /// Dashpot to ground per unit length at the layer's end [N s/m²].
    pub dashpot: f64,
    /// Kelvin–Voigt retardation time added to the rail's at the layer's end [s].
    pub retardation: f64,
}

/// Cells `first .. first + count` of a line, with absorbing layers over the first `layers[0]`
/// and the last `layers[1]` of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshPart {
    pub first: i64,
    pub count: usize,
    pub layers: [usize; 2],
    pub damping: LayerDamping,
}

impl MeshPart {
    /// The whole line of `cells` cells, no layers.
    pub fn whole(cells: usize) -> Self {
        MeshPart { first: 0, count: cells, layers: [0, 0], damping: LayerDamping::default() }
    }

    /// The whole line with absorbing layers of `layer` cells beyond both of its ends.
    pub fn absorbing(cells: usize, layer: usize, damping: LayerDamping) -> Self {
        MeshPart { first: -(layer as i64), count: cells + 2 * layer, layers: [layer, layer], damping }
    }

    pub fn validate(&self, min_cells: usize) -> Result<(), CoreError> {
        if self.count < min_cells || self.layers[0] + self.layers[1] > self.count {
            return Err(CoreError::input("track.mesh", format!("{self:?}: needs at least {min_cells} cells, and the layers must fit in them")));
        }
        let d = &self.damping;
        if !(d.dashpot >= 0.0 && d.dashpot.is_finite() && d.retardation >= 0.0 && d.retardation.is_finite()) {
            return Err(CoreError::input("track.absorbing", format!("{d:?}: the layer's dashpot and retardation must be finite and >= 0")));
        }
        Ok(())
    }

    /// Depth `s` in [0, 1] into a layer at `x` [m from the mesh's first node] for cells of
    /// length `h` (0 outside the layers).
    #[inline]
    pub fn depth(&self, x: f64, h: f64) -> f64 {
        let (a, b) = (self.layers[0] as f64 * h, self.layers[1] as f64 * h);
        let end = self.count as f64 * h;
        if a > 0.0 && x < a {
            ((a - x) / a).clamp(0.0, 1.0)
        } else if b > 0.0 && x > end - b {
            ((x - (end - b)) / b).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// The layer's dashpot per unit length at `x` [m from the mesh's first node].
    #[inline]
    pub fn dashpot_at(&self, x: f64, h: f64) -> f64 {
        let s = self.depth(x, h);
        self.damping.dashpot * s * s
    }

    /// The layer's added retardation time of an element over `[x0, x1]` (its centre's).
    #[inline]
    pub fn retardation_of(&self, x0: f64, x1: f64, h: f64) -> f64 {
        let s = self.depth(0.5 * (x0 + x1), h);
        self.damping.retardation * s * s
    }

    /// Where a layer's grading starts or ends [m from the mesh's first node] (breakpoints of
    /// the damping's formula), for cells of length `h`.
    pub fn breakpoints(&self, h: f64) -> Vec<f64> {
        let end = self.count as f64 * h;
        let mut b = Vec::new();
        if self.layers[0] > 0 {
            b.push(self.layers[0] as f64 * h);
        }
        if self.layers[1] > 0 {
            b.push(end - self.layers[1] as f64 * h);
        }
        b
    }

    pub fn has_layers(&self) -> bool {
        self.layers != [0, 0] && (self.damping.dashpot > 0.0 || self.damping.retardation > 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_grows_into_both_layers() {
        let p = MeshPart { first: -4, count: 20, layers: [4, 2], damping: LayerDamping { dashpot: 8.0, retardation: 1e-3 } };
        assert_eq!(p.depth(0.0, 0.5), 1.0);
        assert_eq!(p.depth(1.0, 0.5), 0.5);
        assert_eq!(p.depth(2.0, 0.5), 0.0);
        assert_eq!(p.depth(5.0, 0.5), 0.0);
        assert_eq!(p.depth(9.5, 0.5), 0.5);
        assert_eq!(p.dashpot_at(10.0, 0.5), 8.0);
        assert_eq!(p.breakpoints(0.5), vec![2.0, 9.0]);
        assert!(MeshPart::whole(3).validate(2).is_ok());
        assert!(MeshPart { layers: [2, 2], ..MeshPart::whole(3) }.validate(2).is_err());
    }
}
