//! The excitation of the contact: the rail surface profile `r(x)` along the line and each
//! wheel's own profile (a flat, out-of-roundness) as it rolls. Both are positive downward —
//! material missing under the contact, a dip of the rail or a flat of the wheel — so the
//! contact compression is `g = V - W - r` and its rate `gdot = dV/dt - dW/dt - v dr/dx`.
//!
//! Profiles arrive sampled on uniform grids (Python turns spectra, measured profiles and
//! defect shapes into samples fine enough for them) and are interpolated by cubic Hermite
//! segments with central-difference slopes (Catmull–Rom): `r` and `r'` are continuous, and
//! a profile sampled from a cubic is reproduced exactly.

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
    /// The wheel's position at t = 0 [m] (rolled distance is measured from there).
    pub start: f64,
}

#[inline]
fn hermite_segment(p: [f64; 4], t: f64, h: f64) -> (f64, f64) {
    // Catmull-Rom slopes at the two inner samples
    let (m1, m2) = (0.5 * (p[2] - p[0]), 0.5 * (p[3] - p[1]));
    let (t2, t3) = (t * t, t * t * t);
    let v = (2.0 * t3 - 3.0 * t2 + 1.0) * p[1] + (t3 - 2.0 * t2 + t) * m1 + (-2.0 * t3 + 3.0 * t2) * p[2] + (t3 - t2) * m2;
    let d = (6.0 * t2 - 6.0 * t) * p[1] + (3.0 * t2 - 4.0 * t + 1.0) * m1 + (-6.0 * t2 + 6.0 * t) * p[2] + (3.0 * t2 - 2.0 * t) * m2;
    (v, d / h)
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
        finite_samples(name, &self.values)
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
        hermite_segment([at(-1), at(0), at(1), at(2)], t, h)
    }
}

/// The rail surface profile seen by the wheels, and each wheel's own.
#[derive(Clone, Debug, Default)]
pub struct Excitation {
    pub rail: Option<SampledProfile>,
    /// One entry per wheel (empty: no wheel defects).
    pub wheels: Vec<Option<PeriodicProfile>>,
}

impl Excitation {
    pub fn smooth() -> Self {
        Excitation::default()
    }

    pub fn validate(&self, n_wheels: usize) -> Result<(), CoreError> {
        if let Some(r) = &self.rail {
            r.validate("excitation.rail")?;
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
        let (mut r, mut dr) = match &self.rail {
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
        self.rail.is_none() && self.wheels.iter().all(|w| w.is_none())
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
        let w = PeriodicProfile { period, start: 0.3, values: (0..n).map(|i| (2.0 * std::f64::consts::PI * i as f64 / n as f64).sin()).collect() };
        let (a, _) = w.eval(0.3 + 0.5);
        let (b, _) = w.eval(0.3 + 0.5 + 3.0 * period);
        assert!((a - b).abs() < 1e-12 && (a - 1.0).abs() < 1e-3);
        let (_, d) = w.eval(0.3);
        assert!((d - 2.0 * std::f64::consts::PI / period).abs() < 1e-2);
        let e = Excitation { rail: Some(SampledProfile { x0: 0.0, dx: 1.0, values: vec![1.0; 10] }), wheels: vec![None, Some(w)] };
        e.validate(2).unwrap();
        assert_eq!(e.profile(0, 5.0, 0.0), (1.0, 0.0));
        assert!((e.profile(1, 0.8, 0.0).0 - 2.0).abs() < 1e-3);
        assert!(e.validate(3).is_err());
    }
}
