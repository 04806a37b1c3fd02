//! The team's shared belief map and coverage age (SPEC §4, paper §III-C and §V-A).
//!
//! The belief `b̂` of a cell is its burning state at its most recent measurement (0 before the
//! first); the coverage age is the number of UAV steps since that measurement, capped at 255
//! (255 before the first). Measurements are exchanged, so one map serves the whole team; under
//! restricted communication (SPEC §8, [`crate::comm`]) each UAV also keeps one, and maps are
//! merged with [`BeliefMap::merge_in`].
//!
//! The map stores the step of each cell's last measurement rather than its age, so that a UAV
//! step touches only the measured cells instead of ageing all 10 000.
//!
//! Under noisy sensing (SPEC §10) a measurement is a *report* that may be wrong, and the
//! [`BeliefRule`] says what the map makes of it: `last` keeps the most recent report (the
//! paper's rule, and the only one above); `bayes` keeps per cell the log-odds `L` of every
//! report so far (`L += log(Pd/Pfa)` on "burning", `L += log((1−Pd)/(1−Pfa))` on "not
//! burning", clamped to ±log 99), the cell flagged burning iff `L > 0`, and the observation's
//! belief layer `max(0, L) / log 99`. With Pd = 1 and Pfa = 0 the two rules give the same map.

use serde::{Deserialize, Serialize};

/// How a map turns reports into belief (SPEC §10, `sensor.belief`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BeliefRule {
    /// The most recent report (the paper).
    #[default]
    Last,
    /// Log-odds of every report, clamped to ±log 99.
    Bayes,
}

/// The config's names, `last` and `bayes` (the command line's `--belief`, Python's `belief=`).
impl std::str::FromStr for BeliefRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "last" => Ok(BeliefRule::Last),
            "bayes" => Ok(BeliefRule::Bayes),
            _ => Err(format!("expected `last` or `bayes`, got `{s}`")),
        }
    }
}

impl BeliefRule {
    /// Whether this is the paper's rule (and then not written in configs).
    pub fn is_last(&self) -> bool {
        *self == BeliefRule::Last
    }
}

/// `log 99`: the log-odds clamp of the `bayes` rule.
pub const LOG_ODDS_MAX: f32 = 4.59512;

/// The log-odds increments of a report "burning" and "not burning" under detection `pd` and
/// false-alarm probability `pfa`: infinite for a certain report (Pfa = 0, Pd = 1), which then
/// sets the clamped sum to ±log 99 whatever it was (the paper's rule).
pub fn log_odds_steps(pd: f64, pfa: f64) -> (f32, f32) {
    (((pd / pfa).ln()) as f32, (((1.0 - pd) / (1.0 - pfa)).ln()) as f32)
}

/// Largest coverage age; also the age of a never-measured cell.
pub const MAX_AGE: u32 = 255;
const NEVER: i32 = i32::MIN / 2;

/// Shared belief and coverage of a grid.
#[derive(Debug, Clone)]
pub struct BeliefMap {
    belief: Vec<u8>,
    seen_at: Vec<i32>,
    /// Index of the last completed UAV step; −1 before the first.
    now: i32,
    /// The `bayes` rule's log-odds per cell; empty under `last`.
    log_odds: Vec<f32>,
    /// The `bayes` rule's increments of a report "burning" and "not burning".
    steps: (f32, f32),
}

impl BeliefMap {
    /// A map of `cells` cells, nothing measured yet, under the `last` rule.
    pub fn new(cells: usize) -> Self {
        Self { belief: vec![0; cells], seen_at: vec![NEVER; cells], now: -1, log_odds: Vec::new(), steps: (0.0, 0.0) }
    }

    /// A map under `rule` for reports of detection `pd` and false-alarm probability `pfa`.
    pub fn with_rule(cells: usize, rule: BeliefRule, pd: f64, pfa: f64) -> Self {
        let mut m = Self::new(cells);
        if rule == BeliefRule::Bayes {
            m.log_odds = vec![0.0; cells];
            m.steps = log_odds_steps(pd, pfa);
        }
        m
    }

    /// Forgets everything (start of an episode).
    pub fn clear(&mut self) {
        self.belief.fill(0);
        self.seen_at.fill(NEVER);
        self.log_odds.fill(0.0);
        self.now = -1;
    }

    /// The `bayes` rule's log-odds per cell; `None` under `last`.
    pub fn log_odds(&self) -> Option<&[f32]> {
        (!self.log_odds.is_empty()).then_some(&self.log_odds[..])
    }

