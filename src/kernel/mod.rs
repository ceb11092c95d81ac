//! The flight kernel: the CPU twin of `shaders/flight.wgsl`, in one folder,
//! so that a kernel change touches this folder and `shaders/` only.
//!
//! | file | shader section (in shaders/flight.wgsl's order) | holds |
//! |---|---|---|
//! | [`params`], [`controller`], [`wgsl`] | shaders/generated.wgsl | the structs and constants, declared once |
//! | [`fmath`] | `fmath` | `o()`, `qexp()`, `sincos()`, √: shader-style elementary functions |
//! | [`noise`] | `noise` | counter-based sensor noise |
//! | [`state`], [`reference`] | `state and reference` | [`state::Status`], [`state::FlightState`], the lanes, the start; references and their increments |
//! | [`plant`] | `plant and RK4` | wind and drag, the rigid body, RK4, motor lag |
//! | [`mixer`] | `mixer` | thrust and torques to clamped ω² |
//! | [`airframe`] | `airframe` | the airframe path: allocation, motor command, up/down lag, applied thrust and torques |
//! | [`anfis`], [`anfis_layout`] | `anfis` | the nine-rule ANFIS and its 40-float block |
//! | [`quat`], [`px4_layout`] | `quat`, generated.wgsl | PX4's quaternions (its matrix library's); the rows of PX4's constant block |
//! | [`cascades`] | `cascade: paper`, `cascade: crazyflie`, `cascade: px4` | the paper's cascade: its command (one channel's PID or scaled ANFIS(+I); the six channels in order) and its state update |
//! | [`replay`] | shaders/replay.wgsl | identification's open-loop replay of a flight log (one window under one airframe hypothesis) |
//! | [`flight`] | `step` | the envelope, ITAE, pruning, one step, `advance` |
//! | [`lane`] | — | the number type the kernel is written over (1 or 8 lanes) |
//!
//! Every struct here that the GPU reads is declared once with
//! `wgsl_struct!` ([`wgsl`]); the shader's declarations
//! (structs, codes, offsets, tables, constants) are generated from Rust into
//! shaders/generated.wgsl, and naga's offsets are checked against
//! `offset_of!` in `tests/gpu.rs`. The kernel reads the config (to build
//! [`params::FlightParams`]) and the ANFIS library (to pack a trained FIS);
//! nothing above it.
pub mod airframe;
pub mod anfis;
pub mod anfis_layout;
pub mod cascades;
pub mod controller;
pub mod flight;
pub mod fmath;
pub mod lane;
pub mod mixer;
pub mod noise;
pub mod params;
pub mod plant;
pub mod px4_layout;
pub mod quat;
pub mod reference;
pub mod replay;
pub mod state;
pub mod wgsl;
