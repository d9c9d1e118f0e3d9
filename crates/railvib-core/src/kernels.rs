//! The O(n) kernels of the time loop, compiled twice: for AVX2+FMA (picked at run time when
//! the CPU has them) and for the baseline instruction set.

use crate::integrator::AlphaSet;

/// Banded matrices stored by diagonals: `diag[k][i] = A[i, i + k - p]` (zero outside);
/// `nonzero[k]` is false for a diagonal of zeros (a layered track's mass matrix has no entry
/// at the distance of its ballast shear links), which the products skip.
#[derive(Clone, Debug)]
pub struct Diagonals {
    pub n: usize,
    pub p: usize,
    pub diag: Vec<Vec<f64>>,
    pub nonzero: Vec<bool>,
}

impl Diagonals {
    pub fn from_sym(a: &crate::banded::SymBand) -> Self {
        let (n, p) = (a.n, a.p);
        let diag = (0..2 * p + 1)
            .map(|k| {
                (0..n)
                    .map(|i| {
                        let j = i as isize + k as isize - p as isize;
                        if j >= 0 && (j as usize) < n {
                            a.get(i, j as usize)
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect::<Vec<Vec<f64>>>();
        let nonzero = diag.iter().map(|d| d.iter().any(|&x| x != 0.0)).collect();
        Diagonals { n, p, diag, nonzero }
    }

    /// `-A`, for products whose result is wanted negated (no separate negation pass).
    pub fn negated(mut self) -> Self {
        self.diag.iter_mut().flatten().for_each(|x| *x = -*x);
        self
    }
}

/// Rows `lo..hi` in which diagonal `k` of a band of half-width `p` lies inside an `n x n`
/// matrix (row `i` meets column `i + k - p`).
#[inline(always)]
fn diagonal_rows(n: usize, p: usize, k: usize) -> (usize, usize) {
    (p.saturating_sub(k).min(n), if k > p { n.saturating_sub(k - p) } else { n })
}

#[inline(always)]
fn dia_body(a: &Diagonals, x: &[f64], b: &Diagonals, z: &[f64], y: &mut [f64], fma: impl Fn(f64, f64, f64) -> f64) {
    let (n, p) = (a.n, a.p);
    y[..n].iter_mut().for_each(|v| *v = 0.0);
    for k in 0..2 * p + 1 {
        let (lo, hi) = diagonal_rows(n, p, k);
        if lo >= hi || !(a.nonzero[k] || b.nonzero[k]) {
            continue;
        }
        let da = &a.diag[k][lo..hi];
        let db = &b.diag[k][lo..hi];
        let xs = &x[lo + k - p..hi + k - p];
        let zs = &z[lo + k - p..hi + k - p];
        let ys = &mut y[lo..hi];
        for ((((yi, ai), xi), bi), zi) in ys.iter_mut().zip(da).zip(xs).zip(db).zip(zs) {
            *yi = fma(*ai, *xi, fma(*bi, *zi, *yi));
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dia_avx2(a: &Diagonals, x: &[f64], b: &Diagonals, z: &[f64], y: &mut [f64]) {
    dia_body(a, x, b, z, y, f64::mul_add)
}

/// `y = A x + B z` for two banded matrices stored by diagonals (symmetric ones, as
/// [`Diagonals::from_sym`] makes them).
pub fn matvec2_dia(a: &Diagonals, x: &[f64], b: &Diagonals, z: &[f64], y: &mut [f64]) {
    assert!(x.len() >= a.n && z.len() >= a.n && y.len() >= a.n && b.n == a.n && b.p == a.p);
    let sym3 = a.p == 3 && a.n > 6;
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            unsafe {
                if sym3 {
                    sym3_avx2(a, x, b, z, y)
                } else {
                    dia_avx2(a, x, b, z, y)
                }
            };
            return;
        }
    }
    if sym3 {
        sym3_body(a, x, b, z, y, |p, q, r| p * q + r)
    } else {
        dia_body(a, x, b, z, y, |p, q, r| p * q + r)
    }
}

/// Half-width 3 (a beam's band), both matrices symmetric: one pass over the rows, each row's
/// sum in a register, and only the upper diagonals read (`A[i, i-o] = A[i-o, i]`): half the
/// matrix bytes of the pass per diagonal.
#[inline(always)]
fn sym3_body(a: &Diagonals, x: &[f64], b: &Diagonals, z: &[f64], y: &mut [f64], fma: impl Fn(f64, f64, f64) -> f64) {
    let n = a.n;
    let (a0, a1, a2, a3) = (&a.diag[3][..n], &a.diag[4][..n], &a.diag[5][..n], &a.diag[6][..n]);
    let (b0, b1, b2, b3) = (&b.diag[3][..n], &b.diag[4][..n], &b.diag[5][..n], &b.diag[6][..n]);
    let (x, z, y) = (&x[..n], &z[..n], &mut y[..n]);
    // the first and last three rows, whose band leaves the matrix
    let edge = |i: usize| {
        let mut s = a0[i] * x[i];
        s = fma(b0[i], z[i], s);
        for (o, (ao, bo)) in [(1, (a1, b1)), (2, (a2, b2)), (3, (a3, b3))] {
            if i + o < n {
                s = fma(ao[i], x[i + o], s);
                s = fma(bo[i], z[i + o], s);
            }
            if i >= o {
                s = fma(ao[i - o], x[i - o], s);
                s = fma(bo[i - o], z[i - o], s);
            }
        }
        s
    };
    for i in (0..3).chain(n - 3..n) {
        y[i] = edge(i);
    }
    for i in 3..n - 3 {
        let mut s = a0[i] * x[i];
        s = fma(b0[i], z[i], s);
        s = fma(a1[i], x[i + 1], s);
        s = fma(b1[i], z[i + 1], s);
        s = fma(a1[i - 1], x[i - 1], s);
        s = fma(b1[i - 1], z[i - 1], s);
        s = fma(a2[i], x[i + 2], s);
        s = fma(b2[i], z[i + 2], s);
        s = fma(a2[i - 2], x[i - 2], s);
        s = fma(b2[i - 2], z[i - 2], s);
        s = fma(a3[i], x[i + 3], s);
        s = fma(b3[i], z[i + 3], s);
        s = fma(a3[i - 3], x[i - 3], s);
        s = fma(b3[i - 3], z[i - 3], s);
        y[i] = s;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn sym3_avx2(a: &Diagonals, x: &[f64], b: &Diagonals, z: &[f64], y: &mut [f64]) {
    sym3_body(a, x, b, z, y, f64::mul_add)
}

simd_kernel! {
    /// `y += A x` for a banded matrix stored by diagonals.
    pub fn matvec_add_dia(a: &Diagonals, x: &[f64], y: &mut [f64]) {
        assert!(x.len() >= a.n && y.len() >= a.n);
        let (n, p) = (a.n, a.p);
        for k in 0..2 * p + 1 {
            let (lo, hi) = diagonal_rows(n, p, k);
            if lo >= hi || !a.nonzero[k] {
                continue;
            }
            let da = &a.diag[k][lo..hi];
            let xs = &x[lo + k - p..hi + k - p];
            for ((yi, ai), xi) in y[lo..hi].iter_mut().zip(da).zip(xs) {
                *yi += ai * xi;
            }
        }
    }
}

simd_kernel! {
    /// `y += alpha x`.
    pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi += alpha * xi;
        }
    }
}

simd_kernel! {
    /// Newmark history parts of every DOF: `h_a = -(a0 u + a2 v + a3 a)`, `h_v = -(a1 u + a4 v + a5 a)`.
    pub fn newmark_history(c: &AlphaSet, u: &[f64], v: &[f64], a: &[f64], ha: &mut [f64], hv: &mut [f64]) {
        let n = u.len();
        let (v, a, ha, hv) = (&v[..n], &a[..n], &mut ha[..n], &mut hv[..n]);
        let (a0, a1, a2, a3, a4, a5) = (c.a0, c.a1, c.a2, c.a3, c.a4, c.a5);
        for i in 0..n {
            ha[i] = -(a0 * u[i] + a2 * v[i] + a3 * a[i]);
            hv[i] = -(a1 * u[i] + a4 * v[i] + a5 * a[i]);
        }
    }
}

simd_kernel! {
    /// The α family's history terms of every DOF (see [`AlphaSet::history`]): `h_a`, `h_v` for
    /// the update and `h_M`, `h_C`, `h_K` for the right-hand side.
    pub fn alpha_history(c: &AlphaSet, u: &[f64], v: &[f64], a: &[f64], ha: &mut [f64], hv: &mut [f64], hm: &mut [f64], hc: &mut [f64], hk: &mut [f64]) {
        let n = u.len();
        let wf = c.force_weight();
        let (cm1, cm2) = ((1.0 - c.alpha_m) / (1.0 - c.alpha_f), c.alpha_m / (1.0 - c.alpha_f));
        let (a0, a1, a2, a3, a4, a5) = (c.a0, c.a1, c.a2, c.a3, c.a4, c.a5);
        let (v, a, ha, hv, hm, hc, hk) = (&v[..n], &a[..n], &mut ha[..n], &mut hv[..n], &mut hm[..n], &mut hc[..n], &mut hk[..n]);
        for i in 0..n {
            let x = -(a0 * u[i] + a2 * v[i] + a3 * a[i]);
            let y = -(a1 * u[i] + a4 * v[i] + a5 * a[i]);
            ha[i] = x;
            hv[i] = y;
            hm[i] = cm1 * x + cm2 * a[i];
            hc[i] = y + wf * v[i];
            hk[i] = wf * u[i];
        }
    }
}

simd_kernel! {
    /// With the new displacements `u` and the step's Newmark history `h_a`, `h_v`: the new
    /// accelerations `a = a0 u + h_a` and velocities `v = a1 u + h_v`. Returns the largest
    /// `|u|` (infinite if any is not finite), for the divergence check.
    pub fn alpha_update(c: &AlphaSet, u: &[f64], ha: &[f64], hv: &[f64], v: &mut [f64], a: &mut [f64]) -> f64 {
        let n = u.len();
        let (ha, hv, v, a) = (&ha[..n], &hv[..n], &mut v[..n], &mut a[..n]);
        let (a0, a1) = (c.a0, c.a1);
        for i in 0..n {
            a[i] = a0 * u[i] + ha[i];
            v[i] = a1 * u[i] + hv[i];
        }
        // the largest |u| over four lanes; `m > w` is false for NaN, so NaN is flagged apart
        let (mut w, mut nan) = ([0.0f64; 4], [0u64; 4]);
        let chunks = u.chunks_exact(4);
        let tail = chunks.remainder();
        for c in chunks {
            for l in 0..4 {
                let m = c[l].abs();
                w[l] = if m > w[l] { m } else { w[l] };
                nan[l] |= c[l].is_nan() as u64;
            }
        }
        for &x in tail {
            w[0] = if x.abs() > w[0] { x.abs() } else { w[0] };
            nan[0] |= x.is_nan() as u64;
        }
        let worst = w.iter().fold(0.0f64, |s, &x| if x > s { x } else { s });
        if nan.iter().all(|&b| b == 0) { worst } else { f64::INFINITY }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::banded::{matvec2, SymBand};

    #[test]
    fn diagonal_product_matches_band_product() {
        // half-width 3 (one pass over the upper diagonals) at lengths about its edges, and 5
        for (n, p) in [(7, 3), (8, 3), (23, 3), (100, 3), (23, 5)] {
            let mut a = SymBand::zeros(n, p);
            let mut b = SymBand::zeros(n, p);
            for i in 0..n {
                for k in 0..=p {
                    if i + k >= p {
                        a.data[i * (p + 1) + k] = 1.0 + (i * 7 + k) as f64 * 0.01;
                        b.data[i * (p + 1) + k] = -0.5 + (i + 3 * k) as f64 * 0.02;
                    }
                }
            }
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
            let z: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).cos()).collect();
            let mut y1 = vec![0.0; n];
            let mut y2 = vec![f64::NAN; n];
            matvec2(&a, &x, &b, &z, &mut y1);
            matvec2_dia(&Diagonals::from_sym(&a), &x, &Diagonals::from_sym(&b), &z, &mut y2);
            for i in 0..n {
                assert!((y1[i] - y2[i]).abs() < 1e-13, "n = {n}, p = {p}, row {i}: {} vs {}", y1[i], y2[i]);
            }
        }
    }

    #[test]
    fn history_and_update_match_the_newmark_formulas() {
        let nm = AlphaSet::newmark(1e-3, 0.25, 0.5).unwrap();
        let (u0, v0, a0) = (0.1, -0.2, 3.0);
        let (mut ha, mut hv) = ([0.0], [0.0]);
        newmark_history(&nm, &[u0], &[v0], &[a0], &mut ha, &mut hv);
        let u1 = 0.1004;
        let (mut v, mut a) = ([0.0], [0.0]);
        let worst = alpha_update(&nm, &[u1], &ha, &hv, &mut v, &mut a);
        assert_eq!(worst, u1);
        // Newmark: v1 = v0 + dt((1-g) a0 + g a1), u1 = u0 + dt v0 + dt^2((1/2-b) a0 + b a1)
        let dt = 1e-3;
        assert!((u1 - (u0 + dt * v0 + dt * dt * (0.25 * a0 + 0.25 * a[0]))).abs() < 1e-14);
        assert!((v[0] - (v0 + dt * 0.5 * (a0 + a[0]))).abs() < 1e-12);
        assert_eq!(alpha_update(&nm, &[f64::NAN], &ha, &hv, &mut v, &mut a), f64::INFINITY);
        // the alpha kernel agrees with the scalar formulas
        let s = AlphaSet::generalized_alpha(1e-3, 0.7).unwrap();
        let mut o = [[0.0]; 5];
        let [o0, o1, o2, o3, o4] = &mut o;
        alpha_history(&s, &[u0], &[v0], &[a0], o0, o1, o2, o3, o4);
        let h = s.history(u0, v0, a0);
        for (x, y) in o.iter().zip([h.acc, h.vel, h.mass, h.damping, h.stiffness]) {
            assert!((x[0] - y).abs() <= 1e-12 * y.abs().max(1.0));
        }
    }

    #[test]
    fn products_of_matrices_smaller_than_their_band() {
        // two DOFs (a two-element pinned or clamped beam) with half-bandwidth 3
        let mut a = SymBand::zeros(2, 3);
        a.data[3] = 2.0;
        a.data[6] = 1.0;
        a.data[7] = 3.0;
        let d = Diagonals::from_sym(&a);
        let (x, z) = ([1.0, 2.0], [0.0, 0.0]);
        let mut y = [0.0; 2];
        matvec2_dia(&d, &x, &d, &z, &mut y);
        assert_eq!(y, [4.0, 7.0]);
        matvec_add_dia(&d, &x, &mut y);
        assert_eq!(y, [8.0, 14.0]);
    }

    #[test]
    fn matvec_add_matches_band_product() {
        let n = 9;
        let mut a = SymBand::zeros(n, 3);
        for i in 0..n {
            for k in 0..=3 {
                if i + k >= 3 {
                    a.data[i * 4 + k] = 1.0 + (i + 2 * k) as f64;
                }
            }
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut y1 = vec![1.0; n];
        let mut y2 = vec![0.0; n];
        matvec_add_dia(&Diagonals::from_sym(&a), &x, &mut y1);
        a.matvec(&x, &mut y2);
        for i in 0..n {
            assert!((y1[i] - 1.0 - y2[i]).abs() < 1e-12);
        }
    }
}
