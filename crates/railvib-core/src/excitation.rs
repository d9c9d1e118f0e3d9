//! The excitation of the contact: the rail surface profile `r(x)` along the line and each
//! wheel's own profile (a flat, out-of-roundness) as it rolls. Both are positive downward —
//! material missing under the contact, a dip of the rail or a flat of the wheel — so the
//! contact compression is `g = V - W - r` and its rate `gdot = dV/dt - dW/dt - v dr/dx`.
//!
//! Profiles arrive sampled on uniform grids (Python turns spectra, measured profiles and
//! defect shapes into samples fine enough for them, and the rail into the envelope the rolling
//! wheel traces over it) and are interpolated by cubic Hermite segments. The rail's slopes are
//! central differences (Catmull–Rom): `r` and `r'` are continuous, and a profile sampled from a
//! cubic is reproduced exactly. A wheel's profile may come with its exact slopes on both sides
//! of each sample (the drop of a flatted wheel's centre has a kink where the wheel tips from one
//! corner of the flat to the other): each segment then uses the right slope at its start and
//! the left slope at its end, so a kink at a sample is kept sharp.

use crate::CoreError;

/// A profile on the uniform grid `x0 + i dx`, zero (and flat) outside it.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledProfile {
    pub x0: f64,
    pub dx: f64,
    pub values: Vec<f64>,
}

/// A wheel's profile over its circumference `period` [m] of rolled distance, periodic;
/// `values[i]` at the rolled distance `i * period / n` from the wheel's position at t = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicProfile {
    pub period: f64,
    pub values: Vec<f64>,
    /// The position [m] at which `values[0]` is under the wheel (rolled distance is measured
    /// from there).
    pub start: f64,
    /// `dr/dx` just before and just after each sample (both empty: Catmull–Rom slopes).
    pub slope_left: Vec<f64>,
    pub slope_right: Vec<f64>,
}

/// `(value, d/dx)` of the cubic Hermite segment from `p1` to `p2` over a length `h` at the
/// fraction `t`, with end slopes `m1`, `m2` per segment length (`dr/dx * h`).
#[inline]
fn hermite(p1: f64, p2: f64, m1: f64, m2: f64, t: f64, h: f64) -> (f64, f64) {
    let (t2, t3) = (t * t, t * t * t);
    let v = (2.0 * t3 - 3.0 * t2 + 1.0) * p1 + (t3 - 2.0 * t2 + t) * m1 + (-2.0 * t3 + 3.0 * t2) * p2 + (t3 - t2) * m2;
    let d = (6.0 * t2 - 6.0 * t) * p1 + (3.0 * t2 - 4.0 * t + 1.0) * m1 + (-6.0 * t2 + 6.0 * t) * p2 + (3.0 * t2 - 2.0 * t) * m2;
    (v, d / h)
}

#[inline]
fn hermite_segment(p: [f64; 4], t: f64, h: f64) -> (f64, f64) {
    // Catmull-Rom slopes at the two inner samples
    hermite(p[1], p[2], 0.5 * (p[2] - p[0]), 0.5 * (p[3] - p[1]), t, h)
}

fn finite_samples(name: &str, values: &[f64]) -> Result<(), CoreError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(CoreError::input(name, format!("sample {i} is not finite"))),
        None => Ok(()),
    }
}

impl SampledProfile {
    pub fn validate(&self, name: &str) -> Result<(), CoreError> {
        if !(self.dx > 0.0 && self.dx.is_finite() && self.x0.is_finite()) || self.values.len() < 2 {
            return Err(CoreError::input(name, format!("needs a finite start, a spacing > 0 and at least 2 samples (got dx = {}, {} samples)", self.dx, self.values.len())));
        }
        finite_samples(name, &self.values)
    }

    /// `(r, dr/dx)` at `x`.
    #[inline]
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let n = self.values.len();
        let s = (x - self.x0) / self.dx;
        if !(s >= 0.0 && s <= (n - 1) as f64) {
            return (0.0, 0.0);
        }
        let i = (s.floor() as usize).min(n - 2);
        let t = s - i as f64;
        let at = |k: isize| {
            let k = (i as isize + k).clamp(0, n as isize - 1) as usize;
            self.values[k]
        };
        hermite_segment([at(-1), at(0), at(1), at(2)], t, self.dx)
    }
}

