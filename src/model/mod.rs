//! The independent f64 ground truth the f32 kernel is checked against:
//! the plant of eq. (15) in nalgebra ([`plant_f64`]) and the PID cascade
//! flown on it ([`cascade_f64`]). Derived from the paper, not from the
//! kernel's lines; it imports only the config. The airframe path
//! ([`airframe_f64`]) flies any vehicle the same way.
pub mod airframe_f64;
pub mod cascade_f64;
pub mod plant_f64;
