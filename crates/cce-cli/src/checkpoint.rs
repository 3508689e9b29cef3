//! `checkpoint.json`: the finished seeds and, mid-seed, the state of the seed that runs,
//! so that `cce resume` continues where a run stopped and ends with the same numbers.
//! One type serves both ways: borrowing what it saves when written (the state is not
//! copied every K iterations), owning it when read.

use crate::curves::CurveRow;
use crate::files::{read_json, write_json};
use crate::schema::{PolicyEstimate, SeedResult};
use anyhow::{Context, Result};
use cce_core::{ExpFamily, RunState};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::path::Path;

/// `checkpoint.json`.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Checkpoint<'a, D: ExpFamily> {
    /// The finished seeds.
    pub completed: Cow<'a, [SeedResult]>,
    /// The seed that runs, if one does.
    pub current: Option<Current<'a, D>>,
}

/// The seed that runs, as far as it got.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Current<'a, D: ExpFamily> {
    /// Its seed.
    pub seed: u64,
    /// Its initial policy's estimate.
    pub initial: Cow<'a, PolicyEstimate>,
    /// The optimizer and run loop's state.
    pub state: Cow<'a, RunState<D>>,
    /// Its curve so far.
    pub rows: Cow<'a, [CurveRow]>,
}

impl<D: ExpFamily> Checkpoint<'_, D> {
    /// The checkpoint at `path`, or an empty one if there is none.
    pub fn read(path: &Path) -> Result<Self> {
        if path.exists() {
            read_json(path).context("the checkpoint does not match this experiment's distribution")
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
