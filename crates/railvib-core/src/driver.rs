//! The driver: one whole run from a problem, an integrator and an initial state.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::integrator::Integrator;
use crate::problem::Problem;
use crate::recorder::{Output, Recorder};
use crate::state::{InitialState, State};
use crate::stepper::stepper_for;
use crate::CoreError;

/// Optional hooks for another thread: a step counter to read (updated every 256 steps) and
/// a flag that stops the run (polled every 1024 steps).
#[derive(Clone, Copy, Default)]
pub struct Hooks<'a> {
    pub progress: Option<&'a AtomicU64>,
    pub cancel: Option<&'a AtomicBool>,
}

/// Run `problem.n_steps` steps from the initial state and return the recorded output.
pub fn simulate(problem: &Problem, integrator: &Integrator, init: &InitialState, hooks: Hooks<'_>) -> Result<Output, CoreError> {
    let mut state = State::initial(problem, init)?;
    let mut stepper = stepper_for(problem, integrator)?;
    let mut recorder = Recorder::new(problem);
    recorder.observe(&state);
    for step in 1..=problem.n_steps {
        let report = stepper.step(&mut state)?;
        recorder.add_step_report(&report);
        recorder.observe(&state);
        if step % 256 == 0 {
            if let Some(p) = hooks.progress {
                p.store(step as u64, Ordering::Relaxed);
            }
        }
        if step % 1024 == 0 {
            if let Some(c) = hooks.cancel {
                if c.load(Ordering::Relaxed) {
                    return Err(CoreError::Interrupted { step, time: state.time });
                }
            }
        }
    }
    if let Some(p) = hooks.progress {
        p.store(problem.n_steps as u64, Ordering::Relaxed);
    }
    Ok(recorder.finish(state.time))
}
