//! Which of an evaluation's jobs this process runs: `--shard K/N`, or the task of a SLURM array
//! job (`--shard slurm`, or no `--shard` inside an array job), whose index and count SLURM
//! gives in its environment.

use std::path::{Path, PathBuf};

/// Jobs with index = `index` mod `count` are this shard's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
    /// The SLURM array task it came from (its results go to a folder of their own).
    pub slurm_task: Option<i64>,
}

impl Shard {
    /// Every job: one process runs the whole evaluation.
    pub const WHOLE: Shard = Shard { index: 0, count: 1, slurm_task: None };

    /// Whether the job of this place in the manifest's job list is this shard's.
    pub fn has(&self, index: usize) -> bool {
        index % self.count == self.index
    }

    /// The folder this shard writes in `out`: the tasks of an array job share one `out`, so
    /// each writes a folder of its own in it (`shard-K-of-N`); any other shard writes `out`.
    pub fn folder(&self, out: &Path) -> PathBuf {
        match self.slurm_task {
            Some(_) => out.join(format!("shard-{}-of-{}", self.index, self.count)),
            None => out.to_path_buf(),
        }
    }
}

/// Why the shard could not be told from `--shard` and the environment.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("--shard slurm: SLURM_ARRAY_TASK_ID is not set; run it inside a SLURM array job (sbatch --array=0-N), see docs/cluster.md")]
    NoArrayJob,
    /// The flag's value.
    #[error("--shard {0}: give K/N (0 <= K < N, e.g. 0/4) or slurm")]
    BadFlag(String),
    /// A SLURM variable that does not hold a number.
    #[error("{name}={value}: not a number")]
    NotANumber { name: &'static str, value: String },
    #[error("SLURM_ARRAY_TASK_ID is set but {0} is not; is this a SLURM array job?")]
    Missing(&'static str),
    #[error("SLURM array task {id} (min {min}, step {step}, count {count}) is not one of the array's tasks; submit a plain range such as --array=0-{}", (*.count).max(1) - 1)]
    NotATask { id: i64, min: i64, step: i64, count: i64 },
}

/// The shard from `--shard` and the environment (`env` reads a variable).
pub fn shard(flag: Option<&str>, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
    match flag {
        Some("slurm") => slurm(env)?.ok_or(ShardError::NoArrayJob),
        Some(s) => {
            let bad = || ShardError::BadFlag(s.into());
            let (k, n) = s.split_once('/').ok_or_else(bad)?;
            let (index, count): (usize, usize) =
                (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
            if count == 0 || index >= count {
                return Err(bad());
            }
            Ok(Shard { index, count, slurm_task: None })
        }
        None => Ok(slurm(env)?.unwrap_or(Shard::WHOLE)),
    }
}

/// The array task's shard: tasks numbered from SLURM_ARRAY_TASK_MIN by SLURM_ARRAY_TASK_STEP
/// (`--array=1-8:1` and `--array=0-7` both give shards 0..8 of 8). `None` outside an array job.
fn slurm(env: &dyn Fn(&str) -> Option<String>) -> Result<Option<Shard>, ShardError> {
    let Some(id) = env("SLURM_ARRAY_TASK_ID") else { return Ok(None) };
    let number = |name: &'static str, default: Option<i64>| -> Result<i64, ShardError> {
        match env(name) {
            Some(v) => v.trim().parse().map_err(|_| ShardError::NotANumber { name, value: v }),
            None => default.ok_or(ShardError::Missing(name)),
        }
    };
    let id: i64 =
        id.trim().parse().map_err(|_| ShardError::NotANumber { name: "SLURM_ARRAY_TASK_ID", value: id.clone() })?;
    let count = number("SLURM_ARRAY_TASK_COUNT", None)?;
    let min = number("SLURM_ARRAY_TASK_MIN", Some(0))?;
    let step = number("SLURM_ARRAY_TASK_STEP", Some(1))?.max(1);
    let index = (id - min) / step;
    if count < 1 || index < 0 || index >= count || (id - min) % step != 0 {
        return Err(ShardError::NotATask { id, min, step, count });
    }
    Ok(Some(Shard { index: index as usize, count: count as usize, slurm_task: Some(id) }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn flags_and_slurm_arrays_give_shards() {
        let none = env(&[]);
        assert_eq!(shard(None, &none), Ok(Shard { index: 0, count: 1, slurm_task: None }));
        assert_eq!(shard(Some("2/4"), &none), Ok(Shard { index: 2, count: 4, slurm_task: None }));
        for bad in ["4/4", "1/0", "x/2", "3"] {
            assert!(shard(Some(bad), &none).is_err(), "{bad}");
        }
        assert!(shard(Some("slurm"), &none).unwrap_err().to_string().contains("SLURM_ARRAY_TASK_ID"));
        // --array=1-8 numbers its tasks from 1.
        let one_based =
            env(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "8"), ("SLURM_ARRAY_TASK_MIN", "1")]);
        assert_eq!(shard(None, &one_based), Ok(Shard { index: 2, count: 8, slurm_task: Some(3) }));
        assert_eq!(shard(Some("slurm"), &one_based), shard(None, &one_based));
        // An explicit K/N wins over the environment.
        assert_eq!(shard(Some("0/2"), &one_based).map(|s| s.slurm_task), Ok(None));
        let stepped = env(&[
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ]);
        assert_eq!(shard(None, &stepped).map(|s| s.index), Ok(3));
        let outside = env(&[("SLURM_ARRAY_TASK_ID", "5"), ("SLURM_ARRAY_TASK_COUNT", "4")]);
        assert!(shard(None, &outside).is_err());
        let no_count = env(&[("SLURM_ARRAY_TASK_ID", "0")]);
        assert!(shard(None, &no_count).unwrap_err().to_string().contains("SLURM_ARRAY_TASK_COUNT"));
    }
}
