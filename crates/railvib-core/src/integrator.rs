//! Time integrators: one coefficient set for the implicit Newmark / HHT-α / generalized-α
//! family, and Zhai's explicit predictor–corrector.
//!
//! **The α family** (Chung & Hulbert 1993; HHT-α is `α_m = 0`, Newmark is `α_m = α_f = 0`):
//! equilibrium is enforced at the intermediate times
//!
//! ```text
//! M a_{n+1-α_m} + C v_{n+1-α_f} + K u_{n+1-α_f} = F(t_{n+1-α_f}),   x_{n+1-α} = (1-α) x_{n+1} + α x_n
//! ```
//!
//! with the Newmark relations `a_{n+1} = a0 u_{n+1} + h_a`, `v_{n+1} = a1 u_{n+1} + h_v`
//! (`h_a = -(a0 u_n + a2 v_n + a3 a_n)`, `h_v = -(a1 u_n + a4 v_n + a5 a_n)`). Divided by
//! `1 - α_f`, the step is one linear system in `u_{n+1}`:
//!
//! ```text
//! (K + c_m M + a1 C) u_{n+1} = F_{n+1} + w_F F_n - M h_M - C h_C - K h_K
//! c_m = (1-α_m) a0 / (1-α_f),   w_F = α_f / (1-α_f)
//! h_M = ((1-α_m) h_a + α_m a_n) / (1-α_f),   h_C = h_v + w_F v_n,   h_K = w_F u_n
//! ```
//!
//! so a stepper needs only the history terms of `M`, `C` and `K` and the weight `w_F` of the
//! previous step's force. Newmark has `h_M = h_a`, `h_C = h_v`, `h_K = 0`, `w_F = 0`.
//!
//! **Zhai's explicit scheme** (Zhai 1996, *Two simple fast integration methods for large-scale
//! dynamic problems in engineering*):
//!
//! ```text
//! u_{n+1} = u_n + dt v_n + (1/2 + ψ) dt² a_n - ψ dt² a_{n-1}
//! v_{n+1} = v_n + (1 + φ) dt a_n - φ dt a_{n-1}
//! ```
//!
//! then `a_{n+1}` from the equations of motion at `t_{n+1}`; the first step uses `ψ = φ = 0`
//! (`a_{-1} = a_0`). It is second order for `φ = 1/2`, first order otherwise, and
//! conditionally stable: [`Zhai::critical_omega_dt`] gives the bound on `ω dt`.

use crate::CoreError;

/// Coefficients of one member of the implicit α family at a fixed time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaSet {
    pub dt: f64,
    pub beta: f64,
    pub gamma: f64,
    pub alpha_m: f64,
    pub alpha_f: f64,
    pub a0: f64,
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    pub a4: f64,
    pub a5: f64,
}

fn check(name: &str, x: f64, ok: bool, allowed: &str) -> Result<(), CoreError> {
    if ok && x.is_finite() {
        Ok(())
    } else {
        Err(CoreError::input(name, format!("{x} is not allowed: {allowed}")))
    }
}

impl AlphaSet {
    /// The general set; `newmark`, `hht` and `generalized_alpha` pick its parameters.
    pub fn new(dt: f64, beta: f64, gamma: f64, alpha_m: f64, alpha_f: f64) -> Result<Self, CoreError> {
        check("dt", dt, dt > 0.0, "must be positive and finite")?;
        check("beta", beta, beta > 0.0, "must be positive")?;
        check("gamma", gamma, gamma > 0.0, "must be positive")?;
        check("alpha_f", alpha_f, (0.0..1.0).contains(&alpha_f), "must be in [0, 1)")?;
        check("alpha_m", alpha_m, alpha_m < 1.0, "must be below 1")?;
        Ok(AlphaSet {
            dt,
            beta,
            gamma,
            alpha_m,
            alpha_f,
            a0: 1.0 / (beta * dt * dt),
            a1: gamma / (beta * dt),
            a2: 1.0 / (beta * dt),
            a3: 1.0 / (2.0 * beta) - 1.0,
            a4: gamma / beta - 1.0,
            a5: dt * (gamma / (2.0 * beta) - 1.0),
        })
    }

