//! railvib-core: the time-stepping core of railvib, free of any Python.
//!
//! The public entry point is [`stepper::simulate`]: constant track and vehicle matrices in,
//! recorded histories out.

// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod banded;
pub mod contact;
pub mod dense;
pub mod kernels;
pub mod newmark;
pub mod shape;
pub mod stepper;

pub use contact::ContactLaw;
pub use stepper::{simulate, Histories, InitialState, LossEvent, Settings, Track, Vehicles, Wheel};

/// Everything that can go wrong in the core.
#[derive(Debug, Clone, PartialEq)]
pub enum CoreError {
    /// An input array or value is malformed.
    Input { name: String, message: String },
    /// A matrix that must be positive definite is not.
    NotPositiveDefinite { matrix: String, row: usize },
    /// A small dense matrix is singular.
    Singular { matrix: String, row: usize },
    /// The response blew up.
    Diverged { step: usize, time: f64, reason: String },
    /// The Newton iteration on the contact forces did not converge (`wheel` is 0-based).
    NewtonFailed { step: usize, time: f64, wheel: usize, residual: f64 },
}

impl CoreError {
    pub fn input(name: &str, message: String) -> Self {
        CoreError::Input { name: name.to_string(), message }
    }
}

impl std::fmt::Display for CoreError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CoreError::Input { name, message } => write!(f, "{name}: {message}"),
            CoreError::NotPositiveDefinite { matrix, row } => {
                write!(f, "the {matrix} is not positive definite (pivot {row})")
            }
            CoreError::Singular { matrix, row } => write!(f, "the {matrix} is singular (pivot {row})"),
            CoreError::Diverged { step, time, reason } => {
                write!(f, "the simulation diverged at step {step} (t = {time:.6} s): {reason}")
            }
            CoreError::NewtonFailed { step, time, wheel, residual } => write!(
                f,
                "the contact Newton iteration did not converge at step {step} (t = {time:.6} s), wheelset {}, residual {residual:e} N", wheel + 1
            ),
        }
    }
}

impl std::error::Error for CoreError {}
