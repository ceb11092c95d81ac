//! Taking a tuned controller to the drone: the controller on
//! its own ([`Onboard`], the kernel's control law one step at a time in
//! absolute coordinates), its flat parameter block ([`layout`]), and the
//! exports — C99 source bit-identical to [`Onboard`] ([`c_source`]), a
//! JSON parameter file with a version and checksum ([`params_file`]) —
//! from a tune output or a config ([`source`]) — and the firmware
//! cascades' parameter files ([`cflib`], [`qgc`]). [`closed_loop`] flies any
//! implementation of it on the f64 plant.

pub mod c_source;
pub mod cflib;
pub mod closed_loop;
pub mod layout;
pub mod onboard;
pub mod params_file;
pub mod qgc;
pub mod source;

pub use onboard::{Command, Onboard, Params};
pub use source::{from_config, from_tune_output, Selected};
