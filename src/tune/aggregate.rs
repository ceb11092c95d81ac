//! How a particle's flights in the N scenarios become its one cost
//! (`cost.aggregate`, with failures ranked apart), shared by the swarm's
//! problem and the pruning bounds.

use crate::backend::FlightResult;
use crate::config::Aggregate;
use crate::kernel::flight::Status;
use crate::kernel::params::PENALTY;

/// One particle's cost from its flights in the N scenarios (docs/design.md §11).
///
/// A particle that diverged in any scenario is a failure. Its cost is
/// 2·PENALTY·(F − 1) plus the mean cost of its F diverged flights (each in
/// [PENALTY, 2·PENALTY), higher the earlier it diverged): more failed
/// scenarios always rank worse, then less time flown, and every failure
/// costs at least PENALTY, so `history.diverged` counts it. With one
/// scenario that is the flight's own cost, as before ensembles.
/// A particle that survived every scenario gets `agg` of its costs.
pub fn aggregate(agg: Aggregate, per_particle: &[FlightResult]) -> f64 {
    let failed: Vec<f64> = per_particle
        .iter()
        .filter(|r| r.status == Status::Diverged)
        .map(|r| r.cost as f64)
        .collect();
    if !failed.is_empty() {
        let f = failed.len() as f64;
        return 2.0 * PENALTY as f64 * (f - 1.0) + failed.iter().sum::<f64>() / f;
    }
    let n = per_particle.len();
    let costs = per_particle.iter().map(|r| r.cost as f64);
    match agg {
        Aggregate::Mean => costs.sum::<f64>() / n as f64,
        Aggregate::Max => costs.fold(f64::NEG_INFINITY, f64::max),
        Aggregate::Cvar(alpha) => {
            let mut v: Vec<f64> = costs.collect();
            v.sort_by(|a, b| b.total_cmp(a));
            let k = ((alpha * n as f64).ceil() as usize).clamp(1, n);
            v[..k].iter().sum::<f64>() / k as f64
        }
        Aggregate::Quantile(q) => {
            let mut v: Vec<f64> = costs.collect();
            v.sort_by(|a, b| a.total_cmp(b));
            let rank = ((q * n as f64).ceil() as usize).clamp(1, n);
            v[rank - 1]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flight(cost: f32, diverged_at: Option<u32>) -> FlightResult {
        FlightResult {
            cost,
            status: if diverged_at.is_some() {
                Status::Diverged as u32
            } else {
                Status::Finished as u32
            },
            step: 1000,
            diverged_at: diverged_at.unwrap_or(0),
        }
    }

    /// The penalty of a flight that diverged at step k of 1000 (the kernel's).
    fn penalty(k: u32) -> f32 {
        PENALTY * (2.0 - k as f32 / 1000.0)
    }

    #[test]
    fn survivors_are_aggregated_as_configured() {
        let f: Vec<FlightResult> = [3.0, 1.0, 4.0, 2.0]
            .iter()
            .map(|&c| flight(c, None))
            .collect();
        let a = |agg| aggregate(agg, &f);
        assert_eq!(a(Aggregate::Mean), 2.5);
        assert_eq!(a(Aggregate::Max), 4.0);
        assert_eq!(a(Aggregate::Cvar(1.0)), 2.5);
        assert_eq!(a(Aggregate::Cvar(0.5)), 3.5);
        assert_eq!(a(Aggregate::Cvar(0.01)), 4.0);
        assert_eq!(a(Aggregate::Quantile(0.0)), 1.0);
        assert_eq!(a(Aggregate::Quantile(0.5)), 2.0);
        assert_eq!(a(Aggregate::Quantile(0.9)), 4.0);
        assert_eq!(a(Aggregate::Quantile(1.0)), 4.0);
    }

    #[test]
    fn a_particle_diverging_in_any_scenario_is_a_failure_ranked_by_how_badly() {
        let ok = flight(0.5, None);
        let late = flight(penalty(900), Some(900));
        let early = flight(penalty(100), Some(100));
        for agg in [
            Aggregate::Mean,
            Aggregate::Max,
            Aggregate::Cvar(0.2),
            Aggregate::Quantile(0.5),
        ] {
            let one_late = aggregate(agg, &[ok, late, ok]);
            let one_early = aggregate(agg, &[ok, early, ok]);
            let two = aggregate(agg, &[late, late, ok]);
            // One failure in three is a failure (the mean of the three used to
            // hide it below the penalty).
            assert!(one_late >= PENALTY as f64, "{agg}: {one_late:e}");
            assert!(one_late < one_early && one_early < two, "{agg}");
            assert!(aggregate(agg, &[ok, ok, ok]) < PENALTY as f64);
        }
        // One scenario: the flight's own cost, bit for bit.
        assert_eq!(aggregate(Aggregate::Mean, &[early]), penalty(100) as f64);
    }
}
