//! Wheel–rail contact laws, per wheelset (the two wheel contacts in parallel).
//!
//! A law gives the force `R` that the wheelset presses on the rail from the compression
//! increment `g = V - W` (wheel minus rail displacement, positive downward, so positive `g`
//! compresses the contact) and its rate `gdot`. The solver works with the dynamic part
//! `f = R - Q`, `Q` the static load, and the partial derivatives of `R`.
//!
//! * `Linear`: `R = Q + k g + d gdot`; its own static compression is `Q / k`.
//! * `Power`: `R = K s(delta) |delta|^n + D |delta|^p gdot` with the total compression
//!   `delta = delta0 + g` (Hertz: `n = 3/2`, `K delta0^n = Q`); `s` is the sign.
//!
//! Two-sided laws act in tension too (the power law is extended as an odd function of
//! `delta`). A one-sided law gives `R = max(0, R_law)` while `delta > 0` and `R = 0` once the
//! wheel has lifted off (`delta <= 0`).

/// `a^n` for `a >= 0`, with the exponents of the Hertz laws done without `powf`.
#[inline]
fn power(a: f64, n: f64) -> f64 {
    if n == 1.5 {
        a * a.sqrt()
    } else if n == 2.0 {
        a * a
    } else if n == 1.0 {
        a
    } else if n == 0.0 {
        1.0
    } else {
        a.powf(n)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactLaw {
    Linear { stiffness: f64, damping: f64, static_load: f64, one_sided: bool },
    Power { stiffness: f64, exponent: f64, damping: f64, damping_exponent: f64, static_compression: f64, static_load: f64, one_sided: bool },
}

/// Force and its derivatives at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactEval {
    /// Dynamic part `R - Q` [N].
    pub force: f64,
    pub d_force_d_compression: f64,
    pub d_force_d_rate: f64,
}

impl ContactLaw {
    fn static_load(&self) -> f64 {
        match *self {
            ContactLaw::Linear { static_load, .. } | ContactLaw::Power { static_load, .. } => static_load,
        }
    }

    fn one_sided(&self) -> bool {
        match *self {
            ContactLaw::Linear { one_sided, .. } | ContactLaw::Power { one_sided, .. } => one_sided,
        }
    }

    /// Total compression `delta` for the increment `g`.
    pub fn compression(&self, g: f64) -> f64 {
        match *self {
            ContactLaw::Linear { stiffness, static_load, .. } => static_load / stiffness + g,
            ContactLaw::Power { static_compression, .. } => static_compression + g,
        }
    }

    #[inline]
    pub fn eval(&self, g: f64, gdot: f64) -> ContactEval {
        let q = self.static_load();
        let (r, dr_dg, dr_dgd) = match *self {
            ContactLaw::Linear { stiffness, damping, .. } => (q + stiffness * g + damping * gdot, stiffness, damping),
            ContactLaw::Power { stiffness, exponent, damping, damping_exponent, static_compression, .. } => {
                let delta = static_compression + g;
                let a = delta.abs();
                let s = delta.signum();
                let an = power(a, exponent);
                let ap = power(a, damping_exponent);
                let d_an = if a > 0.0 { exponent * an / a } else { 0.0 };
                let d_ap = if a > 0.0 { damping_exponent * ap / a } else { 0.0 };
                (stiffness * s * an + damping * ap * gdot, stiffness * d_an + damping * s * d_ap * gdot, damping * ap)
            }
        };
        if self.one_sided() && (self.compression(g) <= 0.0 || r <= 0.0) {
            return ContactEval { force: -q, d_force_d_compression: 0.0, d_force_d_rate: 0.0 };
        }
        ContactEval { force: r - q, d_force_d_compression: dr_dg, d_force_d_rate: dr_dgd }
    }

    /// True when the force is affine in `(g, gdot)`: one Newton step is then exact.
    pub fn is_linear(&self) -> bool {
        matches!(self, ContactLaw::Linear { one_sided: false, .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_derivatives(law: ContactLaw, g: f64, gd: f64) {
        let e = law.eval(g, gd);
        let h = 1e-10;
        let fd = (law.eval(g + h, gd).force - law.eval(g - h, gd).force) / (2.0 * h);
        assert!((fd - e.d_force_d_compression).abs() <= 1e-5 * e.d_force_d_compression.abs().max(1.0), "{fd} vs {}", e.d_force_d_compression);
        let fd = (law.eval(g, gd + 1e-6).force - law.eval(g, gd - 1e-6).force) / 2e-6;
        assert!((fd - e.d_force_d_rate).abs() <= 1e-5 * e.d_force_d_rate.abs().max(1.0));
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let lin = ContactLaw::Linear { stiffness: 2.5e9, damping: 2.5e5, static_load: 1.36e5, one_sided: false };
        check_derivatives(lin, 1e-5, 0.01);
        assert!(lin.is_linear());
        let q: f64 = 1.36e5;
        let c_h: f64 = 2.0 * 9.0e10;
        let d0 = (q / c_h).powf(2.0 / 3.0);
        for p in [1.5, 2.0] {
            let pow = ContactLaw::Power { stiffness: c_h, exponent: 1.5, damping: 3.0e9, damping_exponent: p, static_compression: d0, static_load: q, one_sided: true };
            check_derivatives(pow, 1e-5, 0.01);
            check_derivatives(pow, -0.3 * d0, -0.02);
            assert!(!pow.is_linear());
        }
    }

    #[test]
    fn hertz_gives_the_static_load_at_its_static_compression_and_no_tension_one_sided() {
        let (q, c_h): (f64, f64) = (1.36e5, 1.8e11);
        let d0 = (q / c_h).powf(2.0 / 3.0);
        let law = ContactLaw::Power { stiffness: c_h, exponent: 1.5, damping: 0.0, damping_exponent: 1.5, static_compression: d0, static_load: q, one_sided: true };
        assert!(law.eval(0.0, 0.0).force.abs() < 1e-9 * q);
        let lifted = law.eval(-2.0 * d0, 0.0);
        assert_eq!(lifted.force, -q);
        assert_eq!(lifted.d_force_d_compression, 0.0);
        let two_sided = ContactLaw::Power { stiffness: c_h, exponent: 1.5, damping: 0.0, damping_exponent: 1.5, static_compression: d0, static_load: q, one_sided: false };
        assert!(two_sided.eval(-2.0 * d0, 0.0).force < -q);
        // a fast separation with damping: the law would pull, one-sided it does not
        let damped = ContactLaw::Linear { stiffness: 2.5e9, damping: 2.5e5, static_load: q, one_sided: true };
        assert_eq!(damped.eval(-1e-5, -10.0).force, -q);
    }
}
