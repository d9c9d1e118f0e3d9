//! The O(n) kernels of the time loop, compiled twice: for AVX2+FMA (picked at run time when
//! the CPU has them) and for the baseline instruction set.

use crate::newmark::Newmark;

/// Banded matrices stored by diagonals: `diag[k][i] = A[i, i + k - p]` (zero outside).
#[derive(Clone, Debug)]
pub struct Diagonals {
    pub n: usize,
    pub p: usize,
    pub diag: Vec<Vec<f64>>,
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
            .collect();
        Diagonals { n, p, diag }
    }
}

#[inline(always)]
fn dia_body(a: &Diagonals, x: &[f64], b: &Diagonals, z: &[f64], y: &mut [f64], fma: impl Fn(f64, f64, f64) -> f64) {
    let (n, p) = (a.n, a.p);
    y[..n].iter_mut().for_each(|v| *v = 0.0);
    for k in 0..2 * p + 1 {
        // rows i with 0 <= i + k - p < n
        let lo = p.saturating_sub(k);
        let hi = if k > p { n - (k - p) } else { n };
        if lo >= hi {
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

/// `y = A x + B z` for two banded matrices stored by diagonals.
pub fn matvec2_dia(a: &Diagonals, x: &[f64], b: &Diagonals, z: &[f64], y: &mut [f64]) {
    assert!(x.len() >= a.n && z.len() >= a.n && y.len() >= a.n && b.n == a.n && b.p == a.p);
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            unsafe { dia_avx2(a, x, b, z, y) };
            return;
        }
    }
    dia_body(a, x, b, z, y, |p, q, r| p * q + r)
}

#[inline(always)]
fn update_body(c: &Newmark, u: &[f64], v: &mut [f64], a: &mut [f64], hacc: &mut [f64], hvel: &mut [f64]) {
    let n = u.len();
    let (v, a, hacc, hvel) = (&mut v[..n], &mut a[..n], &mut hacc[..n], &mut hvel[..n]);
    for i in 0..n {
        let ui = u[i];
        let ai = c.a0 * ui + hacc[i];
        let vi = c.a1 * ui + hvel[i];
        a[i] = ai;
        v[i] = vi;
        hacc[i] = -(c.a0 * ui + c.a2 * vi + c.a3 * ai);
        hvel[i] = -(c.a1 * ui + c.a4 * vi + c.a5 * ai);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn update_avx2(c: &Newmark, u: &[f64], v: &mut [f64], a: &mut [f64], hacc: &mut [f64], hvel: &mut [f64]) {
    update_body(c, u, v, a, hacc, hvel)
}

/// With the new displacements `u` and the history terms of the step just solved in
/// `hacc`, `hvel`: set the new accelerations and velocities, then overwrite `hacc`, `hvel`
/// with the history terms of the next step.
pub fn newmark_update(c: &Newmark, u: &[f64], v: &mut [f64], a: &mut [f64], hacc: &mut [f64], hvel: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            unsafe { update_avx2(c, u, v, a, hacc, hvel) };
            return;
        }
    }
    update_body(c, u, v, a, hacc, hvel)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::banded::{matvec2, SymBand};

    #[test]
    fn diagonal_product_matches_band_product() {
        let n = 23;
        let p = 3;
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
        let mut y2 = vec![0.0; n];
        matvec2(&a, &x, &b, &z, &mut y1);
        matvec2_dia(&Diagonals::from_sym(&a), &x, &Diagonals::from_sym(&b), &z, &mut y2);
        for i in 0..n {
            assert!((y1[i] - y2[i]).abs() < 1e-13);
        }
    }

    #[test]
    fn update_matches_newmark_formulas() {
        let nm = crate::newmark::Newmark::new(1e-3, 0.25, 0.5).unwrap();
        let (u0, v0, a0) = (0.1, -0.2, 3.0);
        let (ha, hv) = nm.history(u0, v0, a0);
        let u1 = 0.1004;
        let (mut v, mut a, mut hacc, mut hvel) = ([v0], [a0], [ha], [hv]);
        newmark_update(&nm, &[u1], &mut v, &mut a, &mut hacc, &mut hvel);
        // Newmark: v1 = v0 + dt((1-g) a0 + g a1), u1 = u0 + dt v0 + dt^2((1/2-b) a0 + b a1)
        let dt = 1e-3;
        assert!((u1 - (u0 + dt * v0 + dt * dt * (0.25 * a0 + 0.25 * a[0]))).abs() < 1e-14);
        assert!((v[0] - (v0 + dt * 0.5 * (a0 + a[0]))).abs() < 1e-12);
        let (ha2, hv2) = nm.history(u1, v[0], a[0]);
        assert!((hacc[0] - ha2).abs() < 1e-6 && (hvel[0] - hv2).abs() < 1e-9);
    }
}
