//! Observers see the state after every iteration (progress, logs,
//! checkpoints). An observer's error stops the run.

use super::state::SolverState;
use anyhow::Result;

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

/// A progress bar on stderr (hidden when stderr is not a terminal).
pub struct ProgressObserver {
    bar: indicatif::ProgressBar,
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
        ProgressObserver { bar }
    }
}

impl<S: SolverState + ?Sized> Observer<S> for ProgressObserver {
    fn observe(&mut self, s: &S) -> Result<()> {
        self.bar.set_position(s.iteration() as u64);
        self.bar.set_message(format!("{:.6}", s.best_cost()));
        Ok(())
    }
    fn finish(&mut self, _: &S) -> Result<()> {
        self.bar.finish_and_clear();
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