impl PeriodicProfile {
    pub fn validate(&self, name: &str) -> Result<(), CoreError> {
        if !(self.period > 0.0 && self.period.is_finite() && self.start.is_finite()) || self.values.len() < 4 {
            return Err(CoreError::input(name, format!("needs a period > 0 and at least 4 samples (got {}, {} samples)", self.period, self.values.len())));
        }
        let n = self.values.len();
        let slopes = (self.slope_left.len(), self.slope_right.len());
        if slopes != (0, 0) && slopes != (n, n) {
            return Err(CoreError::input(name, format!("slope_left and slope_right must both be empty or both have one entry per sample ({n}); got {} and {}", slopes.0, slopes.1)));
        }
        finite_samples(name, &self.values)?;
        finite_samples(&format!("{name}.slope_left"), &self.slope_left)?;
        finite_samples(&format!("{name}.slope_right"), &self.slope_right)
    }

    /// `(r, dr/dx)` of the wheel at position `x`.
    #[inline]
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let n = self.values.len();
        let h = self.period / n as f64;
        let s = (x - self.start).rem_euclid(self.period) / h;
        let i = (s.floor() as usize).min(n - 1);
        let t = s - i as f64;
        let at = |k: isize| self.values[(i as isize + k).rem_euclid(n as isize) as usize];
        if self.slope_right.is_empty() {
            return hermite_segment([at(-1), at(0), at(1), at(2)], t, h);
        }
        let next = (i + 1) % n;
        hermite(self.values[i], self.values[next], self.slope_right[i] * h, self.slope_left[next] * h, t, h)
    }
}

/// The rail surface profile seen by the wheels, and each wheel's own.
#[derive(Clone, Debug, Default)]
pub struct Excitation {
    /// The rail surface as the wheels see it: one profile, or one per wheel radius (the
    /// envelope a rolling wheel traces depends on its radius). Empty: a smooth rail.
    pub rails: Vec<SampledProfile>,
    /// Which of `rails` each wheel sees (empty: every wheel sees `rails[0]`).
    pub rail_of_wheel: Vec<usize>,
    /// One entry per wheel (empty: no wheel defects).
    pub wheels: Vec<Option<PeriodicProfile>>,
}

impl Excitation {
    pub fn smooth() -> Self {
        Excitation::default()
    }

    /// One rail profile for every wheel.
    pub fn with_rail(rail: SampledProfile) -> Self {
        Excitation { rails: vec![rail], ..Excitation::default() }
    }

    /// The rail profile wheel `wheel` sees (None: a smooth rail).
    #[inline]
    pub fn rail(&self, wheel: usize) -> Option<&SampledProfile> {
        self.rails.get(self.rail_of_wheel.get(wheel).copied().unwrap_or(0))
    }

    pub fn validate(&self, n_wheels: usize) -> Result<(), CoreError> {
        for (k, r) in self.rails.iter().enumerate() {
            r.validate(&format!("excitation.rails[{k}]"))?;
        }
        if !self.rail_of_wheel.is_empty() {
            if self.rail_of_wheel.len() != n_wheels {
                return Err(CoreError::input("excitation.rail_of_wheel", format!("has {} entries, expected one per wheel ({n_wheels})", self.rail_of_wheel.len())));
            }
            if let Some(j) = self.rail_of_wheel.iter().position(|&k| k >= self.rails.len()) {
                return Err(CoreError::input("excitation.rail_of_wheel", format!("entry {j} names rail profile {} of {}", self.rail_of_wheel[j], self.rails.len())));
            }
        }
        if !self.wheels.is_empty() && self.wheels.len() != n_wheels {
            return Err(CoreError::input("excitation.wheels", format!("has {} entries, expected one per wheel ({n_wheels})", self.wheels.len())));
        }
        for (j, w) in self.wheels.iter().enumerate() {
            if let Some(w) = w {
                w.validate(&format!("excitation.wheels[{j}]"))?;
            }
        }
        Ok(())
    }

    /// `(r, dr/dx)` under wheel `wheel` at position `x` (rail plus wheel).
    #[inline]
    pub fn profile(&self, wheel: usize, x: f64, _t: f64) -> (f64, f64) {
        let (mut r, mut dr) = match self.rail(wheel) {
            Some(p) => p.eval(x),
            None => (0.0, 0.0),
        };
        if let Some(Some(w)) = self.wheels.get(wheel) {
            let (a, b) = w.eval(x);
            r += a;
            dr += b;
        }
        (r, dr)
    }

