//! The vocabulary every layer shares: the six controlled channels, the four
//! controller families (paper §3.6) and the four reference axes, each list
//! spelled once, in the order the kernel, the config and the reports use.

/// Controlled channels in kernel order: x, y (outer loops → θ_d, φ_d), z
/// (→ thrust), φ, θ, ψ (→ torques).
pub const CHANNELS: [&str; 6] = ["x", "y", "z", "phi", "theta", "psi"];

/// Controller families (paper §3.6): one ANFIS each. y is mirrored into xy,
/// φ and θ are pooled into att.
pub const FAMILIES: [&str; 4] = ["xy", "z", "att", "yaw"];

/// Scaling gains (Ge, Gd, Gu) per family: the dimension of the paper's
/// search space.
pub const SCALING_GAINS: usize = 3 * FAMILIES.len();

/// Family of each channel (index into [`FAMILIES`]); the shader's `family()`
/// is generated from it (shaders/generated.wgsl).
pub const CHANNEL_FAMILY: [usize; 6] = [0, 0, 1, 2, 2, 3];

/// Sign s_c that mirrors y into the xy family: φ_d = −Gu·A(·) for a positive
/// y error (paper eq. 14's sign convention); the shader's `channel_sign()` is
/// generated from it.
pub const CHANNEL_SIGN: [f32; 6] = [1.0, -1.0, 1.0, 1.0, 1.0, 1.0];

/// Channels the controller measures (and sensor noise perturbs): the six
/// controlled ones and ż, the z loop's D signal.
pub const SENSED: [&str; 7] = ["x", "y", "z", "phi", "theta", "psi", "vz"];

/// Axes with a reference trajectory: x, y, z, ψ (φ and θ follow the outer
/// loops' commands).
pub const REFERENCE_AXES: [&str; 4] = ["x", "y", "z", "psi"];
