//! The models of `firefront report`: the model directories under `--models`, what each one's
//! `config.toml` says (method, UAV type, trained and evaluated team, training seed, and the
//! config less its seed and run length, which groups runs that differ only in their seed), its
//! `train.csv` and the episode of its shipped network; and, per method and UAV type, the model
//! that represents the method in Figs. 6 and 7.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use firefront_learn::Method;
use firefront_learn::config::TrainConfig;
use firefront_sim::UavKind;

use super::kind_rank;
use crate::train_log::TrainLog;

/// The method a config names, if this build knows it (a model directory may come from another).
pub fn known_method(name: &str) -> Option<Method> {
    Method::ALL.into_iter().find(|m| m.name() == name)
}

/// Whether a method's network serves any team size (one network per UAV, shared or copied);
/// a method this build does not know is taken to serve only the team it was trained with.
pub fn serves_any_size(method: &str) -> bool {
    known_method(method).is_some_and(|m| m.parts().any_team_size)
}

/// A model directory as found under `--models`.
#[derive(Debug, Clone)]
pub struct Model {
    pub name: String,
    /// The path as given to `eval --policy`.
    pub path: PathBuf,
    pub method: String,
    pub kind: UavKind,
    pub trained_agents: usize,
    pub eval_agents: usize,
    /// The config without its seed and run length: models with equal keys differ only in the
    /// training seed.
    pub group_key: String,
    pub seed: Option<i64>,
    pub log: Option<TrainLog>,
    /// Episode of the shipped network and where that comes from.
    pub shipped_episode: Option<(f64, &'static str)>,
    /// Trained under restricted communication (`env.comm` other than perfect, SPEC §8).
    pub restricted: bool,
    /// Trained on several team sizes (`train.team_sizes`, SPEC §9): validated on their mean.
    pub multi_size: bool,
    /// Acts with spreading (`act.spread`): a deployment rule, so such a model may share its
    /// network and `train.csv` with one that acts by argmax.
    pub spreads: bool,
    /// Ensemble members (`firefront ensemble`; 1 for a single model): an ensemble shares its
    /// members' config but is a variant of its own, never one of their training seeds.
    pub members: usize,
    /// Networks averaged into this one (`firefront ensemble --average`, its `average.toml`; 0
    /// for a trained network): it carries its first member's config but was not trained with
    /// it, so it is never a training seed of that config either.
    pub averaged: usize,
}

impl Model {
    pub fn serves(&self, agents: usize) -> bool {
        serves_any_size(&self.method) || agents == self.trained_agents
    }

    /// The validation All of the shipped network: the log's validation row at
    /// [`Self::shipped_episode`], else (no validation at that episode) the run's best; a model
    /// without a log ranks last.
    fn shipped_validation_all(&self) -> f64 {
        let Some(log) = &self.log else { return f64::INFINITY };
        let at_shipped = self.shipped_episode.and_then(|(e, _)| log.validation.iter().find(|v| v.0 == e));
        at_shipped.copied().or_else(|| log.best_validation()).map_or(f64::INFINITY, |v| v.2[0])
    }

    /// `(wall seconds, episode)` at the shipped network and at the run's end.
    pub fn wall_clock(&self) -> Option<((f64, f64), (f64, f64))> {
        let log = self.log.as_ref()?;
        let end = (*log.wall_s.last()?, *log.episode.last()?);
        let (e, _) = self.shipped_episode?;
        let k = log.episode.iter().position(|&x| x == e)?;
        Some(((log.wall_s[k], e), end))
    }
}

/// The model directories under `dir` (those holding `config.toml` and `model.safetensors`), by
/// name; a directory that cannot be read is added to `problems` instead.
pub fn discover(dir: &Path, problems: &mut Vec<String>) -> Result<Vec<Model>> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot read the models directory {}", dir.display()))?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut models = Vec::new();
    for name in names {
        let path = dir.join(&name);
        if !path.join("config.toml").is_file() || !path.join("model.safetensors").is_file() {
            continue;
        }
        match read_model(&name, &path) {
            Ok(m) => models.push(m),
            Err(e) => problems.push(format!("`{}`: {e:#}", path.display())),
        }
    }
    Ok(models)
}