    /// Records a report (`burning` 0 or 1) of cell `c` in the current step under the map's
    /// rule; returns the flag before it. Under `last` this is [`Self::measure`].
    #[inline]
    pub fn report(&mut self, c: usize, burning: u8) -> u8 {
        if self.log_odds.is_empty() {
            return self.measure(c, burning);
        }
        let before = self.belief[c];
        let l = &mut self.log_odds[c];
        *l = (*l + if burning == 1 { self.steps.0 } else { self.steps.1 }).clamp(-LOG_ODDS_MAX, LOG_ODDS_MAX);
        self.belief[c] = (*l > 0.0) as u8;
        self.seen_at[c] = self.now;
        before
    }

    /// [`Self::report`] of the cells `first..first + reports.len()` in order, calling
    /// `changed(c, flagged)` for every cell whose flag a report changes; under `last` one copy
    /// and one fill of the run's slices.
    #[inline]
    pub fn report_run(&mut self, first: usize, reports: &[u8], mut changed: impl FnMut(usize, bool)) {
        let end = first + reports.len();
        if !self.log_odds.is_empty() {
            for (c, &r) in (first..end).zip(reports) {
                if self.report(c, r) != self.belief[c] {
                    changed(c, self.belief[c] == 1);
                }
            }
            return;
        }
        let belief = &mut self.belief[first..end];
        if *belief != *reports {
            for ((c, &b), &r) in (first..).zip(belief.iter()).zip(reports) {
                if b != r {
                    changed(c, r == 1);
                }
            }
        }
        belief.copy_from_slice(reports);
        self.seen_at[first..end].fill(self.now);
    }

    /// Marks the start of UAV step `t`'s measurements.
    #[inline]
    pub fn begin_step(&mut self, t: i32) {
        self.now = t;
    }

    /// 1 where the last measurement saw fire, row-major.
    #[inline]
    pub fn belief(&self) -> &[u8] {
        &self.belief
    }

    /// Records a measurement of cell `c` in the current step; returns the belief before it.
    #[inline]
    pub fn measure(&mut self, c: usize, burning: u8) -> u8 {
        let before = self.belief[c];
        self.belief[c] = burning;
        self.seen_at[c] = self.now;
        before
    }

    /// Steps since cell `c` was last measured, capped at [`MAX_AGE`].
    #[inline]
    pub fn age(&self, c: usize) -> u32 {
        ((self.now - self.seen_at[c]) as u32).min(MAX_AGE)
    }

