//! The error distinctions the command line needs: bad input (exit status
//! 2), a run out of its time budget (3), an interrupted run (128 + signal),
//! any other failure (1).

/// Marks an error as the user's input being wrong (exit status 2).
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// Wraps an error as bad input, keeping its whole message on one line.
pub fn bad_input(e: anyhow::Error) -> anyhow::Error {
    anyhow::Error::new(BadInput(format!("{e:#}")))
}

/// Shorthand: a bad-input error from a message.
pub fn bad(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(BadInput(msg.into()))
}

/// A run stopped at the first iteration boundary past its time budget
/// (`--max-time`), its checkpoint complete: exit status 3.
#[derive(Debug)]
pub struct OutOfTime(pub String);

impl std::fmt::Display for OutOfTime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for OutOfTime {}

/// The exit status of a run stopped by its time budget.
pub const EXIT_OUT_OF_TIME: i32 = 3;

/// A run stopped by SIGINT or SIGTERM after its last checkpoint was
/// written: exit status 128 + the signal (130, 143).
#[derive(Debug)]
pub struct Interrupted {
    /// The signal number (2 = SIGINT, 15 = SIGTERM).
    pub signal: i32,
    /// What the user can do (resume), one line.
    pub message: String,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Interrupted {}

/// The exit status for an error: 2 for bad input, 3 for a run out of
/// time, 128 + signal for an interrupted run, 1 for anything else.
pub fn exit_status(e: &anyhow::Error) -> i32 {
    if e.is::<BadInput>() {
        2
    } else if e.is::<OutOfTime>() {
        EXIT_OUT_OF_TIME
    } else if let Some(i) = e.downcast_ref::<Interrupted>() {
        128 + i.signal
    } else {
        1
    }
}