    pub fn is_smooth(&self) -> bool {
        self.rails.is_empty() && self.wheels.iter().all(|w| w.is_none())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_reproduces_a_cubic_and_its_slope_inside_the_grid() {
        let f = |x: f64| 1e-3 * (0.3 + 0.5 * x - 0.2 * x * x + 0.05 * x * x * x);
        let df = |x: f64| 1e-3 * (0.5 - 0.4 * x + 0.15 * x * x);
        let p = SampledProfile { x0: -1.0, dx: 0.25, values: (0..=24).map(|i| f(-1.0 + 0.25 * i as f64)).collect() };
        for k in 0..100 {
            let x = -0.7 + 0.045 * k as f64;
            let (v, d) = p.eval(x);
            // Catmull-Rom slopes are exact for quadratics; a cubic's come within O(dx^2)
            assert!((v - f(x)).abs() < 2e-3 * 1e-3 * 0.25 * 0.25, "{x}: {v} vs {}", f(x));
            assert!((d - df(x)).abs() < 0.01 * 1e-3, "{x}: {d} vs {}", df(x));
        }
        assert_eq!(p.eval(-1.5), (0.0, 0.0));
        assert_eq!(p.eval(6.0), (0.0, 0.0));
    }

    #[test]
    fn periodic_profile_wraps_and_adds_to_the_rail() {
        let n = 64;
        let period = 2.0;
        let w = PeriodicProfile { period, start: 0.3, values: (0..n).map(|i| (2.0 * std::f64::consts::PI * i as f64 / n as f64).sin()).collect(), slope_left: vec![], slope_right: vec![] };
        let (a, _) = w.eval(0.3 + 0.5);
        let (b, _) = w.eval(0.3 + 0.5 + 3.0 * period);
        assert!((a - b).abs() < 1e-12 && (a - 1.0).abs() < 1e-3);
        let (_, d) = w.eval(0.3);
        assert!((d - 2.0 * std::f64::consts::PI / period).abs() < 1e-2);
        let e = Excitation { rails: vec![SampledProfile { x0: 0.0, dx: 1.0, values: vec![1.0; 10] }], rail_of_wheel: vec![], wheels: vec![None, Some(w)] };
        e.validate(2).unwrap();
        assert_eq!(e.profile(0, 5.0, 0.0), (1.0, 0.0));
        assert!((e.profile(1, 0.8, 0.0).0 - 2.0).abs() < 1e-3);
        assert!(e.validate(3).is_err());
    }

    #[test]
    fn a_kink_at_a_sample_stays_sharp_with_one_sided_slopes() {
        // |s| sampled with its one-sided slopes: reproduced exactly on both sides of the kink
        let n = 16;
        let h = 0.1;
        let xs: Vec<f64> = (0..n).map(|i| { let s = i as f64 * h; if s > 0.8 { s - 1.6 } else { s } }).collect();
        let w = PeriodicProfile {
            period: n as f64 * h,
            start: 0.0,
            values: xs.iter().map(|s| s.abs()).collect(),
            slope_left: xs.iter().map(|&s| if s > 0.0 { 1.0 } else { -1.0 }).collect(),
            slope_right: xs.iter().map(|&s| if s >= 0.0 { 1.0 } else { -1.0 }).collect(),
        };
        w.validate("w").unwrap();
        for &x in &[0.0, 0.013, 0.05, 0.31, -0.02, -0.37] {
            let (v, d) = w.eval(x);
            assert!((v - f64::abs(x)).abs() < 1e-12, "{x}: {v}");
            assert!((d - if x >= 0.0 { 1.0 } else { -1.0 }).abs() < 1e-12, "{x}: {d}");
        }
        let bad = PeriodicProfile { slope_right: vec![0.0; 3], ..w.clone() };
        assert!(bad.validate("w").is_err());
    }

    #[test]
    fn each_wheel_sees_its_own_rail() {
        let flat = |v: f64| SampledProfile { x0: 0.0, dx: 1.0, values: vec![v; 10] };
        let e = Excitation { rails: vec![flat(1.0), flat(2.0)], rail_of_wheel: vec![1, 0, 1], wheels: vec![] };
        e.validate(3).unwrap();
        assert_eq!((e.profile(0, 4.0, 0.0).0, e.profile(1, 4.0, 0.0).0, e.profile(2, 4.0, 0.0).0), (2.0, 1.0, 2.0));
        assert!(e.validate(2).is_err());
        assert!(Excitation { rail_of_wheel: vec![0, 2, 1], ..e }.validate(3).is_err());
    }
}
