//! Cubic Hermite shape functions of a 2-node Euler–Bernoulli beam element.
//!
//! Element DOFs are `[w1, dw/dx at 1, w2, dw/dx at 2]`, local coordinate `xi = (x - x1)/l` in [0, 1].

/// Values, first and second x-derivatives of the four shape functions at `xi`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shape {
    pub n: [f64; 4],
    pub dn: [f64; 4],
    pub ddn: [f64; 4],
}

pub fn hermite(xi: f64, l: f64) -> Shape {
    let x2 = xi * xi;
    let x3 = x2 * xi;
    Shape {
        n: [1.0 - 3.0 * x2 + 2.0 * x3, l * (xi - 2.0 * x2 + x3), 3.0 * x2 - 2.0 * x3, l * (x3 - x2)],
        dn: [(6.0 * x2 - 6.0 * xi) / l, 1.0 - 4.0 * xi + 3.0 * x2, (6.0 * xi - 6.0 * x2) / l, 3.0 * x2 - 2.0 * xi],
        ddn: [(12.0 * xi - 6.0) / (l * l), (6.0 * xi - 4.0) / l, (6.0 - 12.0 * xi) / (l * l), (6.0 * xi - 2.0) / l],
    }
}

/// Where a point `x` lies on a uniform mesh of `n_elements` elements of length `l` from x = 0:
/// `Some((element, xi))` for `0 <= x <= n_elements*l`, `None` off the mesh.
pub fn locate(x: f64, l: f64, n_elements: usize) -> Option<(usize, f64)> {
    let total = l * n_elements as f64;
    let tol = 1e-9 * l; // a point at the track's end, to round-off of n (L / n), is on it
    if !(x >= -tol && x <= total + tol) {
        return None;
    }
    let x = x.clamp(0.0, total);
    let e = ((x / l).floor() as usize).min(n_elements - 1);
    let xi = ((x - e as f64 * l) / l).clamp(0.0, 1.0);
    Some((e, xi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_cubic_exactly() {
        // w(x) = 1 + 2x - 3x^2 + 0.5x^3 on an element [x1, x1 + l]
        let (x1, l) = (2.0, 0.5);
        let w = |x: f64| 1.0 + 2.0 * x - 3.0 * x * x + 0.5 * x * x * x;
        let dw = |x: f64| 2.0 - 6.0 * x + 1.5 * x * x;
        let ddw = |x: f64| -6.0 + 3.0 * x;
        let dofs = [w(x1), dw(x1), w(x1 + l), dw(x1 + l)];
        for k in 0..=10 {
            let xi = k as f64 / 10.0;
            let s = hermite(xi, l);
            let x = x1 + xi * l;
            let dot = |v: &[f64; 4]| v.iter().zip(&dofs).map(|(a, b)| a * b).sum::<f64>();
            assert!((dot(&s.n) - w(x)).abs() < 1e-12);
            assert!((dot(&s.dn) - dw(x)).abs() < 1e-12);
            assert!((dot(&s.ddn) - ddw(x)).abs() < 1e-11);
        }
    }

    #[test]
    fn partition_of_unity_and_locate() {
        let s = hermite(0.3, 0.5);
        assert!((s.n[0] + s.n[2] - 1.0).abs() < 1e-15);
        assert_eq!(locate(-0.1, 0.5, 4), None);
        assert_eq!(locate(2.01, 0.5, 4), None);
        assert_eq!(locate(2.0, 0.5, 4), Some((3, 1.0)));
        let (e, xi) = locate(0.75, 0.5, 4).unwrap();
        assert_eq!(e, 1);
        assert!((xi - 0.5).abs() < 1e-15);
    }
}
