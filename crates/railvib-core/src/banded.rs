//! Symmetric banded matrices: storage, matrix-vector products and a Cholesky factorization.
//!
//! Storage is row-major lower band: row `i` holds `A[i, i-p..=i]` in `p + 1` slots,
//! slot `k` is column `i - p + k` (slots left of column 0 are unused and must be zero).

use crate::CoreError;

/// A symmetric banded matrix of size `n` with half-bandwidth `p`.
#[derive(Clone, Debug)]
pub struct SymBand {
    pub n: usize,
    pub p: usize,
    pub data: Vec<f64>,
}

impl SymBand {
    pub fn new(n: usize, p: usize, data: Vec<f64>, name: &str) -> Result<Self, CoreError> {
        if data.len() != n * (p + 1) {
            return Err(CoreError::input(
                name,
                format!("has {} values, expected n*(p+1) = {}", data.len(), n * (p + 1)),
            ));
        }
        if let Some(bad) = data.iter().position(|x| !x.is_finite()) {
            return Err(CoreError::input(name, format!("value {} is not finite", bad)));
        }
        Ok(SymBand { n, p, data })
    }

    pub fn zeros(n: usize, p: usize) -> Self {
        SymBand { n, p, data: vec![0.0; n * (p + 1)] }
    }

    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > self.p {
            0.0
        } else {
            self.data[i * (self.p + 1) + (j + self.p - i)]
        }
    }

    /// `self + a*other` (same shape).
    pub fn add_scaled(&self, a: f64, other: &SymBand) -> SymBand {
        let data = self.data.iter().zip(&other.data).map(|(x, y)| x + a * y).collect();
        SymBand { n: self.n, p: self.p, data }
    }

    /// `y = A x`.
    pub fn matvec(&self, x: &[f64], y: &mut [f64]) {
        let p = self.p;
        y.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..self.n {
            let row = &self.data[i * (p + 1)..(i + 1) * (p + 1)];
            let j0 = i.saturating_sub(p);
            let mut acc = row[p] * x[i];
            let xi = x[i];
            for j in j0..i {
                let a = row[j + p - i];
                acc += a * x[j];
                y[j] += a * xi;
            }
            y[i] += acc;
        }
    }
}

/// `y = A x + B z` for two symmetric banded matrices of the same shape, in one pass.
pub fn matvec2(a: &SymBand, x: &[f64], b: &SymBand, z: &[f64], y: &mut [f64]) {
    let p = a.p;
    debug_assert_eq!(a.p, b.p);
    y.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..a.n {
        let ra = &a.data[i * (p + 1)..(i + 1) * (p + 1)];
        let rb = &b.data[i * (p + 1)..(i + 1) * (p + 1)];
        let j0 = i.saturating_sub(p);
        let (xi, zi) = (x[i], z[i]);
        let mut acc = ra[p] * xi + rb[p] * zi;
        for j in j0..i {
            let k = j + p - i;
            acc += ra[k] * x[j] + rb[k] * z[j];
            y[j] += ra[k] * xi + rb[k] * zi;
        }
        y[i] += acc;
    }
}

/// Cholesky factor `A = L L^T` of a symmetric positive definite banded matrix.
#[derive(Clone, Debug)]
pub struct BandCholesky {
    n: usize,
    p: usize,
    /// Both bands with every row divided by its diagonal (forward `[L[i,i-3..i]/L[i,i], 1/L[i,i]]`,
    /// backward likewise), so that each substitution row is one dependent multiply-add.
    fwd: Vec<f64>,
    bwd: Vec<f64>,
    /// Rows of L scaled by the column's inverse diagonal, `L[i,j] / L[j,j]`: the backward
    /// substitution as a scatter along the (short) rows rather than the (long) columns.
    scatter: Vec<f64>,
    /// The profile: the first column of row `i` of L (that of A: Cholesky fills in only to
    /// the right of it). A layered track's rail rows reach back far less than its bandwidth,
    /// and the substitutions skip the zeros.
    first: Vec<usize>,
    /// The same matrix factored from both ends at once (a long band of half-width 3): see
    /// [`TwoEnded`].
    two_ended: Option<TwoEnded>,
}

