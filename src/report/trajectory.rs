//! Trajectory CSV: one row every `every` steps.

use crate::fsutil::write_atomic;
use crate::kernel::flight::Sample;
use anyhow::Result;
use std::fmt::Write;
use std::path::Path;

/// Column names with their units in brackets: time, the absolute state,
/// the raw and prefiltered references, the attitude commands, the applied
/// thrust and torques, the rotor speeds and the wind.
pub const HEADER: &str = "t[s],x[m],y[m],z[m],phi[rad],theta[rad],psi[rad],vx[m/s],vy[m/s],vz[m/s],p[rad/s],q[rad/s],r[rad/s],x_ref[m],y_ref[m],z_ref[m],psi_ref[rad],x_filt[m],y_filt[m],z_filt[m],psi_filt[rad],phi_d[rad],theta_d[rad],T[N],tau_phi[N*m],tau_theta[N*m],tau_psi[N*m],omega1[rad/s],omega2[rad/s],omega3[rad/s],omega4[rad/s],wind_x[m/s],wind_y[m/s],wind_z[m/s]";

/// Writes the samples (every `every`-th) as CSV, atomically.
pub fn write_csv(path: &Path, samples: &[Sample], every: usize) -> Result<()> {
    let mut out = String::with_capacity(samples.len() / every.max(1) * 300);
    out.push_str(HEADER);
    out.push('\n');
    for s in samples.iter().step_by(every.max(1)) {
        write!(out, "{}", s.t).unwrap();
        for v in s
            .state
            .iter()
            .chain(&s.raw)
            .chain(&s.pref)
            .chain(&[s.phi_d, s.theta_d])
            .chain(&s.applied)
            .chain(&s.rotor)
            .chain(&s.wind)
        {
            write!(out, ",{v}").unwrap();
        }
        out.push('\n');
    }
    write_atomic(path, out.as_bytes())
}
