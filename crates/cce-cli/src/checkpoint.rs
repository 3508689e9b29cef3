//! `checkpoint.json`: the finished seeds and, mid-seed, the state of the seed that runs,
//! so that `cce resume` continues where a run stopped and ends with the same numbers.
//! The seed's state is its algorithm's: CCE's run loop state (`cce_core::RunState`) or
//! a gradient baseline's (`cce_baselines::TrainState`); one checkpoint type, generic in
//! it, and one writer ([`Checkpointing::after`]) serve both. One type serves both ways:
//! borrowing what it saves when written (the state is not copied every K iterations),
//! owning it when read.

use crate::curves::CurveRow;
use crate::files::{read_json, write_json};
use crate::schema::{PolicyEstimate, SeedResult};
use anyhow::{Context, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::path::Path;

/// `checkpoint.json`, with the state `S` of a seed that runs.
#[derive(Serialize, Deserialize)]
#[serde(bound(serialize = "S: Serialize", deserialize = "S: DeserializeOwned"))]
pub struct Checkpoint<'a, S: Clone> {
    /// The finished seeds.
    pub completed: Cow<'a, [SeedResult]>,
    /// The seed that runs, if one does.
    pub current: Option<Current<'a, S>>,
}

/// The seed that runs, as far as it got.
#[derive(Serialize, Deserialize)]
#[serde(bound(serialize = "S: Serialize", deserialize = "S: DeserializeOwned"))]
pub struct Current<'a, S: Clone> {
    /// Its seed.
    pub seed: u64,
    /// Its initial policy's estimate.
    pub initial: Cow<'a, PolicyEstimate>,
    /// The algorithm's state: the optimizer and run loop's (CCE), or the training
    /// loop's (a gradient baseline).
    pub state: Cow<'a, S>,
    /// Its curve so far.
    pub rows: Cow<'a, [CurveRow]>,
}

impl<S: Clone + Serialize + DeserializeOwned> Checkpoint<'_, S> {
    /// The checkpoint at `path`, or an empty one if there is none.
    pub fn read(path: &Path) -> Result<Self> {
        if path.exists() {
            read_json(path)
                .context("the checkpoint does not match this experiment's algorithm or distribution")
        } else {
            Ok(Checkpoint { completed: Cow::Owned(Vec::new()), current: None })
        }
    }

    /// Write it to `path` (atomically).
    pub fn write(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }
}

/// Where and how often a seed checkpoints, and the seeds finished before it.
#[derive(Clone, Copy)]
pub struct Checkpointing<'a> {
    /// `checkpoint.json`.
    pub path: &'a Path,
    /// Every K iterations (None: only after each seed).
    pub every: Option<u64>,
    /// The seeds finished before.
    pub completed: &'a [SeedResult],
}

impl Checkpointing<'_> {
    /// After `iteration` of a seed: write the checkpoint (the seeds finished before, and
    /// `current`) if the iteration is a positive multiple of K.
    pub fn after<S: Clone + Serialize + DeserializeOwned>(
        &self,
        iteration: u64,
        current: Current<'_, S>,
    ) -> Result<()> {
        if !self.every.is_some_and(|every| iteration > 0 && iteration % every == 0) {
            return Ok(());
        }
        let checkpoint = Checkpoint { completed: Cow::Borrowed(self.completed), current: Some(current) };
        checkpoint.write(self.path)
    }
}