/// The smallest system solved from both ends: shorter ones gain nothing from two chains.
const TWO_ENDED_MIN_ROWS: usize = 64;
/// The half-width solved from both ends (Hermite beam elements). Measured: 0.6x the one-ended
/// time at 3; at 4 no gain (the two windows of unknowns no longer fit in registers beside the
/// rows), beyond it slower.
const TWO_ENDED_P: usize = 3;

/// A symmetric positive definite band factored from its two ends towards a block of `p` rows
/// in the middle (a twisted factorization). In the order top rows `0..k`, bottom rows
/// `n-1` down to `k+p`, middle rows `k..k+p` the matrix is
/// `[[A_TT, 0, A_TM], [0, A_BB, A_BM], [A_MT, A_MB, A_MM]]` (no top row reaches a bottom one);
/// its Cholesky factor is `[[L_T, 0, 0], [0, L_B, 0], [X_T, X_B, L_M]]` with `X_T = A_MT L_T^-T`
/// nonzero only on the top's last `p` columns (and `X_B` likewise). The two substitutions of
/// the top and the bottom are independent chains of dependent multiply-adds: run side by side,
/// each row's wait for the one before overlaps the other's (about half the time of one chain).
#[derive(Clone, Debug)]
struct TwoEnded {
    /// Top rows `0..k`.
    k: usize,
    /// The top's and the (reversed) bottom's substitution rows, as [`BandCholesky`] keeps them.
    top_fwd: Vec<f64>,
    top_bwd: Vec<f64>,
    bot_fwd: Vec<f64>,
    bot_bwd: Vec<f64>,
    /// `X_T` (`p x p`, row `r` for middle row `k + r`, column `c` for unknown `k - p + c`) and
    /// `X_B` (column `c` for unknown `k + p + c`).
    x_top: Vec<f64>,
    x_bot: Vec<f64>,
    /// The inverse of the middle block's Schur complement `A_MM - X_T X_Tᵀ - X_B X_Bᵀ`.
    s_inv: Vec<f64>,
}

impl TwoEnded {
    /// `None` where a block is not positive definite to round-off (the caller then solves
    /// from one end: the whole matrix was checked by the one-ended factor).
    fn factor(a: &SymBand) -> Option<Self> {
        let (n, p) = (a.n, a.p);
        let w = p + 1;
        let k = (n - p) / 2;
        let nb = n - k - p;
        let top = SymBand { n: k, p, data: a.data[..k * w].to_vec() };
        // the bottom reversed: its row i is the line's row n - 1 - i
        let mut bot = SymBand::zeros(nb, p);
        for i in 0..nb {
            for slot in 0..w {
                if i + slot >= p {
                    bot.data[i * w + slot] = a.get(n - 1 - i, n - 1 - (i + slot - p));
                }
            }
        }
        let lt = BandCholesky::factor_one_end(&top, "top").ok()?;
        let lb = BandCholesky::factor_one_end(&bot, "bottom").ok()?;
        // X_T[r][c] = (L_T^-1 A_TM e_r)[k - p + c], X_B[r][c] = (L_B^-1 A_BM e_r)[nb - 1 - c]
        let (mut x_top, mut x_bot) = (vec![0.0; p * p], vec![0.0; p * p]);
        for r in 0..p {
            let mut y: Vec<f64> = (0..k).map(|i| a.get(i, k + r)).collect();
            lt.forward_generic(&mut y);
            let mut z: Vec<f64> = (0..nb).map(|i| a.get(n - 1 - i, k + r)).collect();
            lb.forward_generic(&mut z);
            for c in 0..p {
                x_top[r * p + c] = y[k - p + c];
                x_bot[r * p + c] = z[nb - 1 - c];
            }
        }
        let mut s = vec![0.0; p * p];
        for r in 0..p {
            for q in 0..p {
                let dot = |x: &[f64]| (0..p).map(|c| x[r * p + c] * x[q * p + c]).sum::<f64>();
                s[r * p + q] = a.get(k + r, k + q) - dot(&x_top) - dot(&x_bot);
            }
        }
        let mut middle = SymBand::zeros(p, p);
        for i in 0..p {
            for j in 0..=i {
                middle.data[i * w + (j + p - i)] = s[i * p + j];
            }
        }
        let lm = BandCholesky::factor_one_end(&middle, "middle").ok()?;
        let mut s_inv = vec![0.0; p * p];
        for q in 0..p {
            let mut e = vec![0.0; p];
            e[q] = 1.0;
            lm.solve_generic(&mut e);
            for r in 0..p {
                s_inv[r * p + q] = e[r];
            }
        }
        Some(TwoEnded { k, top_fwd: lt.fwd, top_bwd: lt.bwd, bot_fwd: lb.fwd, bot_bwd: lb.bwd, x_top, x_bot, s_inv })
    }
}

