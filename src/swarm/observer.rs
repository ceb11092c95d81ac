//! Observers see the state after every iteration (progress, logs,
//! checkpoints). An observer's error stops the run.

use super::state::SolverState;
use anyhow::Result;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub trait Observer<S: ?Sized> {
    /// Called once before the run, with its name for people (e.g.
    /// "scaling · PSO · robust on 64 scenarios"): a run that is one of
    /// several says which it is.
    fn start(&mut self, _run: &str) -> Result<()> {
        Ok(())
    }
    fn observe(&mut self, state: &S) -> Result<()>;
    /// Called once when the run ends.
    fn finish(&mut self, _state: &S) -> Result<()> {
        Ok(())
    }
}

/// A progress bar on stderr (hidden when stderr is not a terminal); with
/// [`ProgressObserver::with_budget`] it also shows the time left at most:
/// the plan's particle-steps not yet flown at the rate flown so far.
pub struct ProgressObserver {
    bar: indicatif::ProgressBar,
    budget: Option<Flown>,
}

/// A run's most particle-steps and the counter of those flown so far.
#[derive(Debug, Clone)]
pub struct Flown {
    pub budget: u64,
    pub counter: Arc<AtomicU64>,
    /// When the first swarm started (the rate's origin).
    started: Option<(Instant, u64)>,
}

impl Flown {
    pub fn new(budget: u64, counter: Arc<AtomicU64>) -> Flown {
        Flown {
            budget,
            counter,
            started: None,
        }
    }

    fn start(&mut self) {
        if self.started.is_none() {
            self.started = Some(self.mark());
        }
    }

    /// Now: (time, particle-steps flown so far), a rate's origin.
    fn mark(&self) -> (Instant, u64) {
        (Instant::now(), self.counter.load(Ordering::Relaxed))
    }

    /// Since `from` (a [`Flown::mark`]): (particle-steps flown in all,
    /// particle-steps per second, the time left at most).
    fn since(&self, (t0, at0): (Instant, u64)) -> Option<(u64, f64, Duration)> {
        let flown = self.counter.load(Ordering::Relaxed);
        let rate = flown.saturating_sub(at0) as f64 / t0.elapsed().as_secs_f64();
        eta(self.budget, flown, rate).map(|e| (flown, rate, e))
    }

    /// (particle-steps per second since the first swarm started, the time
    /// left at most).
    pub fn rate_and_eta(&self) -> Option<(f64, Duration)> {
        self.since(self.started?).map(|(_, rate, e)| (rate, e))
    }
}

/// The time left at most: the `budget`'s steps not yet `flown`, at `rate`
/// particle-steps per second (None before there is a rate).
pub fn eta(budget: u64, flown: u64, rate: f64) -> Option<Duration> {
    (rate > 0.0 && rate.is_finite())
        .then(|| Duration::from_secs_f64(budget.saturating_sub(flown) as f64 / rate))
}

/// "1h 2m 3s", "1h 2m", "2m 30s", "2m", "45s", "1.5s": a duration as
/// people say it (`--max-time`'s budget, the ETA).
pub fn show_duration(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 60.0 {
        return format!("{}s", (s * 10.0).round() / 10.0);
    }
    let whole = s.round() as u64;
    match (whole / 3600, whole / 60 % 60, whole % 60) {
        (0, m, 0) => format!("{m}m"),
        (0, m, s) => format!("{m}m {s}s"),
        (h, m, 0) => format!("{h}h {m}m"),
        (h, m, s) => format!("{h}h {m}m {s}s"),
    }
}

/// An estimate to the whole second.
fn show_eta(d: Duration) -> String {
    show_duration(Duration::from_secs(d.as_secs()))
}

impl ProgressObserver {
    pub fn new(iterations: usize, already: usize) -> Self {
        let bar = indicatif::ProgressBar::new(iterations as u64);
        bar.set_position(already as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "PSO {bar:30} {pos}/{len} iterations  best {msg}  [{elapsed}]",
            )
            .expect("static template"),
        );
        ProgressObserver { bar, budget: None }
    }

    /// Show the time left at most, from the particle-steps actually flown.
    pub fn with_budget(mut self, flown: Flown) -> Self {
        self.budget = Some(flown);
        self
    }
}

