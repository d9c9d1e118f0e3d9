//! Wheel–rail contact laws, per wheelset (the two wheel contacts in parallel).
//!
//! A law gives the dynamic part `f = R - Q` of the force `R` that the wheelset presses on the
//! rail, as a function of the compression increment `g = V - W` (wheel minus rail displacement,
//! positive downward, so positive `g` compresses the contact) and its rate `gdot`, together with
//! the partial derivatives the Newton iteration needs.

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactLaw {
    /// `f = k g + d gdot`: the linearized Hertz spring, elastic (`d = 0`) or visco-elastic.
    Linear { stiffness: f64, damping: f64 },
}

/// Force and its derivatives at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactEval {
    pub force: f64,
    pub d_force_d_compression: f64,
    pub d_force_d_rate: f64,
}

impl ContactLaw {
    #[inline]
    pub fn eval(&self, g: f64, gdot: f64) -> ContactEval {
        match *self {
            ContactLaw::Linear { stiffness, damping } => ContactEval {
                force: stiffness * g + damping * gdot,
                d_force_d_compression: stiffness,
                d_force_d_rate: damping,
            },
        }
    }

    /// True when the force is affine in `(g, gdot)`: one Newton step is then exact.
    pub fn is_linear(&self) -> bool {
        matches!(self, ContactLaw::Linear { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_law_derivatives_match_finite_differences() {
        let law = ContactLaw::Linear { stiffness: 2.5e9, damping: 2.5e5 };
        let e = law.eval(1e-5, 0.01);
        let h = 1e-9;
        let fd = (law.eval(1e-5 + h, 0.01).force - law.eval(1e-5 - h, 0.01).force) / (2.0 * h);
        assert!((fd - e.d_force_d_compression).abs() / e.d_force_d_compression < 1e-6);
        let fd = (law.eval(1e-5, 0.01 + 1e-6).force - law.eval(1e-5, 0.01 - 1e-6).force) / 2e-6;
        assert!((fd - e.d_force_d_rate).abs() / e.d_force_d_rate < 1e-6);
        assert!(law.is_linear());
    }
}