impl BandCholesky {
    pub fn factor(a: &SymBand, name: &str) -> Result<Self, CoreError> {
        let mut f = Self::factor_one_end(a, name)?;
        if a.n >= TWO_ENDED_MIN_ROWS.max(8 * a.p) && a.p == TWO_ENDED_P {
            f.two_ended = TwoEnded::factor(a);
        }
        Ok(f)
    }

    /// The factor from the first row on (what [`BandCholesky::factor`] also checks the
    /// matrix with: its errors name the row of the line).
    fn factor_one_end(a: &SymBand, name: &str) -> Result<Self, CoreError> {
        let (n, p) = (a.n, a.p);
        let w = p + 1;
        let first: Vec<usize> = (0..n).map(|i| (i.saturating_sub(p)..i).find(|&j| a.data[i * w + (j + p - i)] != 0.0).unwrap_or(i)).collect();
        let mut l = vec![0.0; n * w];
        for i in 0..n {
            let j0 = first[i];
            for j in j0..=i {
                let mut s = a.data[i * w + (j + p - i)];
                // sum over k in [max(first i, first j), j) of L[i,k] L[j,k]
                for k in j0.max(first[j])..j {
                    s -= l[i * w + (k + p - i)] * l[j * w + (k + p - j)];
                }
                if i == j {
                    if !(s > 0.0) || !s.is_finite() {
                        return Err(CoreError::NotPositiveDefinite { matrix: name.to_string(), row: i });
                    }
                    l[i * w + p] = 1.0 / s.sqrt();
                } else {
                    l[i * w + (j + p - i)] = s * l[j * w + p];
                }
            }
        }
        // the band of L^T by rows: lt[i*(p+1) + k] = L[i+1+k, i] for k < p, the last slot 1/L[i,i]
        let mut lt = vec![0.0; n * w];
        for i in 0..n {
            for k in 0..p {
                let r = i + 1 + k;
                if r < n {
                    lt[i * w + k] = l[r * w + (i + p - r)];
                }
            }
            lt[i * w + p] = l[i * w + p];
        }
        let mut scatter = l.clone();
        for i in 0..n {
            for j in first[i]..i {
                scatter[i * w + (j + p - i)] *= l[j * w + p];
            }
        }
        let mut fwd = l.clone();
        let mut bwd = lt;
        for i in 0..n {
            let d = l[i * w + p];
            for k in 0..p {
                fwd[i * w + k] *= d;
                bwd[i * w + k] *= d;
            }
        }
        Ok(BandCholesky { n, p, fwd, bwd, scatter, first, two_ended: None })
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// Solve `A x = b` in place.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        match &self.two_ended {
            Some(t) => two_ended::<TWO_ENDED_P>(t, &mut x[..self.n]),
            None => self.solve_one_end(x),
        }
    }

    /// Solve `A x = b` in place by the factor from the first row on.
    fn solve_one_end(&self, x: &mut [f64]) {
        match self.p {
            3 => self.solve_p3(x),
            4 => self.solve_fixed::<4>(x),
            5 => self.solve_fixed::<5>(x),
            6 => self.solve_fixed::<6>(x),
            7 => self.solve_fixed::<7>(x),
            8 => self.solve_fixed::<8>(x),
            9 => self.solve_fixed::<9>(x),
            10 => self.solve_fixed::<10>(x),
            _ => self.solve_generic(x),
        }
    }

    /// A half-bandwidth known at compile time (the discrete track's 5, or 10 with ballast shear
    /// links): the last `P` unknowns stay in registers, each row costs `P` multiply-adds over
    /// the pre-divided rows of L and Lᵀ (the zeros outside a layered row's profile included:
    /// cheaper here than skipping them).
    fn solve_fixed<const P: usize>(&self, x: &mut [f64]) {
        let x = &mut x[..self.n];
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports FMA, checked just above.
                unsafe { solve_fixed_fma::<P>(&self.fwd, &self.bwd, x) };
                return;
            }
        }
        solve_fixed_body::<P>(&self.fwd, &self.bwd, x, |a: f64, b: f64, c: f64| a * b + c);
    }

    /// Half-bandwidth 3 (Hermite beam elements): the last three unknowns are kept in
    /// registers and the rows are pre-divided by their diagonal, so that each row costs one
    /// dependent multiply-add (fused where the CPU has FMA).
    fn solve_p3(&self, x: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports FMA, checked just above.
                unsafe { solve_p3_fma(&self.fwd, &self.bwd, x) };
                return;
            }
        }
        solve_p3_plain(&self.fwd, &self.bwd, x);
    }

    /// Forward substitution `x = L^-1 x` over the profile (the first half of
    /// [`Self::solve_generic`]; also how [`TwoEnded`] takes its coupling blocks).
    fn forward_generic(&self, x: &mut [f64]) {
        let (n, p) = (self.n, self.p);
        let w = p + 1;
        let x = &mut x[..n];
        let mut prev = 0.0;
        for i in 0..n {
            let row = &self.fwd[i * w..(i + 1) * w];
            let mut s = x[i] * row[p];
            let f = self.first[i];
            if f < i {
                for j in f..i - 1 {
                    s -= row[j + p - i] * x[j];
                }
                s -= row[p - 1] * prev;
            }
            x[i] = s;
            prev = s;
        }
    }

    /// Any bandwidth: rows pre-divided by their diagonal, over the profile only; the unknown
    /// just found stays in a register for the next row (its one dependent multiply-add).
    fn solve_generic(&self, x: &mut [f64]) {
        let (n, p) = (self.n, self.p);
        let w = p + 1;
        let x = &mut x[..n];
        self.forward_generic(x);
        // backward: L^T x = z, x_j = z_j / L_jj - sum_i (L_ij / L_jj) x_i, scattered row by row
        for i in 0..n {
            x[i] *= self.fwd[i * w + p];
        }
        let mut carry = if n > 0 { x[n - 1] } else { 0.0 };
        for i in (0..n).rev() {
            let xi = carry;
            let row = &self.scatter[i * w..(i + 1) * w];
            let f = self.first[i];
            if f < i {
                for j in f..i - 1 {
                    x[j] -= row[j + p - i] * xi;
                }
                carry = x[i - 1] - row[p - 1] * xi;
                x[i - 1] = carry;
            } else if i > 0 {
                carry = x[i - 1];
            }
        }
    }
}

