//! A run's log as `firefront plot` and `firefront report` read it: the per-episode columns of
//! the `train.csv` that [`firefront_learn::train()`] writes (episode, wall-clock, training score,
//! validation All / Best / Intermediate / Worst), and the run's best validation row.

use anyhow::{Context, bail};

/// One run's log: per-episode columns of train.csv.
#[derive(Debug, Clone, Default)]
pub struct TrainLog {
    /// Episode numbers.
    pub episode: Vec<f64>,
    /// Wall-clock seconds of training at the end of the episode.
    pub wall_s: Vec<f64>,
    /// Training score per episode.
    pub score: Vec<f64>,
    /// Per episode: the heuristic played it (a demonstration, `[demo]`), so its score is not the
    /// learner's. False in logs written before the column existed.
    pub demonstration: Vec<bool>,
    /// Validation rows `(episode, wall_s, [all, best, intermediate, worst])`.
    pub validation: Vec<(f64, f64, [f64; 4])>,
}

impl TrainLog {
    /// Reads a `train.csv` as written by `firefront train`.
    pub fn read(path: &std::path::Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut lines = text.lines();
        let header: Vec<&str> =
            lines.next().with_context(|| format!("{} is empty", path.display()))?.split(',').collect();
        let col = |name: &str| {
            header.iter().position(|h| *h == name).with_context(|| format!("{} has no `{name}` column", path.display()))
        };
        let (ce, cw, cs) = (col("episode")?, col("wall_s")?, col("score")?);
        let cv = [col("val_all")?, col("val_best")?, col("val_intermediate")?, col("val_worst")?];
        let cd = col("demonstration").ok();
        let mut log = Self::default();
        for line in lines {
            let f: Vec<&str> = line.split(',').collect();
            let get = |c: usize| f.get(c).and_then(|v| v.parse::<f64>().ok());
            if let (Some(e), Some(w), Some(s)) = (get(ce), get(cw), get(cs)) {
                log.episode.push(e);
                log.wall_s.push(w);
                log.score.push(s);
                log.demonstration.push(cd.and_then(|c| f.get(c)) == Some(&"1"));
                if let [Some(a), Some(b), Some(i), Some(wo)] = cv.map(get) {
                    log.validation.push((e, w, [a, b, i, wo]));
                }
            }
        }
        if log.episode.is_empty() {
            bail!("{} has no episodes", path.display());
        }
        Ok(log)
    }

    /// The validation row with the lowest All (the first of equals): the network a run keeps
    /// in `best-model/`.
    pub fn best_validation(&self) -> Option<(f64, f64, [f64; 4])> {
        self.validation.iter().copied().fold(None, |best: Option<(f64, f64, [f64; 4])>, v| match best {
            Some(b) if b.2[0] <= v.2[0] => Some(b),
            _ => Some(v),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_validation_is_the_first_lowest_all() {
        let log = TrainLog {
            validation: vec![(1.0, 1.0, [0.5; 4]), (2.0, 2.0, [0.3; 4]), (3.0, 3.0, [0.3; 4])],
            ..Default::default()
        };
        assert_eq!(log.best_validation().unwrap().0, 2.0);
    }

    #[test]
    fn demonstration_episodes_are_marked_where_the_log_has_the_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("train.csv");
        std::fs::write(&path, "episode,wall_s,score,val_all,val_best,val_intermediate,val_worst,demonstration\n1,1,0.5,,,,,0\n2,2,0.2,,,,,1\n3,3,0.4,,,,,\n").unwrap();
        assert_eq!(TrainLog::read(&path).unwrap().demonstration, [false, true, false]);
        std::fs::write(&path, "episode,wall_s,score,val_all,val_best,val_intermediate,val_worst\n1,1,0.5,,,,\n")
            .unwrap();
        assert_eq!(TrainLog::read(&path).unwrap().demonstration, [false]);
    }
}
