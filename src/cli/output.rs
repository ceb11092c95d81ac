//! What the commands print.

/// Writes to stdout, ignoring a closed pipe (`quadtune … | head`): output is
/// informational, and the run must still finish writing its files.
pub fn out(s: &str) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    let _ = o.write_all(s.as_bytes()).and_then(|_| o.flush());
}
