//! Flights flown one at a time on the CPU kernel with every step recorded
//! (`simulate`, training data, figures), and their step metrics (Table 6).
pub mod metrics;
pub mod record;
