//! The cascades the kernel flies, one file each, each with its section in
//! shaders/flight.wgsl (`cascade: NAME`): a `command` (what it commands from
//! what was sensed) and an `update` (its own state after the step) that the
//! step calls (docs/design.md §3, "Adding a cascade").

pub mod crazyflie;
pub mod paper;
