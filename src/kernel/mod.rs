//! The flight kernel: the CPU twin of `shaders/flight.wgsl`, in one folder,
//! so that a kernel change touches this folder and `shaders/` only.
//!
//! | file | shader section | holds |
//! |---|---|---|
//! | [`params`] | `struct FlightParams` | per-scenario constants, [`params::Mode`], gains |
//! | [`anfis_layout`] | `ANFIS_*` constants, `anfis()` | the 40-float ANFIS block and its packing |
//! | [`flight`] | `struct FlightState`, `step()` … `main()` | the closed loop, RK4, envelope, ITAE |
//! | [`fmath`] | `o()`, `qexp()`, `sincos()` | shader-style elementary functions |
//! | [`noise`] | `noise_hash()`, `irwin_hall()` | counter-based sensor noise |
//! | [`lane`] | — | the number type the kernel is written over (1 or 8 lanes) |
//!
//! Every struct here that the GPU reads is declared once with
//! `wgsl_struct!` ([`wgsl`]); the shader's declarations
//! (structs, codes, offsets, tables, constants) are generated from Rust into
//! shaders/generated.wgsl, and naga's offsets are checked against
//! `offset_of!` in `tests/gpu.rs`. The kernel reads the config (to build
//! [`params::FlightParams`]) and the ANFIS library (to pack a trained FIS);
//! nothing above it.
pub mod anfis_layout;
pub mod controller;
pub mod flight;
pub mod fmath;
pub mod lane;
pub mod noise;
pub mod params;
pub mod wgsl;