/// Reads the model directory `path` (its `config.toml`, weights and log), named `name`.
pub fn read_model(name: &str, path: &Path) -> Result<Model> {
    let text = std::fs::read_to_string(path.join("config.toml"))?;
    let mut v: toml::Table = toml::from_str(&text).context("config.toml is not TOML")?;
    let get = |v: &toml::Table, keys: &[&str]| -> Option<toml::Value> {
        let mut cur = v.get(keys[0])?.clone();
        for k in &keys[1..] {
            cur = cur.get(k)?.clone();
        }
        Some(cur)
    };
    // A config without `method` trains the default config's (serde fills in every missing key).
    let method = get(&v, &["method"])
        .and_then(|m| m.as_str().map(str::to_lowercase))
        .unwrap_or_else(|| TrainConfig::default().method.name().into());
    let kind: UavKind = match get(&v, &["env", "uav", "kind"]) {
        Some(k) => k.as_str().context("env.uav.kind is not a string")?.parse().map_err(anyhow::Error::msg)?,
        None => UavKind::FixedWing,
    };
    let trained_agents = get(&v, &["env", "uav", "agents"]).and_then(|a| a.as_integer()).unwrap_or(1) as usize;
    let eval_agents =
        get(&v, &["train", "eval_agents"]).and_then(|a| a.as_integer()).unwrap_or(trained_agents as i64) as usize;
    let seed = v.remove("seed").and_then(|s| s.as_integer());
    // Grouped by the effective config (every default filled in, so a key added to the config
    // since a model was trained does not split a group), less the seed, the run's length (a
    // training-seed run may be shorter than the shipped one: each network is its own run's best
    // on validation seeds) and how the step is computed (dqn.backend, train.threads: the same
    // algorithm, other fp32 rounding and speed).
    // A config this binary cannot read (a later binary's key, a typo) makes a model that no
    // evaluation could load: refused here, once, not in every cell of a report or suite.
    let parsed = TrainConfig::from_toml_str(&text, &path.join("config.toml"))?;
    let restricted = !parsed.env.comm.is_full();
    let multi_size = parsed.team_sizes().len() > 1;
    let spreads = parsed.act.spread.is_some();
    let mut key: toml::Table =
        toml::from_str(&parsed.to_toml()).context("a parsed config.toml did not write back as TOML")?;
    key.remove("seed");
    if let Some(train) = key.get_mut("train").and_then(|t| t.as_table_mut()) {
        train.remove("episodes");
        train.remove("threads");
    }
    if let Some(dqn) = key.get_mut("dqn").and_then(|t| t.as_table_mut()) {
        dqn.remove("backend");
    }
    let weights = path.join("model.safetensors");
    let members = match weights.is_file() {
        true => firefront_learn::model::members(&firefront_learn::safetensors::read(&weights)?)
            .map_err(anyhow::Error::msg)?,
        false => 1,
    };
    if members > 1 {
        key.insert("ensemble".into(), toml::Value::Integer(members as i64));
    }
    let averaged = firefront_learn::model::average_members(path)?.map_or(0, |m| m.len());
    if averaged > 0 {
        key.insert("average".into(), toml::Value::Integer(averaged as i64));
    }
    let group_key = toml::to_string(&key).unwrap_or_default();
    let log = if path.join("train.csv").is_file() { Some(TrainLog::read(&path.join("train.csv"))?) } else { None };
    let shipped_episode = match std::fs::read_to_string(path.join("shipped.toml")) {
        Ok(t) => {
            let s: toml::Table = toml::from_str(&t).context("shipped.toml is not TOML")?;
            Some((
                s.get("episode").and_then(|e| e.as_integer()).context("shipped.toml needs `episode = E`")? as f64,
                "shipped.toml",
            ))
        }
        Err(_) => log.as_ref().and_then(|l| l.best_validation()).map(|b| (b.0, "best validation")),
    };
    Ok(Model {
        name: name.to_string(),
        path: path.to_path_buf(),
        method,
        kind,
        trained_agents,
        eval_agents,
        group_key,
        seed,
        log,
        shipped_episode,
        restricted,
        multi_size,
        spreads,
        members,
        averaged,
    })
}

/// Per method, UAV type and variant (trained under restricted communication or not, on one team
/// size or several, acting with spreading or not, an ensemble or not: their validation scores
/// do not compare), the
/// model whose shipped network has the lowest validation All (then by name).
pub fn representatives(models: &[Model]) -> Vec<usize> {
    let mut best: BTreeMap<(String, usize, bool, bool, bool, bool), usize> = BTreeMap::new();
    for (i, m) in models.iter().enumerate() {
        let key = (m.method.clone(), kind_rank(m.kind), m.restricted, m.multi_size, m.spreads, m.members > 1);
        match best.get(&key) {
            Some(&j) if models[j].shipped_validation_all() <= m.shipped_validation_all() => {}
            _ => {
                best.insert(key, i);
            }
        }
    }
    best.into_values().collect()
}