macro_rules! solve_p3_body {
    ($fwd:expr, $bwd:expr, $x:expr, $fma:expr) => {{
        let (fwd, bwd, x) = ($fwd, $bwd, $x);
        let n = x.len();
        let fma = $fma;
        let (mut x1, mut x2, mut x3) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..n {
            let r: &[f64; 4] = fwd[i * 4..i * 4 + 4].try_into().unwrap();
            let t = fma(-r[1], x2, fma(-r[0], x3, x[i] * r[3]));
            let xi = fma(-r[2], x1, t);
            x[i] = xi;
            x3 = x2;
            x2 = x1;
            x1 = xi;
        }
        let (mut y1, mut y2, mut y3) = (0.0f64, 0.0f64, 0.0f64);
        for i in (0..n).rev() {
            let r: &[f64; 4] = bwd[i * 4..i * 4 + 4].try_into().unwrap();
            let t = fma(-r[1], y2, fma(-r[2], y3, x[i] * r[3]));
            let xi = fma(-r[0], y1, t);
            x[i] = xi;
            y3 = y2;
            y2 = y1;
            y1 = xi;
        }
    }};
}

/// Forward `x_i = b_i d_i - sum_k (L_{i,i-k} d_i) x_{i-k}`, then backward with the rows of
/// Lᵀ; the farthest term first, as the other substitutions sum.
#[inline(always)]
fn solve_fixed_body<const P: usize>(fwd: &[f64], bwd: &[f64], x: &mut [f64], fma: impl Fn(f64, f64, f64) -> f64) {
    let w = P + 1;
    let n = x.len();
    // win[k] holds the unknown k + 1 rows back (forward) or ahead (backward)
    let mut win = [0.0f64; P];
    for i in 0..n {
        let r = &fwd[i * w..i * w + w];
        let mut s = x[i] * r[P];
        for k in (0..P).rev() {
            s = fma(-r[P - 1 - k], win[k], s);
        }
        for k in (1..P).rev() {
            win[k] = win[k - 1];
        }
        win[0] = s;
        x[i] = s;
    }
    let mut win = [0.0f64; P];
    for i in (0..n).rev() {
        let r = &bwd[i * w..i * w + w];
        let mut s = x[i] * r[P];
        for k in (0..P).rev() {
            s = fma(-r[k], win[k], s);
        }
        for k in (1..P).rev() {
            win[k] = win[k - 1];
        }
        win[0] = s;
        x[i] = s;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn solve_fixed_fma<const P: usize>(fwd: &[f64], bwd: &[f64], x: &mut [f64]) {
    solve_fixed_body::<P>(fwd, bwd, x, |a: f64, b: f64, c: f64| a.mul_add(b, c))
}

/// Solve by a [`TwoEnded`] factor: the top's and the bottom's substitutions side by side.
fn two_ended<const P: usize>(t: &TwoEnded, x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports FMA, checked just above.
            unsafe { two_ended_fma::<P>(t, x) };
            return;
        }
    }
    two_ended_body::<P>(t, x, |a: f64, b: f64, c: f64| a * b + c);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn two_ended_fma<const P: usize>(t: &TwoEnded, x: &mut [f64]) {
    two_ended_body::<P>(t, x, |a: f64, b: f64, c: f64| a.mul_add(b, c))
}

/// One substitution row over pre-divided `r` (`P + 1` slots, the last the inverse diagonal):
/// `win[k]` holds the unknown `k + 1` rows back, `far(k)` the slot multiplying it; the
/// farthest term first, so that only the last multiply-add waits for the row before. The
/// window goes in and out by value (kept in registers: shifting an array in place made
/// the compiler spill it and stall on the partial store forwarding).
#[inline(always)]
fn sub_row<const P: usize>(r: &[f64], b: f64, win: [f64; P], far: impl Fn(usize) -> usize, fma: &impl Fn(f64, f64, f64) -> f64) -> (f64, [f64; P]) {
    let mut s = b * r[P];
    for k in (0..P).rev() {
        s = fma(-r[far(k)], win[k], s);
    }
    (s, std::array::from_fn(|k| if k == 0 { s } else { win[k - 1] }))
}

#[inline(always)]
fn two_ended_body<const P: usize>(t: &TwoEnded, x: &mut [f64], fma: impl Fn(f64, f64, f64) -> f64) {
    let w = P + 1;
    let n = x.len();
    let k = t.k;
    let nb = n - k - P;
    let (tf, bf) = (&t.top_fwd[..k * w], &t.bot_fwd[..nb * w]);
    let (tb, bb) = (&t.top_bwd[..k * w], &t.bot_bwd[..nb * w]);
    let fwd_slot = |j: usize| P - 1 - j;
    let bwd_slot = |j: usize| j;
    // forward: the top from row 0 down, the bottom from row n - 1 up (its row i), side by side
    let (mut wt, mut wb) = ([0.0f64; P], [0.0f64; P]);
    let common = k.min(nb);
    // P rows a round: the window's rotation comes back to its registers (no moves)
    let rounds = common / P;
    let (tf_r, bf_r) = (&tf[..rounds * P * w], &bf[..rounds * P * w]);
    let (x_top, x_rest) = x.split_at_mut(rounds * P);
    let rest_len = x_rest.len();
    let x_bot = &mut x_rest[rest_len - rounds * P..];
    // (chunks of P rows and P unknowns: every index below is known at compile time)
    let tops = tf_r.chunks_exact(w * P).zip(x_top.chunks_exact_mut(P));
    let bottoms = bf_r.chunks_exact(w * P).zip(x_bot.rchunks_exact_mut(P));
    for ((rt, xt), (rb, xb)) in tops.zip(bottoms) {
        for u in 0..P {
            (xt[u], wt) = sub_row::<P>(&rt[u * w..u * w + w], xt[u], wt, fwd_slot, &fma);
            (xb[P - 1 - u], wb) = sub_row::<P>(&rb[u * w..u * w + w], xb[P - 1 - u], wb, fwd_slot, &fma);
        }
    }
    for i in rounds * P..common {
        (x[i], wt) = sub_row::<P>(&tf[i * w..i * w + w], x[i], wt, fwd_slot, &fma);
        (x[n - 1 - i], wb) = sub_row::<P>(&bf[i * w..i * w + w], x[n - 1 - i], wb, fwd_slot, &fma);
    }
    for i in common..k {
        (x[i], wt) = sub_row::<P>(&tf[i * w..i * w + w], x[i], wt, fwd_slot, &fma);
    }
    for i in common..nb {
        (x[n - 1 - i], wb) = sub_row::<P>(&bf[i * w..i * w + w], x[n - 1 - i], wb, fwd_slot, &fma);
    }
    // the middle: x_M = S^-1 (b_M - X_T z_T - X_B z_B), then z_T -= X_Tᵀ x_M (and z_B)
    let mut r = [0.0f64; P];
    for (m, rm) in r.iter_mut().enumerate() {
        let mut s = x[k + m];
        for c in 0..P {
            s -= t.x_top[m * P + c] * x[k - P + c] + t.x_bot[m * P + c] * x[k + P + c];
        }
        *rm = s;
    }
    for m in 0..P {
        x[k + m] = (0..P).fold(0.0, |s, q| fma(t.s_inv[m * P + q], r[q], s));
    }
    for c in 0..P {
        let (mut dt, mut db) = (0.0, 0.0);
        for m in 0..P {
            dt += t.x_top[m * P + c] * x[k + m];
            db += t.x_bot[m * P + c] * x[k + m];
        }
        x[k - P + c] -= dt;
        x[k + P + c] -= db;
    }
    // backward: both from the middle out
    let (mut wt, mut wb) = ([0.0f64; P], [0.0f64; P]);
    {
        // P rows a round, as forward
        let (x_top, x_rest) = x.split_at_mut(k);
        let x_bot = &mut x_rest[P..];
        let (t_len, b_len) = (k - rounds * P, nb - rounds * P);
        let tops = tb[t_len * w..].rchunks_exact(w * P).zip(x_top[t_len..].rchunks_exact_mut(P));
        let bottoms = bb[b_len * w..].rchunks_exact(w * P).zip(x_bot[..rounds * P].chunks_exact_mut(P));
        for ((rt, xt), (rb, xb)) in tops.zip(bottoms) {
            for u in (0..P).rev() {
                (xt[u], wt) = sub_row::<P>(&rt[u * w..u * w + w], xt[u], wt, bwd_slot, &fma);
                (xb[P - 1 - u], wb) = sub_row::<P>(&rb[u * w..u * w + w], xb[P - 1 - u], wb, bwd_slot, &fma);
            }
        }
    }
    for i in rounds * P..common {
        let (it, ib) = (k - 1 - i, nb - 1 - i);
        (x[it], wt) = sub_row::<P>(&tb[it * w..it * w + w], x[it], wt, bwd_slot, &fma);
        (x[n - 1 - ib], wb) = sub_row::<P>(&bb[ib * w..ib * w + w], x[n - 1 - ib], wb, bwd_slot, &fma);
    }
    for i in common..k {
        let it = k - 1 - i;
        (x[it], wt) = sub_row::<P>(&tb[it * w..it * w + w], x[it], wt, bwd_slot, &fma);
    }
    for i in common..nb {
        let ib = nb - 1 - i;
        (x[n - 1 - ib], wb) = sub_row::<P>(&bb[ib * w..ib * w + w], x[n - 1 - ib], wb, bwd_slot, &fma);
    }
}

fn solve_p3_plain(fwd: &[f64], bwd: &[f64], x: &mut [f64]) {
    solve_p3_body!(fwd, bwd, x, |a: f64, b: f64, c: f64| a * b + c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn solve_p3_fma(fwd: &[f64], bwd: &[f64], x: &mut [f64]) {
    solve_p3_body!(fwd, bwd, x, |a: f64, b: f64, c: f64| a.mul_add(b, c))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize, p: usize) -> SymBand {
        let mut a = SymBand::zeros(n, p);
        for i in 0..n {
            for k in 0..=p {
                if i + k < p {
                    continue;
                }
                let j = i + k - p;
                a.data[i * (p + 1) + k] = if i == j { 4.0 + i as f64 * 0.01 } else { -0.7 / (1.0 + (i - j) as f64) + 0.001 * j as f64 };
            }
        }
        a
    }

    #[test]
    fn cholesky_solves_banded_system() {
        let a = spd(40, 3);
        let x_true: Vec<f64> = (0..40).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; 40];
        a.matvec(&x_true, &mut b);
        let f = BandCholesky::factor(&a, "a").unwrap();
        f.solve_in_place(&mut b);
        for (x, y) in b.iter().zip(&x_true) {
            assert!((x - y).abs() < 1e-13, "{x} vs {y}");
        }
    }

    #[test]
    fn every_fixed_bandwidth_solves_as_the_generic_path_does() {
        for p in 1..=11 {
            let a = spd(57, p);
            let x_true: Vec<f64> = (0..57).map(|i| (i as f64 * 0.61).cos()).collect();
            let mut b = vec![0.0; 57];
            a.matvec(&x_true, &mut b);
            let f = BandCholesky::factor(&a, "a").unwrap();
            let (mut fast, mut generic) = (b.clone(), b.clone());
            f.solve_in_place(&mut fast);
            f.solve_generic(&mut generic);
            for i in 0..57 {
                assert!((fast[i] - x_true[i]).abs() < 1e-12, "p = {p}, row {i}: {} vs {}", fast[i], x_true[i]);
                assert!((fast[i] - generic[i]).abs() < 1e-13, "p = {p}, row {i}");
            }
        }
    }

    #[test]
    fn a_long_band_solved_from_both_ends_is_the_solution() {
        for p in 1..=11 {
            for n in [63, 64, 65, 97, 200, 201] {
                let a = spd(n, p);
                let x_true: Vec<f64> = (0..n).map(|i| (i as f64 * 0.43).sin() + 0.1).collect();
                let mut b = vec![0.0; n];
                a.matvec(&x_true, &mut b);
                let f = BandCholesky::factor(&a, "a").unwrap();
                assert_eq!(f.two_ended.is_some(), n >= 64.max(8 * p) && p == 3, "p = {p}, n = {n}");
                let (mut both, mut one) = (b.clone(), b.clone());
                f.solve_in_place(&mut both);
                f.solve_one_end(&mut one);
                for i in 0..n {
                    assert!((both[i] - x_true[i]).abs() < 1e-12, "p = {p}, n = {n}, row {i}: {} vs {}", both[i], x_true[i]);
                    assert!((both[i] - one[i]).abs() < 1e-13, "p = {p}, n = {n}, row {i}");
                }
            }
        }
    }

    #[test]
    #[ignore = "timing, run by hand: cargo test --release -p railvib-core two_ended_timing -- --ignored --nocapture"]
    fn two_ended_timing() {
        for (n, p) in [(428, 3), (2218, 3)] {
            let a = spd(n, p);
            let f = BandCholesky::factor(&a, "a").unwrap();
            let b: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
            let mut x = b.clone();
            let reps = 20000;
            for round in 0..3 {
                let t = std::time::Instant::now();
                for _ in 0..reps {
                    x.copy_from_slice(&b);
                    f.solve_one_end(&mut x);
                }
                let one = t.elapsed().as_secs_f64() / reps as f64;
                let t = std::time::Instant::now();
                for _ in 0..reps {
                    x.copy_from_slice(&b);
                    f.solve_in_place(&mut x);
                }
                let both = t.elapsed().as_secs_f64() / reps as f64;
                println!("n {n} p {p} round {round}: one end {:.3} us, both ends {:.3} us, ratio {:.2}", one * 1e6, both * 1e6, both / one);
            }
        }
    }

    #[test]
    fn matvec_matches_dense_definition() {
        let a = spd(10, 2);
        let x: Vec<f64> = (0..10).map(|i| 1.0 + i as f64).collect();
        let mut y = vec![0.0; 10];
        a.matvec(&x, &mut y);
        for i in 0..10 {
            let dense: f64 = (0..10).map(|j| a.get(i, j) * x[j]).sum();
            assert!((dense - y[i]).abs() < 1e-12);
        }
        let mut y2 = vec![0.0; 10];
        let z: Vec<f64> = x.iter().map(|v| -2.0 * v).collect();
        matvec2(&a, &x, &a, &z, &mut y2);
        for i in 0..10 {
            assert!((y2[i] + y[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn p3_solve_agrees_with_generic_code() {
        let a = spd(30, 3);
        let x: Vec<f64> = (0..30).map(|i| (i as f64).cos()).collect();
        let mut y1 = vec![0.0; 30];
        a.matvec(&x, &mut y1);
        let f = BandCholesky::factor(&a, "a").unwrap();
        let mut s1 = y1.clone();
        let mut s2 = y1.clone();
        f.solve_p3(&mut s1);
        f.solve_generic(&mut s2);
        let mut s3 = y1.clone();
        solve_p3_plain(&f.fwd, &f.bwd, &mut s3);
        for i in 0..30 {
            assert!((s1[i] - s3[i]).abs() < 1e-14);
        }
        for i in 0..30 {
            assert!((s1[i] - s2[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn indefinite_matrix_is_rejected() {
        let mut a = spd(5, 1);
        a.data[2 * 2 + 1] = -1.0;
        assert!(matches!(BandCholesky::factor(&a, "a"), Err(CoreError::NotPositiveDefinite { row: 2, .. })));
    }
}