    pub fn newmark(dt: f64, beta: f64, gamma: f64) -> Result<Self, CoreError> {
        Self::new(dt, beta, gamma, 0.0, 0.0)
    }

    /// Hilber–Hughes–Taylor with `alpha` in [-1/3, 0] (Hilber's sign): `α_f = -alpha`,
    /// `γ = 1/2 - alpha`, `β = (1 - alpha)² / 4`; spectral radius at `ω dt → ∞` is
    /// `(1 + alpha) / (1 - alpha)`.
    pub fn hht(dt: f64, alpha: f64) -> Result<Self, CoreError> {
        check("alpha", alpha, (-1.0 / 3.0 - 1e-12..=0.0).contains(&alpha), "must be in [-1/3, 0]")?;
        Self::new(dt, 0.25 * (1.0 - alpha) * (1.0 - alpha), 0.5 - alpha, 0.0, -alpha)
    }

    /// Chung–Hulbert generalized-α with spectral radius `rho_inf` in [0, 1] at `ω dt → ∞`:
    /// `α_m = (2ρ - 1)/(ρ + 1)`, `α_f = ρ/(ρ + 1)`, `γ = 1/2 - α_m + α_f`,
    /// `β = (1 - α_m + α_f)² / 4` (second order, high-frequency dissipation maximal).
    pub fn generalized_alpha(dt: f64, rho_inf: f64) -> Result<Self, CoreError> {
        check("spectral_radius", rho_inf, (0.0..=1.0).contains(&rho_inf), "must be in [0, 1]")?;
        let am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let af = rho_inf / (rho_inf + 1.0);
        let g = 0.5 - am + af;
        Self::new(dt, 0.25 * (1.0 - am + af) * (1.0 - am + af), g, am, af)
    }

    /// Coefficient of `M` in the effective matrix `K + c_m M + a1 C`.
    pub fn mass_coefficient(&self) -> f64 {
        (1.0 - self.alpha_m) * self.a0 / (1.0 - self.alpha_f)
    }

    /// Coefficient of `C` in the effective matrix.
    pub fn damping_coefficient(&self) -> f64 {
        self.a1
    }

    /// Weight `w_F` of the previous step's force (and of `K u_n` through `h_K`).
    pub fn force_weight(&self) -> f64 {
        self.alpha_f / (1.0 - self.alpha_f)
    }

    /// True for plain Newmark (no `K` history, no previous-force term).
    pub fn is_newmark(&self) -> bool {
        self.alpha_m == 0.0 && self.alpha_f == 0.0
    }

    /// Newmark history parts `(h_a, h_v)` of one DOF.
    #[inline]
    pub fn newmark_history(&self, u: f64, v: f64, a: f64) -> (f64, f64) {
        (-(self.a0 * u + self.a2 * v + self.a3 * a), -(self.a1 * u + self.a4 * v + self.a5 * a))
    }

    /// All history terms of one DOF: `(h_a, h_v, h_M, h_C, h_K)`.
    #[inline]
    pub fn history(&self, u: f64, v: f64, a: f64) -> History {
        let (ha, hv) = self.newmark_history(u, v, a);
        let wf = self.force_weight();
        History { acc: ha, vel: hv, mass: ((1.0 - self.alpha_m) * ha + self.alpha_m * a) / (1.0 - self.alpha_f), damping: hv + wf * v, stiffness: wf * u }
    }
}

/// History terms of one DOF for one step of the α family.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct History {
    pub acc: f64,
    pub vel: f64,
    pub mass: f64,
    pub damping: f64,
    pub stiffness: f64,
}