    /// The map as [`SeenCells`]: what [`crate::observation::Renderer::prepare`] converts.
    pub fn cells(&self) -> SeenCells<'_> {
        SeenCells::new(&self.belief, &self.seen_at, self.now)
    }

    /// Writes every cell's coverage age (0–255) into `out`, row-major: with [`Self::belief`],
    /// the compact snapshot the replay memory stores.
    pub fn ages_into(&self, out: &mut [u8]) {
        for (c, o) in out.iter_mut().enumerate() {
            *o = self.age(c) as u8;
        }
    }

    /// Sets a cell directly (for tests and hand-built scenarios): its belief and its age now.
    pub fn set(&mut self, c: usize, belief: u8, age: u32) {
        self.belief[c] = belief;
        self.seen_at[c] = if age >= MAX_AGE { NEVER } else { self.now - age as i32 };
    }

    /// Merges `other` into this map (SPEC §8): per cell the most recent measurement wins, so
    /// the coverage age is the minimum of the two. Two measurements of one step saw the same
    /// true state; should hand-built maps disagree there, burning wins.
    pub fn merge_in(&mut self, other: &BeliefMap) {
        debug_assert_eq!(self.len(), other.len());
        if !self.log_odds.is_empty() {
            return self.merge_log_odds(other);
        }
        // The entry of the more recent measurement (then the larger belief) wins, as the tuple
        // order `(seen, belief)` says. Maps that merged one step ago differ only where they
        // measured since, so blocks of cells that are equal in both (a memory compare) are
        // skipped; the others are merged cell by cell, branch-free.
        const BLOCK: usize = 64;
        let blocks = self.belief.chunks_mut(BLOCK).zip(self.seen_at.chunks_mut(BLOCK));
        for ((bb, sb), (ob, os)) in blocks.zip(other.belief.chunks(BLOCK).zip(other.seen_at.chunks(BLOCK))) {
            if *sb == *os && *bb == *ob {
                continue;
            }
            merge_cells(bb, sb, ob, os);
        }
    }

    /// [`Self::merge_in`] under `bayes`: the entry (log-odds, flag, step) of the map with the
    /// more recent report wins, so evidence is never counted twice.
    fn merge_log_odds(&mut self, other: &BeliefMap) {
        for c in 0..self.belief.len() {
            self.merge_log_odds_cell(other, c);
        }
    }

    #[inline]
    fn merge_log_odds_cell(&mut self, other: &BeliefMap, c: usize) {
        let (os, ol) = (other.seen_at[c], other.log_odds.get(c).copied().unwrap_or(0.0));
        if (os, ol) > (self.seen_at[c], self.log_odds[c]) {
            (self.belief[c], self.seen_at[c], self.log_odds[c]) = (other.belief[c], os, ol);
        }
    }

    /// [`Self::merge_in`] of the cells `first..=last` alone (the rest left as they are).
    pub fn merge_range(&mut self, other: &BeliefMap, first: usize, last: usize) {
        if !self.log_odds.is_empty() {
            return (first..=last).for_each(|c| self.merge_log_odds_cell(other, c));
        }
        let (bb, sb) = (&mut self.belief[first..=last], &mut self.seen_at[first..=last]);
        merge_cells(bb, sb, &other.belief[first..=last], &other.seen_at[first..=last]);
    }

    /// Copies `other`'s cells `first..=last` (belief, step, log-odds) into this map.
    pub fn copy_range(&mut self, other: &BeliefMap, first: usize, last: usize) {
        self.belief[first..=last].copy_from_slice(&other.belief[first..=last]);
        self.seen_at[first..=last].copy_from_slice(&other.seen_at[first..=last]);
        if !self.log_odds.is_empty() {
            self.log_odds[first..=last].copy_from_slice(&other.log_odds[first..=last]);
        }
    }

    /// Cells burning in `state` ([`crate::timeline::CellState`] per cell) and not flagged
    /// burning in this map: `missed_t` of eq. (4) on this map.
    pub fn missed(&self, state: &[u8]) -> u32 {
        let burning = crate::timeline::CellState::Burning as u8;
        state.iter().zip(&self.belief).map(|(&s, &b)| (s == burning && b == 0) as u32).sum()
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.belief.len()
    }

    /// Whether the map has no cells.
    pub fn is_empty(&self) -> bool {
        self.belief.is_empty()
    }
}

/// The `last` rule's merge of cells (beliefs `bb`, steps `sb`) with others' (`ob`, `os`):
/// per cell the larger `(step, belief)`, branch-free.
#[inline]
fn merge_cells(bb: &mut [u8], sb: &mut [i32], ob: &[u8], os: &[i32]) {
    for ((b, s), (&ob, &os)) in bb.iter_mut().zip(sb.iter_mut()).zip(ob.iter().zip(os)) {
        let take = (os > *s) | ((os == *s) & (ob > *b));
        *b = if take { ob } else { *b };
        *s = if take { os } else { *s };
    }
}

/// A belief map held as belief bits and the step of each cell's last measurement (how
/// [`BeliefMap`] and the replay memory's rebuilt frames hold it): coverage =
/// `min(now − seen, 255) / 255`. [`crate::observation::Renderer::prepare_from`] converts it to the renderer's floats.
#[derive(Debug, Clone)]
pub struct SeenCells<'a> {
    pub(crate) belief: &'a [u8],
    pub(crate) seen: &'a [i32],
    pub(crate) now: i32,
}

impl<'a> SeenCells<'a> {
    /// Cells with belief `belief` (0/1) last measured at steps `seen` (row-major, equal
    /// lengths; a never-measured cell has a `seen` at least 255 steps before `now`), at `now`.
    pub fn new(belief: &'a [u8], seen: &'a [i32], now: i32) -> Self {
        assert_eq!(belief.len(), seen.len(), "SeenCells: belief and seen have different lengths");
        Self { belief, seen, now }
    }
}

impl SeenCells<'_> {
    /// Steps since cell `c` was last measured, capped at [`MAX_AGE`] (as `BeliefMap::age`: a
    /// corrupt future step wraps to a large age and is capped).
    #[inline(always)]
    pub fn age(&self, c: usize) -> u32 {
        (self.now.wrapping_sub(self.seen[c]) as u32).min(MAX_AGE)
    }
}
