//! The cascades the kernel flies, one file each, each with its section in
//! shaders/flight.wgsl (`cascade: NAME`): the `command` the step calls (what
//! the cascade commands from what was sensed) (docs/design.md §3, "Adding a
//! cascade").

pub mod paper;
