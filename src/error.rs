//! The one error distinction the command line needs: bad input (exit status 2)
//! against any other failure (1).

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

/// The exit status for an error: 2 for bad input, 128 + signal for an
/// interrupted run, 1 for anything else.
pub fn exit_status(e: &anyhow::Error) -> i32 {
    if e.is::<BadInput>() {
        2
    } else if let Some(i) = e.downcast_ref::<Interrupted>() {
        128 + i.signal
    } else {
        1
    }
}
