//! Exact pruning: what part of a particle's flights already proves about
//! its aggregate cost, and the threshold each flight is handed so it stops
//! as soon as its own running cost proves enough.
//!
//! A flight's running weighted ITAE never decreases (non-negative terms,
//! monotone f32 rounding), and every way a flight can still end costs at
//! least min(running cost, PENALTY): it finishes at or above its running
//! cost, or diverges later (PENALTY·(2 − k/N) ≥ PENALTY), or finishes with a
//! sum at or above PENALTY, which is recorded as a divergence costing
//! exactly PENALTY. So each flight has a lower bound — 0 before it flies,
//! min(running, PENALTY) while it flies, its cost once done — and each
//! aggregate of [`aggregate`] is non-decreasing in every flight's cost, so
//! the aggregate of the bounds bounds the particle's final cost from below
//! (a particle that diverges anywhere is a failure costing at least
//! PENALTY, hence the min). A diverged flight already seen fixes the
//! failure ranking's floor: 2·PENALTY·(F − 1) plus the mean of the F
//! diverged costs seen, which more failures could only raise.
//!
//! Exactness is the host's: the bound is computed in f64 by the same
//! [`aggregate`] as the final cost, and a particle is pruned only when that
//! bound reaches its threshold. The f32 threshold a flight is handed is
//! rounded up (with a 10⁻⁶ relative margin) so that a flight the kernel
//! stops almost always proves the bound; one that does not is flown again
//! to the end ([`super::problem::TuneProblem::evaluate_bounded`]), so
//! rounding can cost time, never bits. `cvar`'s top-k sum is summed in
//! sorted order, whose rounding is not provably monotone, so its bound
//! keeps a 10⁻⁹ relative margin below.

use super::aggregate::aggregate;
use crate::backend::FlightResult;
use crate::config::Aggregate;
use crate::kernel::flight::Status;
use crate::kernel::params::PENALTY;

/// What is known of one of a particle's flights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Known {
    /// Not flown yet: its cost is at least 0.
    Unflown,
    /// Stopped early with this running cost: its final cost is at least
    /// min(this, PENALTY).
    AtLeast(f32),
    /// Flown to the end (finished or diverged).
    Done(FlightResult),
}

impl Known {
    /// The state of a flight from what the backend returned.
    pub fn of(r: &FlightResult) -> Known {
        if r.status == Status::Pruned {
            Known::AtLeast(r.cost)
        } else {
            Known::Done(*r)
        }
    }

    /// The least cost the finished flight can have, as a survivor's.
    fn floor(&self) -> f32 {
        match *self {
            Known::Unflown => 0.0,
            // NaN or +∞ running costs end as divergences.
            Known::AtLeast(c) if !c.is_finite() => PENALTY,
            Known::AtLeast(c) => c.min(PENALTY),
            Known::Done(r) => r.cost,
        }
    }
}

fn penalty() -> f64 {
    PENALTY as f64
}

/// A lower bound of `aggregate(agg, …)` of the particle's flights once all
/// are flown (equal to it once they are).
pub fn lower_bound(agg: Aggregate, flights: &[Known]) -> f64 {
    let seen_diverged = flights
        .iter()
        .any(|k| matches!(k, Known::Done(r) if r.status == Status::Diverged));
    if seen_diverged {
        // The failures seen, exactly as `aggregate` ranks them; with no
        // further failure that is the final cost, with any it is higher.
        let done: Vec<FlightResult> = flights
            .iter()
            .filter_map(|k| match k {
                Known::Done(r) if r.status == Status::Diverged => Some(*r),
                _ => None,
            })
            .collect();
        return aggregate(agg, &done);
    }
    if flights.iter().all(|k| matches!(k, Known::Done(_))) {
        let done: Vec<FlightResult> = flights
            .iter()
            .map(|k| match k {
                Known::Done(r) => *r,
                _ => unreachable!("all done"),
            })
            .collect();
        return aggregate(agg, &done);
    }
    let floors: Vec<FlightResult> = flights
        .iter()
        .map(|k| FlightResult {
            cost: k.floor(),
            status: Status::Finished as u32,
            step: 0,
            diverged_at: 0,
        })
        .collect();
    let b = aggregate(agg, &floors);
    let b = match agg {
        Aggregate::Cvar(_) => b * (1.0 - 1e-9),
        _ => b,
    };
    b.min(penalty())
}

