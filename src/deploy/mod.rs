//! Taking a tuned controller to the drone (issue 16): the controller on
//! its own ([`Cascade`], the kernel's control law one step at a time in
//! absolute coordinates), its flat parameter block ([`layout`]), and the
//! exports — C99 source bit-identical to [`Cascade`] ([`c_source`]), a
//! JSON parameter file with a version and checksum ([`params_file`]) —
//! from a tune output or a config ([`source`]). [`closed_loop`] flies any
//! implementation of it on the f64 plant.

pub mod c_source;
pub mod cascade;
pub mod closed_loop;
pub mod layout;
pub mod params_file;
pub mod source;

pub use cascade::{Cascade, Command, Params};
pub use source::{from_config, from_tune_output, Deployable, Selected};