/// Zhai's explicit scheme.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Zhai {
    pub dt: f64,
    pub psi: f64,
    pub phi: f64,
}

impl Zhai {
    pub fn new(dt: f64, psi: f64, phi: f64) -> Result<Self, CoreError> {
        check("dt", dt, dt > 0.0, "must be positive and finite")?;
        check("psi", psi, (0.0..=1.0).contains(&psi), "must be in [0, 1]")?;
        check("phi", phi, (0.0..=1.0).contains(&phi), "must be in [0, 1]")?;
        let z = Zhai { dt, psi, phi };
        if z.critical_omega_dt() <= 0.0 {
            return Err(CoreError::input("psi", format!("psi = {psi} with phi = {phi} is unstable at every time step (Zhai recommends psi = phi = 0.5)")));
        }
        Ok(z)
    }

    /// Spectral radius of one step of the oscillator `a + 2 ζ ω v + ω² u = 0` at `Ω = ω dt`
    /// (steady recurrence, state `(u, dt v, dt² a_{n-1})`; the damping is explicit too).
    pub fn spectral_radius(&self, omega_dt: f64, zeta: f64) -> f64 {
        let (w2, c) = (omega_dt * omega_dt, 2.0 * zeta * omega_dt);
        let (psi, phi) = (self.psi, self.phi);
        // A = dt² a_n = -(Ω² U + 2ζΩ V)
        let (p1, p2) = (0.5 + psi, 1.0 + phi);
        let t = [[1.0 - p1 * w2, 1.0 - p1 * c, -psi], [-p2 * w2, 1.0 - p2 * c, -phi], [-w2, -c, 0.0]];
        spectral_radius3(&t)
    }

    /// The largest `Ω = ω dt` below which the scheme is stable for the damping ratio `zeta`
    /// (spectral radius <= 1 on all of `(0, Ω]`), found by a scan and bisection; 0 when it is
    /// unstable at small `Ω` too. Undamped, with `ψ = φ = 1/2`, it is 2, as for the central
    /// difference method; damping lowers it.
    pub fn critical_omega_dt_damped(&self, zeta: f64) -> f64 {
        let unstable = |w: f64| self.spectral_radius(w, zeta) > 1.0 + 1e-9;
        let mut lo = 0.0;
        let mut w = 1e-3;
        while w <= 4.0 {
            if unstable(w) {
                let mut hi = w;
                if lo == 0.0 {
                    return 0.0;
                }
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if unstable(mid) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                return lo;
            }
            lo = w;
            w += 1e-3;
        }
        lo
    }

    /// [`Self::critical_omega_dt_damped`] without damping.
    pub fn critical_omega_dt(&self) -> f64 {
        self.critical_omega_dt_damped(0.0)
    }
}

/// Spectral radius of a real 3 x 3 matrix, from the roots of its characteristic polynomial.
pub fn spectral_radius3(t: &[[f64; 3]; 3]) -> f64 {
    let tr = t[0][0] + t[1][1] + t[2][2];
    let minors = t[0][0] * t[1][1] - t[0][1] * t[1][0] + t[0][0] * t[2][2] - t[0][2] * t[2][0] + t[1][1] * t[2][2] - t[1][2] * t[2][1];
    let det = t[0][0] * (t[1][1] * t[2][2] - t[1][2] * t[2][1]) - t[0][1] * (t[1][0] * t[2][2] - t[1][2] * t[2][0]) + t[0][2] * (t[1][0] * t[2][1] - t[1][1] * t[2][0]);
    // z^3 + b z^2 + c z + d
    let (b, c, d) = (-tr, minors, -det);
    let p = |z: f64| ((z + b) * z + c) * z + d;
    // one real root by bisection on a bracket from the Cauchy bound
    let bound = 1.0 + b.abs().max(c.abs()).max(d.abs());
    let (mut lo, mut hi) = (-bound, bound);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (p(mid) > 0.0) == (p(hi) > 0.0) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let r = 0.5 * (lo + hi);
    // deflate: z^2 + (b + r) z + (c + r (b + r))
    let (b2, c2) = (b + r, c + r * (b + r));
    let disc = b2 * b2 - 4.0 * c2;
    let quad = if disc >= 0.0 {
        let s = disc.sqrt();
        (0.5 * (-b2 + s)).abs().max((0.5 * (-b2 - s)).abs())
    } else {
        c2.abs().sqrt()
    };
    r.abs().max(quad)
}