/// The f32 threshold for one more flight of a particle whose threshold is
/// `thr`, its `s` flights known as `known` (this round's others unflown):
/// a running cost at or above it proves the particle's bound reaches `thr`
/// with every other unknown flight at 0. +∞ where no single flight can.
pub fn flight_threshold(agg: Aggregate, known: &[Known], thr: f64) -> f32 {
    if !(thr.is_finite() && thr < penalty()) {
        return f32::INFINITY;
    }
    if known
        .iter()
        .any(|k| matches!(k, Known::Done(r) if r.status == Status::Diverged))
    {
        // A failure already: its floor is above any survivor threshold.
        return 0.0;
    }
    let s = known.len();
    let floors: Vec<f64> = known
        .iter()
        .filter(|k| !matches!(k, Known::Unflown))
        .map(|k| k.floor() as f64)
        .collect();
    let t = match agg {
        Aggregate::Mean => s as f64 * thr - floors.iter().sum::<f64>(),
        Aggregate::Max => thr,
        Aggregate::Quantile(q) => {
            let rank = ((q * s as f64).ceil() as usize).clamp(1, s);
            let need = s - rank + 1;
            let above = floors.iter().filter(|&&f| f >= thr).count();
            if above + 1 >= need {
                thr
            } else {
                f64::INFINITY
            }
        }
        Aggregate::Cvar(alpha) => {
            let k = ((alpha * s as f64).ceil() as usize).clamp(1, s);
            let mut v = floors.clone();
            v.sort_by(|a, b| b.total_cmp(a));
            k as f64 * thr - v.iter().take(k - 1).sum::<f64>()
        }
    };
    round_up(t.max(0.0) * (1.0 + 1e-6))
}

/// The least f32 at or above `t` (+∞ above the penalty: such a flight
/// would be bounded by the penalty, not by its running cost).
fn round_up(t: f64) -> f32 {
    if !(t <= penalty()) {
        return f32::INFINITY;
    }
    let v = t as f32;
    if (v as f64) < t {
        f32::from_bits(v.to_bits() + 1)
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn done(cost: f32) -> Known {
        Known::Done(FlightResult {
            cost,
            status: Status::Finished as u32,
            step: 1000,
            diverged_at: 0,
        })
    }

    fn diverged(k: u32) -> Known {
        Known::Done(FlightResult {
            cost: PENALTY * (2.0 - k as f32 / 1000.0),
            status: Status::Diverged as u32,
            step: k,
            diverged_at: k,
        })
    }

    const AGGS: [Aggregate; 6] = [
        Aggregate::Mean,
        Aggregate::Max,
        Aggregate::Cvar(0.25),
        Aggregate::Cvar(1.0),
        Aggregate::Quantile(0.5),
        Aggregate::Quantile(0.9),
    ];

    /// Every way of completing what is known costs at least the bound, and
    /// the bound of complete knowledge is the cost.
    #[test]
    fn the_bound_never_exceeds_any_completion() {
        let mut rng = 12345u64;
        let mut next = || {
            rng = crate::rng::mix64(rng);
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        for agg in AGGS {
            for _ in 0..2000 {
                let s = 1 + (next() * 8.0) as usize;
                let full: Vec<Known> = (0..s)
                    .map(|_| {
                        if next() < 0.1 {
                            diverged((next() * 1000.0) as u32)
                        } else {
                            done((next() * 10.0) as f32)
                        }
                    })
                    .collect();
                let cost = lower_bound(agg, &full);
                let results: Vec<FlightResult> = full
                    .iter()
                    .map(|k| match k {
                        Known::Done(r) => *r,
                        _ => unreachable!(),
                    })
                    .collect();
                assert_eq!(cost.to_bits(), aggregate(agg, &results).to_bits());
                let partial: Vec<Known> = full
                    .iter()
                    .map(|k| match (next(), k) {
                        (u, _) if u < 0.3 => Known::Unflown,
                        (u, Known::Done(r)) if u < 0.6 && r.status == Status::Finished => {
                            Known::AtLeast(r.cost * next() as f32)
                        }
                        (u, Known::Done(r)) if u < 0.6 => Known::AtLeast(PENALTY * 2.0),
                        _ => *k,
                    })
                    .collect();
                let b = lower_bound(agg, &partial);
                assert!(b <= cost, "{agg}: bound {b} above cost {cost}");
            }
        }
    }

    /// A flight stopped at its threshold proves the particle's bound.
    #[test]
    fn a_flight_at_its_threshold_reaches_the_particle_threshold() {
        for agg in AGGS {
            let known = [done(2.0), done(5.0), Known::Unflown, Known::Unflown];
            for thr in [1.0, 2.5, 3.0, 4.0, 6.0] {
                let t = flight_threshold(agg, &known, thr);
                if t.is_finite() {
                    let mut k = known;
                    k[2] = Known::AtLeast(t);
                    assert!(lower_bound(agg, &k) >= thr, "{agg} thr {thr}: t {t}");
                }
            }
        }
        // The mean: (2 + 5 + t + 0) / 4 ≥ 3 needs t ≥ 5.
        let known = [done(2.0), done(5.0), Known::Unflown, Known::Unflown];
        let t = flight_threshold(Aggregate::Mean, &known, 3.0);
        assert!(t >= 5.0 && t < 5.0001, "{t}");
        // No finite flight can lift a particle to a failure's cost.
        assert_eq!(
            flight_threshold(Aggregate::Mean, &known, PENALTY as f64 * 2.0),
            f32::INFINITY
        );
    }

    #[test]
    fn a_running_cost_past_the_penalty_bounds_at_the_penalty() {
        let b = lower_bound(Aggregate::Max, &[Known::AtLeast(f32::INFINITY)]);
        assert_eq!(b, PENALTY as f64);
        let b = lower_bound(Aggregate::Max, &[Known::AtLeast(3.0e30)]);
        assert_eq!(b, PENALTY as f64);
    }
}