impl<S: SolverState + ?Sized> Observer<S> for ProgressObserver {
    fn start(&mut self, _run: &str) -> Result<()> {
        if let Some(b) = self.budget.as_mut() {
            b.start();
        }
        Ok(())
    }
    fn observe(&mut self, s: &S) -> Result<()> {
        self.bar.set_position(s.iteration() as u64);
        let eta = match self.budget.as_ref().and_then(Flown::rate_and_eta) {
            Some((_, e)) => format!("  ETA ≤ {}", show_eta(e)),
            None => String::new(),
        };
        self.bar.set_message(format!("{:.6}{eta}", s.best_cost()));
        Ok(())
    }
    fn finish(&mut self, _: &S) -> Result<()> {
        self.bar.finish_and_clear();
        Ok(())
    }
}

/// After the first iteration of every swarm: the rate that swarm flies
/// at and the time the rest of the plan takes at most at that rate (one
/// line to a writer: stdout for the CLI). Robust swarms fly a step more
/// slowly than nominal ones, so each says its own.
pub struct RateObserver<W: std::io::Write> {
    pub out: W,
    flown: Flown,
    /// The swarm's start (time, particle-steps flown then); None once said.
    swarm: Option<(Instant, u64)>,
    run: String,
}

impl<W: std::io::Write> RateObserver<W> {
    pub fn new(out: W, flown: Flown) -> Self {
        RateObserver {
            out,
            flown,
            swarm: None,
            run: String::new(),
        }
    }
}

impl<W: std::io::Write, S: SolverState + ?Sized> Observer<S> for RateObserver<W> {
    fn start(&mut self, run: &str) -> Result<()> {
        self.swarm = Some(self.flown.mark());
        self.run = format!("[{run}] ");
        Ok(())
    }
    fn observe(&mut self, _: &S) -> Result<()> {
        let Some(from) = self.swarm else {
            return Ok(());
        };
        if let Some((flown, rate, left)) = self.flown.since(from) {
            self.swarm = None;
            let _ = writeln!(
                self.out,
                "{}rate: {:.2} M particle-steps/s over the first iteration; the rest of the plan ({:.2e} particle-steps at most) takes at most {} at that rate",
                self.run,
                rate / 1e6,
                self.flown.budget.saturating_sub(flown) as f64,
                show_eta(left)
            );
        }
        Ok(())
    }
}

/// One line per iteration to a writer (stdout for the CLI). A closed pipe
/// is not an error: the run must still finish writing its files.
pub struct LogObserver<W: std::io::Write> {
    pub out: W,
    /// The current run's name (from [`Observer::start`]), printed before
    /// every line.
    pub run: String,
}

impl<W: std::io::Write> LogObserver<W> {
    pub fn new(out: W) -> Self {
        LogObserver {
            out,
            run: String::new(),
        }
    }
}

impl<W: std::io::Write, S: SolverState + ?Sized> Observer<S> for LogObserver<W> {
    fn start(&mut self, run: &str) -> Result<()> {
        self.run = format!("[{run}] ");
        Ok(())
    }
    fn observe(&mut self, s: &S) -> Result<()> {
        if let Some(h) = s.history().last() {
            // With pruning the mean and diverged count are over the
            // particles flown to the end, and the line says so.
            let pruned = match h.pruned {
                Some(n) => format!("  pruned {n} (mean, diverged: of the rest)"),
                None => String::new(),
            };
            let _ = writeln!(
                self.out,
                "{}iteration {:>3}: best {:.6}  mean {:.6}  diverged {}{pruned}",
                self.run, h.iteration, h.best_cost, h.mean_cost, h.diverged
            );
        }
        Ok(())
    }
}

/// Observers written for any solver (`dyn SolverState`: progress, logs)
/// watching a concrete one, in order.
pub struct AnySolver<'a, 'b>(pub &'a mut [&'b mut dyn Observer<dyn SolverState>]);

impl<St: SolverState + 'static> Observer<St> for AnySolver<'_, '_> {
    fn start(&mut self, run: &str) -> Result<()> {
        for o in self.0.iter_mut() {
            o.start(run)?;
        }
        Ok(())
    }
    fn observe(&mut self, s: &St) -> Result<()> {
        for o in self.0.iter_mut() {
            o.observe(s)?;
        }
        Ok(())
    }
    fn finish(&mut self, s: &St) -> Result<()> {
        for o in self.0.iter_mut() {
            o.finish(s)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_eta_is_the_steps_left_at_the_rate() {
        assert_eq!(eta(100, 40, 20.0), Some(Duration::from_secs(3)));
        assert_eq!(eta(100, 140, 20.0), Some(Duration::ZERO));
        assert_eq!(eta(100, 0, 0.0), None);
        assert_eq!(show_eta(Duration::from_secs(45)), "45s");
        assert_eq!(show_eta(Duration::from_secs(150)), "2m 30s");
        assert_eq!(show_eta(Duration::from_secs(3720)), "1h 2m");
    }
}