/// The time integrator of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// Newmark, HHT-α or generalized-α.
    Implicit(AlphaSet),
    /// Zhai's explicit predictor–corrector.
    Zhai(Zhai),
}

impl Integrator {
    pub fn dt(&self) -> f64 {
        match self {
            Integrator::Implicit(s) => s.dt,
            Integrator::Zhai(z) => z.dt,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One step of an undamped unit-mass oscillator `a + w² u = f` with the α set, from
    /// `(u, v, a)` with forces `f_n`, `f_{n+1}`.
    fn sdof_step(s: &AlphaSet, w: f64, x: [f64; 3], f_n: f64, f_n1: f64) -> [f64; 3] {
        let h = s.history(x[0], x[1], x[2]);
        let k = w * w;
        let u = (f_n1 + s.force_weight() * f_n - h.mass - k * h.stiffness) / (k + s.mass_coefficient());
        [u, s.a1 * u + h.vel, s.a0 * u + h.acc]
    }

    fn amplification(s: &AlphaSet, w: f64) -> [[f64; 3]; 3] {
        let mut t = [[0.0; 3]; 3];
        for c in 0..3 {
            let mut e = [0.0; 3];
            e[c] = 1.0;
            let y = sdof_step(s, w, e, 0.0, 0.0);
            for r in 0..3 {
                t[r][c] = y[r];
            }
        }
        t
    }

    #[test]
    fn spectral_radius_at_infinite_frequency() {
        let dt = 1.0;
        let w = 1e7; // w dt -> infinity
        for rho in [0.0, 0.3, 0.6, 0.9, 1.0] {
            let s = AlphaSet::generalized_alpha(dt, rho).unwrap();
            let r = spectral_radius3(&amplification(&s, w));
            assert!((r - rho).abs() < 1e-3, "rho_inf {rho}: {r}");
        }
        for alpha in [-1.0 / 3.0, -0.2, -0.05, 0.0] {
            let s = AlphaSet::hht(dt, alpha).unwrap();
            let r = spectral_radius3(&amplification(&s, w));
            let expected = (1.0 + alpha) / (1.0 - alpha);
            assert!((r - expected).abs() < 1e-3, "alpha {alpha}: {r} vs {expected}");
        }
    }

    #[test]
    fn newmark_is_the_alpha_set_with_zero_alphas() {
        let s = AlphaSet::generalized_alpha(1e-3, 1.0).unwrap();
        assert!((s.beta - 0.25).abs() < 1e-15 && (s.gamma - 0.5).abs() < 1e-15);
        let n = AlphaSet::newmark(1e-3, 0.25, 0.5).unwrap();
        assert!(n.is_newmark() && !s.is_newmark());
        let h = n.history(0.1, 0.2, 0.3);
        assert_eq!((h.mass, h.damping, h.stiffness), (h.acc, h.vel, 0.0));
    }

    #[test]
    fn every_alpha_member_is_second_order_on_a_forced_damped_oscillator() {
        // u'' + 2 z w u' + w^2 u = sin(t): errors at t = 2 against a fine-step reference of the
        // exact solution computed in closed form
        let (w, z) = (3.0f64, 0.05f64);
        let exact = |t: f64| -> (f64, f64) {
            // particular solution A sin t + B cos t plus homogeneous part fitted to u(0)=0, v(0)=0
            let den = (w * w - 1.0).powi(2) + (2.0 * z * w).powi(2);
            let (a, b) = ((w * w - 1.0) / den, -2.0 * z * w / den);
            let wd = w * (1.0 - z * z).sqrt();
            let (c1, c2) = (-b, (-a + z * w * (-b)) / wd);
            let e = (-z * w * t).exp();
            let u = a * t.sin() + b * t.cos() + e * (c1 * (wd * t).cos() + c2 * (wd * t).sin());
            let du = a * t.cos() - b * t.sin() - z * w * e * (c1 * (wd * t).cos() + c2 * (wd * t).sin()) + e * wd * (-c1 * (wd * t).sin() + c2 * (wd * t).cos());
            (u, du)
        };
        type Make = Box<dyn Fn(f64) -> AlphaSet>;
        let sets: Vec<(&str, Make)> = vec![
            ("newmark", Box::new(|dt| AlphaSet::newmark(dt, 0.25, 0.5).unwrap())),
            ("hht", Box::new(|dt| AlphaSet::hht(dt, -0.2).unwrap())),
            ("generalized-alpha", Box::new(|dt| AlphaSet::generalized_alpha(dt, 0.6).unwrap())),
        ];
        for (name, make) in sets {
            let errs: Vec<f64> = [0.02, 0.01, 0.005]
                .iter()
                .map(|&dt| {
                    let s = make(dt);
                    let n = (2.0 / dt).round() as usize;
                    let mut x = [0.0, 0.0, 0.0]; // a(0) = f(0) = 0
                    for i in 0..n {
                        let (t0, t1) = (i as f64 * dt, (i + 1) as f64 * dt);
                        let h = s.history(x[0], x[1], x[2]);
                        let (k, c) = (w * w, 2.0 * z * w);
                        let wf = s.force_weight();
                        let rhs = t1.sin() + wf * t0.sin() - h.mass - c * h.damping - k * h.stiffness;
                        let u = rhs / (k + s.mass_coefficient() + c * s.damping_coefficient());
                        x = [u, s.a1 * u + h.vel, s.a0 * u + h.acc];
                    }
                    let (ue, _) = exact(2.0);
                    (x[0] - ue).abs()
                })
                .collect();
            let o1 = (errs[0] / errs[1]).log2();
            let o2 = (errs[1] / errs[2]).log2();
            assert!((o1 - 2.0).abs() < 0.15 && (o2 - 2.0).abs() < 0.15, "{name}: {errs:?}");
        }
    }

    #[test]
    fn zhai_stability_bound_and_spectral_radius() {
        let z = Zhai::new(1e-3, 0.5, 0.5).unwrap();
        assert!((z.critical_omega_dt() - 2.0).abs() < 1e-6, "{}", z.critical_omega_dt());
        assert!(z.spectral_radius(1.9, 0.0) <= 1.0 + 1e-9 && z.spectral_radius(2.1, 0.0) > 1.0);
        // explicit damping lowers the limit, about as for the central difference method,
        // 2 (sqrt(1 + zeta^2) - zeta)
        for zeta in [0.5, 3.0] {
            let w = z.critical_omega_dt_damped(zeta);
            let cd = 2.0 * ((1.0f64 + zeta * zeta).sqrt() - zeta);
            assert!(w < 2.0 && (w / cd - 1.0).abs() < 0.5, "{zeta}: {w} vs {cd}");
        }
        assert!(Zhai::new(1e-3, 0.4, 0.4).is_err());
    }

    #[test]
    fn bad_parameters_are_named() {
        assert!(matches!(AlphaSet::hht(1e-3, -0.5), Err(CoreError::Input { name, .. }) if name == "alpha"));
        assert!(matches!(AlphaSet::generalized_alpha(1e-3, 1.5), Err(CoreError::Input { name, .. }) if name == "spectral_radius"));
        assert!(matches!(AlphaSet::newmark(0.0, 0.25, 0.5), Err(CoreError::Input { name, .. }) if name == "dt"));
    }
}
