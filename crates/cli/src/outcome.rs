//! How a subcommand ended, for the process's exit code.

/// How a subcommand ended, when it did not fail outright.
pub enum Outcome {
    /// Success.
    Ok,
    /// The input was rejected; the message was already printed.
    BadInput,
}
