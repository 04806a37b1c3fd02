//! A training run's logs: `OUT/train.csv`, one row per episode, and the same scalars as
//! TensorBoard events (`OUT/events.out.tfevents.*`, [`super::tfevents`]).
//!
//! [`COLUMNS`] is the CSV's schema, the one place its columns are named: the writer formats a
//! [`Row`] in that order, readers find a column by name ([`column()`]; `firefront plot` and
//! `report` read the header). A resumed run keeps the rows up to its checkpoint ([`truncate`]);
//! a log written before columns were added at the end of the schema is migrated there: it gets
//! the current header and empty fields (unknown) in the new columns.

use std::fs::File;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, bail};
use firefront_sim::evaluation::Summary;

use super::tfevents::EventWriter;

/// The columns of `train.csv`, in order.
pub const COLUMNS: [&str; 18] = [
    "episode",
    "seed",
    "frames",
    "grad_steps",
    "wall_s",
    "epsilon",
    "score",
    "return",
    "loss",
    "q_mean",
    "env_steps_per_s",
    "grad_steps_per_s",
    "val_all",
    "val_best",
    "val_intermediate",
    "val_worst",
    "demonstration",
    "refill_frames",
];

/// The index of column `name` in [`COLUMNS`].
pub fn column(name: &str) -> Option<usize> {
    COLUMNS.iter().position(|c| *c == name)
}

/// The CSV header line (without its newline).
pub fn header() -> String {
    COLUMNS.join(",")
}

/// One episode's row.
#[derive(Debug, Clone)]
pub struct Row {
    /// Episodes done, this one included.
    pub episode: u64,
    /// The episode's seed.
    pub seed: u64,
    /// Frames played by the learner so far.
    pub frames: u64,
    /// Gradient steps so far.
    pub grad_steps: u64,
    /// Seconds of training so far (all sessions of the run), written to the millisecond: the
    /// thread benchmark (`scripts/bench-threads.sh`) divides short runs' gradient steps by it.
    pub wall_s: f64,
    /// ε of the episode.
    pub epsilon: f64,
    /// The episode's score (All of one episode).
    pub score: f64,
    /// The team's return.
    pub team_return: f64,
    /// Mean TD loss of its gradient steps (NaN: none, an empty field).
    pub loss: f64,
    /// Mean Q-value of its gradient steps (NaN: none).
    pub q_mean: f64,
    /// Environment steps per second.
    pub env_steps_per_s: f64,
    /// Gradient steps per second.
    pub grad_steps_per_s: f64,
    /// The validation after this episode, if one ran.
    pub validation: Option<Summary>,
    /// Whether the heuristic played it (`[demo]`).
    pub demonstration: bool,
    /// Frames played to refill the replay memory before it (after a light resume).
    pub refill_frames: u64,
}

/// A value with 6 decimals, or an empty field where it is not finite (unknown).
fn fmt(v: f64) -> String {
    if v.is_finite() { format!("{v:.6}") } else { String::new() }
}

impl Row {
    /// The row's fields, one per [`COLUMNS`] entry.
    pub fn fields(&self) -> [String; COLUMNS.len()] {
        let v = |f: fn(&Summary) -> f64| fmt(self.validation.as_ref().map(f).unwrap_or(f64::NAN));
        [
            self.episode.to_string(),
            self.seed.to_string(),
            self.frames.to_string(),
            self.grad_steps.to_string(),
            format!("{:.3}", self.wall_s),
            format!("{:.6}", self.epsilon),
            format!("{:.6}", self.score),
            self.team_return.to_string(),
            fmt(self.loss),
            fmt(self.q_mean),
            format!("{:.1}", self.env_steps_per_s),
            format!("{:.2}", self.grad_steps_per_s),
            v(|s| s.all),
            v(|s| s.best),
            v(|s| s.intermediate),
            v(|s| s.worst),
            u8::from(self.demonstration).to_string(),
            self.refill_frames.to_string(),
        ]
    }
}

/// The open logs of a run.
pub struct Log {
    csv: File,
    events: EventWriter,
}

impl Log {
    /// Opens `OUT/train.csv` (appended to on `resume`, after [`truncate`]; else written anew
    /// with its header) and a new TensorBoard event file.
    pub fn open(out: &Path, resume: bool) -> anyhow::Result<Self> {
        let path = out.join("train.csv");
        let fresh = !path.is_file() || !resume;
        let mut csv = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(!fresh)
            .truncate(fresh)
            .open(&path)
            .with_context(|| format!("opening {}", path.display()))?;
        if fresh {
            writeln!(csv, "{}", header())?;
        }
        Ok(Self { csv, events: EventWriter::create(out)? })
    }

