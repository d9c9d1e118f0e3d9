//! Newmark-beta time integration coefficients and update.
//!
//! With `u_{n+1}` unknown: `a_{n+1} = a0 (u_{n+1} - u_n) - a2 v_n - a3 a_n`,
//! `v_{n+1} = a1 (u_{n+1} - u_n) - a4 v_n - a5 a_n`.

use crate::CoreError;

#[derive(Clone, Copy, Debug)]
pub struct Newmark {
    pub dt: f64,
    pub beta: f64,
    pub gamma: f64,
    pub a0: f64,
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    pub a4: f64,
    pub a5: f64,
}

impl Newmark {
    pub fn new(dt: f64, beta: f64, gamma: f64) -> Result<Self, CoreError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(CoreError::input("dt", format!("{dt} must be positive and finite")));
        }
        if !(beta > 0.0 && beta.is_finite()) {
            return Err(CoreError::input("beta", format!("{beta} must be positive")));
        }
        if !(gamma > 0.0 && gamma.is_finite()) {
            return Err(CoreError::input("gamma", format!("{gamma} must be positive")));
        }
        Ok(Newmark {
            dt,
            beta,
            gamma,
            a0: 1.0 / (beta * dt * dt),
            a1: gamma / (beta * dt),
            a2: 1.0 / (beta * dt),
            a3: 1.0 / (2.0 * beta) - 1.0,
            a4: gamma / beta - 1.0,
            a5: dt * (gamma / (2.0 * beta) - 1.0),
        })
    }

    /// History parts of acceleration and velocity: `a_{n+1} = a0 u_{n+1} + hist_acc`,
    /// `v_{n+1} = a1 u_{n+1} + hist_vel`.
    #[inline]
    pub fn history(&self, u: f64, v: f64, a: f64) -> (f64, f64) {
        (-(self.a0 * u + self.a2 * v + self.a3 * a), -(self.a1 * u + self.a4 * v + self.a5 * a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn average_acceleration_integrates_constant_acceleration_exactly() {
        // u = 0.5 g t^2 is reproduced exactly by any consistent Newmark scheme.
        let g = 9.81;
        let nm = Newmark::new(0.01, 0.25, 0.5).unwrap();
        let (mut u, mut v, mut a) = (0.0, 0.0, g);
        for n in 1..=100 {
            let t = n as f64 * nm.dt;
            let u_new = 0.5 * g * t * t;
            let (ha, hv) = nm.history(u, v, a);
            let a_new = nm.a0 * u_new + ha;
            let v_new = nm.a1 * u_new + hv;
            assert!((a_new - g).abs() < 1e-8, "{a_new}");
            assert!((v_new - g * t).abs() < 1e-10);
            u = u_new;
            v = v_new;
            a = a_new;
        }
    }

    #[test]
    fn harmonic_oscillator_period_error_is_second_order() {
        // trapezoidal rule: relative period elongation ~ (w dt)^2 / 12, so after one exact
        // period the phase lag, read from the velocity v = -w sin(lag), falls as dt^2
        let w: f64 = 2.0 * std::f64::consts::PI;
        let errs: Vec<f64> = [0.02, 0.01, 0.005]
            .iter()
            .map(|&dt| {
                let nm = Newmark::new(dt, 0.25, 0.5).unwrap();
                let (mut u, mut v, mut a) = (1.0, 0.0, -w * w);
                let n = (1.0 / dt).round() as usize;
                for _ in 0..n {
                    let (ha, hv) = nm.history(u, v, a);
                    // m a + k u = 0 with m = 1, k = w^2: (a0 + k) u = -ha
                    let u_new = -ha / (nm.a0 + w * w);
                    a = nm.a0 * u_new + ha;
                    v = nm.a1 * u_new + hv;
                    u = u_new;
                }
                (v / w).abs()
            })
            .collect();
        let order1 = (errs[0] / errs[1]).log2();
        let order2 = (errs[1] / errs[2]).log2();
        assert!((order1 - 2.0).abs() < 0.1 && (order2 - 2.0).abs() < 0.05, "{errs:?}");
    }
}