/// The models of the restricted-communication figure for `kind`, among the representatives
/// `reps`: MSTA's; the best full-communication team (the lowest shipped-network validation All of
/// the team methods trained on one size under perfect communication: validation seeds, never the
/// test seeds); and every representative trained under restriction.
pub fn comm_models(models: &[Model], reps: &[usize], kind: UavKind) -> Vec<usize> {
    let of_kind = || reps.iter().copied().filter(move |&i| models[i].kind == kind);
    let full = |&i: &usize| !models[i].restricted && !models[i].multi_size;
    let msta = of_kind().filter(full).find(|&i| models[i].method == "msta");
    let team = of_kind()
        .filter(full)
        .filter(|&i| models[i].method != "msta")
        .min_by(|&a, &b| models[a].shipped_validation_all().total_cmp(&models[b].shipped_validation_all()));
    let restricted = of_kind().filter(|&i| models[i].restricted);
    msta.into_iter().chain(team).chain(restricted).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model directory holding `config` and nothing else (no log: every validation score ties).
    fn model(dir: &Path, name: &str, config: &str) -> Model {
        let path = dir.join(name);
        std::fs::create_dir_all(&path).unwrap();
        std::fs::write(path.join("config.toml"), config).unwrap();
        read_model(name, &path).unwrap()
    }

    #[test]
    fn a_spreading_deployment_of_a_network_represents_its_own_variant() {
        let dir = std::env::temp_dir().join(format!("firefront-discovery-{}", std::process::id()));
        let sets = "method = \"vdn\"\n[env.uav]\nkind = \"multi-copter\"\nagents = 3\n\
                    [network]\nteammates = \"deep-sets\"\n[train]\nteam_sizes = [3, 5]\n";
        let models = vec![
            model(&dir, "a", sets),
            model(&dir, "b", sets),
            model(&dir, "c", &format!("{sets}[act]\nspread = 10\n")),
        ];
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(!models[0].spreads && models[2].spreads);
        // `a` and `b` tie and `a` comes first; `c` is the only one of its variant.
        assert_eq!(representatives(&models), vec![0, 2]);
    }

    #[test]
    fn an_ensemble_is_a_variant_of_its_own_not_a_training_seed() {
        use firefront_learn::backend::Buffer;
        let dir = std::env::temp_dir().join(format!("firefront-discovery-ensemble-{}", std::process::id()));
        let sets = "method = \"vdn\"\n[env.uav]\nkind = \"multi-copter\"\nagents = 3\n";
        let mut models = vec![model(&dir, "a", sets), model(&dir, "b", &format!("seed = 2\n{sets}"))];
        let e = model(&dir, "e", sets);
        let var = |name: &str| Buffer { name: name.into(), shape: vec![1], data: vec![0.0] };
        let file = dir.join("e").join("model.safetensors");
        firefront_learn::safetensors::write(&file, &[var("member0.out.bias"), var("member1.out.bias")]).unwrap();
        models.push(read_model("e", &dir.join("e")).unwrap());
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!((models[0].members, e.members, models[2].members), (1, 1, 2));
        assert_eq!(models[0].group_key, models[1].group_key, "two training seeds");
        assert_ne!(models[0].group_key, models[2].group_key);
        assert_eq!(representatives(&models), vec![0, 2]);
    }

    #[test]
    fn an_average_is_not_a_training_seed_of_its_first_members_config() {
        let dir = std::env::temp_dir().join(format!("firefront-discovery-average-{}", std::process::id()));
        let sets = "method = \"vdn\"\n[env.uav]\nkind = \"multi-copter\"\nagents = 3\n";
        let a = model(&dir, "a", sets);
        let s = model(&dir, "s", sets);
        let members = [dir.join("a"), dir.join("s")];
        firefront_learn::model::save_average_members(&dir.join("s"), &members).unwrap();
        let soup = read_model("s", &dir.join("s")).unwrap();
        std::fs::write(dir.join("s").join(firefront_learn::model::AVERAGE_FILE), "members = 3\n").unwrap();
        let bad = read_model("s", &dir.join("s")).unwrap_err();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!((a.averaged, s.averaged, soup.averaged), (0, 0, 2));
        assert_eq!(a.group_key, s.group_key, "the same config, no average.toml: two training seeds");
        assert_ne!(a.group_key, soup.group_key);
        assert!(format!("{bad:#}").contains("members = "), "{bad:#}");
    }

    #[test]
    fn a_representative_is_ranked_by_its_shipped_networks_validation() {
        let dir = std::env::temp_dir().join(format!("firefront-discovery-shipped-{}", std::process::id()));
        let msta = "method = \"msta\"\n";
        let log = |rows: &[(u32, f64)]| {
            let mut t = String::from("episode,wall_s,score,val_all,val_best,val_intermediate,val_worst\n");
            for (e, v) in rows {
                t += &format!("{e},{e},0.5,{v},{v},{v},{v}\n");
            }
            t
        };
        let with = |name: &str, rows: &[(u32, f64)], shipped: Option<u32>| {
            let path = dir.join(name);
            std::fs::create_dir_all(&path).unwrap();
            std::fs::write(path.join("config.toml"), msta).unwrap();
            std::fs::write(path.join("train.csv"), log(rows)).unwrap();
            if let Some(e) = shipped {
                std::fs::write(path.join("shipped.toml"), format!("episode = {e}\n")).unwrap();
            }
            read_model(name, &path).unwrap()
        };
        // `a`'s best row (0.10) is not its shipped network (0.30); `b` ships its best (0.20).
        let a = with("a", &[(10, 0.10), (20, 0.30)], Some(20));
        let b = with("b", &[(10, 0.20)], None);
        // A shipped episode without a validation row ranks by the run's best.
        let c = with("c", &[(10, 0.15)], Some(15));
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(representatives(&[a.clone(), b.clone()]), vec![1]);
        assert_eq!(representatives(&[a, b, c]), vec![2]);
    }
}