    /// Writes `row`, and its scalars to TensorBoard; `sizes` are the validation's All per team
    /// size (tagged per size where there are several).
    pub fn write(&mut self, row: &Row, sizes: &[(usize, f64)]) -> anyhow::Result<()> {
        writeln!(self.csv, "{}", row.fields().join(","))?;
        let mut scalars = vec![
            ("train/score".to_string(), row.score as f32),
            ("train/return".into(), row.team_return as f32),
            ("train/loss".into(), row.loss as f32),
            ("train/q_mean".into(), row.q_mean as f32),
            ("train/epsilon".into(), row.epsilon as f32),
            ("perf/env_steps_per_s".into(), row.env_steps_per_s as f32),
            ("perf/grad_steps_per_s".into(), row.grad_steps_per_s as f32),
        ];
        if let Some(s) = &row.validation {
            if sizes.len() > 1 {
                scalars.extend(sizes.iter().map(|(n, a)| (format!("validation/all_{n}_uavs"), *a as f32)));
            }
            scalars.push(("validation/all".into(), s.all as f32));
            scalars.push(("validation/best".into(), s.best as f32));
            scalars.push(("validation/worst".into(), s.worst as f32));
        }
        let tagged: Vec<(&str, f32)> = scalars.iter().map(|(t, v)| (t.as_str(), *v)).collect();
        self.events.scalars(row.episode as i64, &tagged)?;
        Ok(())
    }

    /// Flushes both logs (at every checkpoint, so that a resumed run finds its rows).
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.csv.flush()?;
        self.events.flush()?;
        Ok(())
    }
}

/// Keeps the rows of `train.csv` at `path` up to episode `last` (a resumed run drops what came
/// after its checkpoint), migrating an older log's header (see the module docs).
pub fn truncate(path: &Path, last: u64) -> anyhow::Result<()> {
    if !path.is_file() {
        return Ok(());
    }
    let text = std::fs::read_to_string(path)?;
    let now = header();
    let old = text.lines().next().unwrap_or_default();
    let missing = match now.strip_prefix(old) {
        _ if old.is_empty() => 0,
        Some(rest) if rest.is_empty() || rest.starts_with(',') => rest.matches(',').count(),
        _ => bail!("{}: unknown header `{old}`; expected `{now}`", path.display()),
    };
    let mut out = format!("{now}\n");
    for line in text.lines().skip(1) {
        if line.split(',').next().and_then(|e| e.parse::<u64>().ok()).is_some_and(|e| e <= last) {
            out.push_str(line);
            out.push_str(&",".repeat(missing));
            out.push('\n');
        }
    }
    crate::atomic::write_atomic(path, out.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_log_keeps_its_rows_and_gains_new_columns() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("train.csv");
        let h = header();
        let old = h.strip_suffix(",demonstration,refill_frames").unwrap();
        std::fs::write(&path, format!("{old}\n1,a\n2,b\n3,c\n")).unwrap();
        truncate(&path, 2).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{h}\n1,a,,\n2,b,,\n"));
        std::fs::write(&path, format!("{h}\n1,a,0,0\n2,b,1,0\n")).unwrap();
        truncate(&path, 1).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{h}\n1,a,0,0\n"));
        std::fs::write(&path, "episode,other\n1,2\n").unwrap();
        let e = truncate(&path, 1).unwrap_err().to_string();
        assert!(e.contains("unknown header"), "{e}");
    }

    #[test]
    fn a_row_has_a_field_per_column_in_the_schemas_order() {
        let row = Row {
            episode: 7,
            seed: 42,
            frames: 2240,
            grad_steps: 100,
            wall_s: 12.34,
            epsilon: 0.5,
            score: 0.25,
            team_return: 1.5,
            loss: f64::NAN,
            q_mean: 2.0,
            env_steps_per_s: 900.04,
            grad_steps_per_s: 3.456,
            validation: None,
            demonstration: true,
            refill_frames: 0,
        };
        let f = row.fields();
        let at = |name| f[column(name).unwrap()].as_str();
        assert_eq!((at("episode"), at("seed"), at("frames"), at("wall_s")), ("7", "42", "2240", "12.340"));
        assert_eq!((at("loss"), at("q_mean"), at("val_all"), at("demonstration")), ("", "2.000000", "", "1"));
        assert_eq!(column("refill_frames"), Some(COLUMNS.len() - 1));
        assert_eq!(column("nope"), None);
    }
}
