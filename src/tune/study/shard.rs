//! `study --shard I/N`: which of a study's runs one job of an array flies.

use anyhow::Result;

/// Which share of the study's runs a process flies: the runs whose place in
/// the fixed order (spaces × optimisers × seeds, as `[study]` lists them)
/// is ≡ `index` mod `count`. `Shard::ALL` is the whole study.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// `I/N` with 0 ≤ I < N.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || {
            crate::error::bad(format!(
                "--shard {s}: expected I/N with 0 <= I < N (e.g. 0/3), or auto"
            ))
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The shard a job array gives this task: Slurm's
    /// `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`) of
    /// `SLURM_ARRAY_TASK_COUNT`, or a Kubernetes Indexed Job's
    /// `JOB_COMPLETION_INDEX` of `shards` (`--shards N`; it also overrides
    /// Slurm's count).
    pub fn from_env(env: &dyn Fn(&str) -> Option<String>, shards: Option<usize>) -> Result<Shard> {
        let num = |name: &str| -> Result<Option<usize>> {
            env(name)
                .map(|v| {
                    v.trim().parse::<usize>().map_err(|_| {
                        crate::error::bad(format!("--shard auto: {name}={v} is not a whole number"))
                    })
                })
                .transpose()
        };
        let (index, count) = if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let count = shards.or(num("SLURM_ARRAY_TASK_COUNT")?).ok_or_else(|| {
                crate::error::bad(
                    "--shard auto: SLURM_ARRAY_TASK_COUNT is not set (pass --shards N)",
                )
            })?;
            (id.checked_sub(min).ok_or_else(|| {
                crate::error::bad(format!("--shard auto: SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"))
            })?, count)
        } else if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let count = shards.ok_or_else(|| {
                crate::error::bad("--shard auto with JOB_COMPLETION_INDEX needs --shards N (the Job's completions)")
            })?;
            (i, count)
        } else {
            return Err(crate::error::bad(
                "--shard auto: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set (not in a job array?)",
            ));
        };
        Shard::parse(&format!("{index}/{count}"))
    }

    pub(super) fn takes(&self, order: usize) -> bool {
        order % self.count == self.index
    }
}
