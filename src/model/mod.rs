//! The independent f64 ground truth the f32 kernel is checked against:
//! the plant of eq. (15) in nalgebra ([`plant_f64`]) and the PID cascade
//! flown on it ([`cascade_f64`]). Derived from the paper, not from the
//! kernel's lines; it imports only the config. The airframe path
//! ([`airframe_f64`]) flies any vehicle the same way; [`crazyflie_f64`]
//! flies the Crazyflie firmware's cascade on it, [`px4_f64`] PX4's.
pub mod airframe_f64;
pub mod cascade_f64;
pub mod crazyflie_f64;
pub mod plant_f64;
pub mod px4_f64;

/// The configured scenario in f64 under its cascade's untuned PIDs (the
/// paper's Table 4, the Crazyflie's `[crazyflie]`, PX4's `[px4]`), on the path the
/// kernel takes for it: the paper's plant, or the airframe path.
pub fn fly_pid(cfg: &crate::config::Config) -> cascade_f64::Flight64 {
    if cfg.controller.cascade == crate::config::Cascade::Crazyflie {
        crazyflie_f64::fly_crazyflie64(cfg)
    } else if cfg.controller.cascade == crate::config::Cascade::Px4 {
        px4_f64::fly_px4_64(cfg)
    } else if cfg.paper_plant().is_some() {
        cascade_f64::fly_pid64(cfg)
    } else {
        airframe_f64::fly_pid64_airframe(cfg)
    }
}
