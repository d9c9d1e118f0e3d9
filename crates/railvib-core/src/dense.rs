//! Small dense matrices: LU with partial pivoting, solves and inverses (row-major storage).

use crate::CoreError;

/// LU factorization with partial pivoting of an `n x n` row-major matrix, done in place
/// in `a`; `piv` receives the row permutation. Returns `Err(row)` when singular.
pub fn lu_factor(a: &mut [f64], n: usize, piv: &mut [usize]) -> Result<(), usize> {
    for (i, p) in piv.iter_mut().enumerate().take(n) {
        *p = i;
    }
    for k in 0..n {
        let mut best = k;
        let mut best_val = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best_val {
                best = i;
                best_val = v;
            }
        }
        if !(best_val > 0.0) || !best_val.is_finite() {
            return Err(k);
        }
        if best != k {
            for j in 0..n {
                a.swap(k * n + j, best * n + j);
            }
            piv.swap(k, best);
        }
        let inv = 1.0 / a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] * inv;
            a[i * n + k] = f;
            if f != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= f * a[k * n + j];
                }
            }
        }
    }
    Ok(())
}

/// Solve with an LU factorization from `lu_factor`; `b` is overwritten by the solution,
/// `work` is scratch of length `n`.
pub fn lu_solve(lu: &[f64], n: usize, piv: &[usize], b: &mut [f64], work: &mut [f64]) {
    for i in 0..n {
        work[i] = b[piv[i]];
    }
    for i in 0..n {
        let mut s = work[i];
        for j in 0..i {
            s -= lu[i * n + j] * work[j];
        }
        work[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = work[i];
        for j in i + 1..n {
            s -= lu[i * n + j] * work[j];
        }
        work[i] = s / lu[i * n + i];
    }
    b[..n].copy_from_slice(&work[..n]);
}

/// Inverse of a small dense matrix.
pub fn inverse(a: &[f64], n: usize, name: &str) -> Result<Vec<f64>, CoreError> {
    let mut lu = a.to_vec();
    let mut piv = vec![0; n];
    lu_factor(&mut lu, n, &mut piv).map_err(|row| CoreError::Singular { matrix: name.to_string(), row })?;
    let mut inv = vec![0.0; n * n];
    let mut col = vec![0.0; n];
    let mut work = vec![0.0; n];
    for j in 0..n {
        col.iter_mut().for_each(|c| *c = 0.0);
        col[j] = 1.0;
        lu_solve(&lu, n, &piv, &mut col, &mut work);
        for i in 0..n {
            inv[i * n + j] = col[i];
        }
    }
    Ok(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_a_system_that_needs_pivoting() {
        let a = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = (0..3).map(|i| (0..3).map(|j| a[i * 3 + j] * x[j]).sum()).collect();
        let mut lu = a.to_vec();
        let mut piv = [0; 3];
        lu_factor(&mut lu, 3, &mut piv).unwrap();
        let mut work = [0.0; 3];
        lu_solve(&lu, 3, &piv, &mut b, &mut work);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
        let inv = inverse(&a, 3, "a").unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let e: f64 = (0..3).map(|k| a[i * 3 + k] * inv[k * 3 + j]).sum();
                assert!((e - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn singular_matrix_is_reported() {
        assert!(inverse(&[1.0, 2.0, 2.0, 4.0], 2, "s").is_err());
    }
}
