//! Model directories, read without libtorch: where a trained team's files are and what they
//! say. A **model directory** holds `model.safetensors` (the online agent network(s): one, or
//! INDI's one per UAV prefixed `agent<i>.`) and `config.toml` (the whole [`TrainConfig`] it was
//! trained with). Training writes one as `OUT/model/` and `OUT/best-model/`; `models/` ships
//! some ([`save`]: no libtorch needed). [`crate::native_policy`] runs one on the native network, the
//! one deployment path (the CLI, the Python package, the ONNX export, the curriculum's warm start).
//!
//! An **ensemble** directory (`firefront ensemble`) has the same two files: the members' shared
//! `config.toml` (the first member's) and every member's variables prefixed `member<m>.`. Its
//! team acts on the mean of the members' Q-values; it runs on the native network only. An
//! **average** (`firefront ensemble --average`, [`average`]) is one network whose weights are
//! the members' mean: a plain model directory, plus [`AVERAGE_FILE`] naming its members.

use std::path::{Path, PathBuf};

use crate::backend::buffer::Buffer;
use crate::config::TrainConfig;
use crate::error::{LearnError, Result};

/// File of the network variables in a model directory.
pub const MODEL_FILE: &str = "model.safetensors";
/// File of the training config in a model directory.
pub const CONFIG_FILE: &str = "config.toml";
/// File of an average's members in its model directory (`members = ["DIR", …]`, as given to
/// [`average`]): its `config.toml` is the first member's, so this file is what says the network
/// was not trained with it (`firefront report` reads it).
pub const AVERAGE_FILE: &str = "average.toml";

/// Writes a model directory: the variables of the network(s) (INDI's prefixed `agent<i>.`, as
/// the learner's `model_variables` names them; an ensemble's `member<m>.`) and the
/// config they were trained with, each file written whole ([`crate::atomic`]).
pub fn save(dir: &Path, cfg: &TrainConfig, vars: &[Buffer]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(LearnError::io(dir))?;
    crate::safetensors::write(&dir.join(MODEL_FILE), vars)?;
    crate::atomic::write_atomic(&dir.join(CONFIG_FILE), cfg.to_toml().as_bytes())
}

/// The model directory a path names: the directory itself, or the directory of a
/// `model.safetensors` file.
pub fn model_dir(path: &Path) -> PathBuf {
    if path.is_file() { path.parent().map(Path::to_path_buf).unwrap_or_default() } else { path.to_path_buf() }
}

/// The report name of the model at `path`: `method:directory`, e.g. `msta:msta-fixed-wing-cpu`.
pub fn model_name(cfg: &TrainConfig, path: &Path) -> String {
    let dir = model_dir(path);
    let base = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| dir.display().to_string());
    format!("{}:{base}", cfg.method.name())
}

/// The config of the model directory at `path` and the path of its weights file; `Err` says
/// which file is missing (or that the path does not exist) or why the config is invalid.
pub fn open(path: &Path) -> Result<(TrainConfig, PathBuf)> {
    if !path.exists() {
        return Err(LearnError::corrupt(path, "no such file or directory: expected a model directory"));
    }
    let dir = model_dir(path);
    let (cfg_path, weights) = (dir.join(CONFIG_FILE), dir.join(MODEL_FILE));
    if !cfg_path.is_file() || !weights.is_file() {
        return Err(LearnError::corrupt(
            &dir,
            format!(
                "a model directory needs `{CONFIG_FILE}` and `{MODEL_FILE}` (as written by `firefront train` in OUT/model/)"
            ),
        ));
    }
    Ok((TrainConfig::load(&cfg_path)?, weights))
}

/// The variable-name prefix of agent network `k` of `n` in a model file (INDI's `agent<k>.`).
pub fn agent_prefix(k: usize, n: usize) -> String {
    if n > 1 { format!("agent{k}.") } else { String::new() }
}

/// The variable-name prefix of ensemble member `m` of `members` (none for a single model).
pub fn member_prefix(m: usize, members: usize) -> String {
    if members > 1 { format!("member{m}.") } else { String::new() }
}

/// The members of a model file's variables: 1 for a single model, `M` for an ensemble whose
/// variables are all prefixed `member0.` … `member<M-1>.`; `Err` for a mix or a gap.
pub fn members(vars: &[Buffer]) -> std::result::Result<usize, String> {
    let index = |b: &Buffer| {
        let rest = b.name.strip_prefix("member")?;
        let (m, _) = rest.split_once('.')?;
        m.parse::<usize>().ok()
    };
    let found: Vec<Option<usize>> = vars.iter().map(index).collect();
    if found.iter().all(Option::is_none) {
        return Ok(1);
    }
    if found.iter().any(Option::is_none) {
        return Err("some variables are prefixed `member<m>.` and some are not".into());
    }
    let n = found.iter().flatten().max().map_or(0, |m| m + 1);
    match (0..n).find(|m| !found.contains(&Some(*m))) {
        Some(gap) => Err(format!("ensemble member {gap} of {n} has no variables")),
        None => Ok(n),
    }
}

/// The variables of network `k` of `n` of ensemble member `m` of `members`, their prefixes
/// stripped.
pub fn network_vars(vars: &[Buffer], m: usize, members: usize, k: usize, n: usize) -> Vec<Buffer> {
    let prefix = format!("{}{}", member_prefix(m, members), agent_prefix(k, n));
    (vars.iter())
        .filter_map(|b| b.name.strip_prefix(&prefix).map(|name| Buffer { name: name.to_string(), ..b.clone() }))
        .collect()
}

/// The opened members of an ensemble or an average of the model directories `paths` (two or
/// more), each with its variables: the members must share their config but for what only
/// training reads (`seed`, `[train]`, `[dqn]`, `[exploration]`, `[replay]`, `[demo]`,
/// `[distill]`: how they were trained, not what they are: the environment, observation,
/// network and method are the same) and, with `any_act`, `[act]` (an average flies with the
/// first member's rule; an ensemble's members act as one, so theirs must agree); `Err` names
/// the first that does not, or one that is an ensemble.
fn open_members(paths: &[PathBuf], what_for: &str, any_act: bool) -> Result<Vec<(TrainConfig, Vec<Buffer>)>> {
    if paths.len() < 2 {
        return Err(LearnError::config("members", format!("{what_for} needs two or more model directories")));
    }
    let opened = paths.iter().map(|p| open(p)).collect::<Result<Vec<_>>>()?;
    let first = opened[0].0.clone();
    let what = |c: &TrainConfig| TrainConfig {
        seed: first.seed,
        train: first.train.clone(),
        dqn: first.dqn.clone(),
        exploration: first.exploration.clone(),
        replay: first.replay.clone(),
        demo: first.demo.clone(),
        distill: first.distill.clone(),
        act: if any_act { first.act.clone() } else { c.act.clone() },
        ..c.clone()
    };
    let (trained, same) = if any_act {
        ("[demo], [distill], [act]", "network and method")
    } else {
        ("[demo], [distill]", "network, method and [act]")
    };
    let mut out = Vec::new();
    for (path, (cfg, weights)) in paths.iter().zip(opened) {
        if what(&cfg) != what(&first) {
            return Err(LearnError::config(
                "members",
                format!(
                    "{} differs from {} beyond how it was trained (seed, [train], [dqn], [exploration], [replay], \
                     {trained}): {what_for} joins models of one environment, observation, {same}",
                    path.display(),
                    paths[0].display()
                ),
            ));
        }
        let vars = crate::safetensors::read(&weights)?;
        if members(&vars).map_err(|e| LearnError::corrupt(&weights, e))? > 1 {
            return Err(LearnError::config("members", format!("{} is an ensemble already", path.display())));
        }
        out.push((cfg, vars));
    }
    Ok(out)
}

/// An ensemble of the model directories `paths` (two or more, as `open_members` checks them):
/// the first one's config and every member's variables prefixed `member<m>.`, as [`save`] writes
/// them.
pub fn ensemble(paths: &[PathBuf]) -> Result<(TrainConfig, Vec<Buffer>)> {
    let opened = open_members(paths, "an ensemble", false)?;
    let cfg = opened[0].0.clone();
    let mut out = Vec::new();
    for (m, (_, vars)) in opened.into_iter().enumerate() {
        let prefix = member_prefix(m, paths.len());
        out.extend(vars.into_iter().map(|b| Buffer { name: format!("{prefix}{}", b.name), ..b }));
    }
    Ok((cfg, out))
}

/// One network whose every variable is the mean of the members' (a uniform **model soup**,
/// Wortsman et al. 2022): the model directories `paths` (two or more, as `open_members`
/// checks them, `[act]` free, and with the same variables of the same shapes), the first one's
/// config, so it flies with the first member's `[act]`. Each
/// value is the members' sum in their order in `f64`, divided by their number, rounded once
/// to `f32`; so the average of copies of one model is that model, bit for bit. The batch
/// norms' running statistics are averaged as the weights are. Deployed, it costs one
/// network's pass, where an ensemble costs one per member; it is a network, so it fine-tunes,
/// exports and runs on libtorch as any other. Averaging helps only for networks near each
/// other (fine-tuned from one start): members trained apart average to nonsense.
pub fn average(paths: &[PathBuf]) -> Result<(TrainConfig, Vec<Buffer>)> {
    let opened = open_members(paths, "an average", true)?;
    let (cfg, first) = &opened[0];
    let mut sums: Vec<Vec<f64>> = first.iter().map(|b| b.data.iter().map(|&v| f64::from(v)).collect()).collect();
    for (path, (_, vars)) in paths.iter().zip(&opened).skip(1) {
        let mismatch = |detail: String| {
            LearnError::config(
                "members",
                format!("{} has other variables than {}: {detail}", path.display(), paths[0].display()),
            )
        };
        if vars.len() != first.len() {
            return Err(mismatch(format!("{} variables against {}", vars.len(), first.len())));
        }
        for ((sum, want), b) in sums.iter_mut().zip(first).zip(vars) {
            if b.name != want.name || b.shape != want.shape {
                return Err(mismatch(format!(
                    "`{}` of shape {:?} where `{}` of shape {:?} is",
                    b.name, b.shape, want.name, want.shape
                )));
            }
            sum.iter_mut().zip(&b.data).for_each(|(s, &v)| *s += f64::from(v));
        }
    }
    let n = paths.len() as f64;
    let vars = (first.iter().zip(sums))
        .map(|(b, sum)| Buffer { data: sum.into_iter().map(|s| (s / n) as f32).collect(), ..b.clone() })
        .collect();
    Ok((cfg.clone(), vars))
}

/// Writes [`AVERAGE_FILE`] into the model directory `dir` (which exists) of an average of
/// `members`, each named by its path from `dir` (`../…`), so that the file says where the members
/// are whatever the working directory; a member on no common root with `dir` keeps its
/// absolute path.
pub fn save_average_members(dir: &Path, members: &[PathBuf]) -> Result<()> {
    let here = std::fs::canonicalize(dir).map_err(LearnError::io(dir))?;
    let mut list = Vec::with_capacity(members.len());
    for m in members {
        let there = std::fs::canonicalize(model_dir(m)).map_err(LearnError::io(m))?;
        list.push(toml::Value::String(relative_path(&here, &there).display().to_string()));
    }
    let table = toml::Table::from_iter([("members".to_string(), toml::Value::Array(list))]);
    let body = toml::to_string(&table).map_err(|e| LearnError::config("members", e.to_string()))?;
    let text = format!(
        "# One network, the mean of these models' weights (`firefront ensemble --average`); config.toml is the first's.\n{body}"
    );
    crate::atomic::write_atomic(&dir.join(AVERAGE_FILE), text.as_bytes())
}

/// The path from the directory `from` to `to`, both absolute and canonical: `..` for each of
/// `from`'s components past their common prefix, then the rest of `to`.
fn relative_path(from: &Path, to: &Path) -> PathBuf {
    let (a, b): (Vec<_>, Vec<_>) = (from.components().collect(), to.components().collect());
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return to.to_path_buf();
    }
    let mut rel: PathBuf = a[common..].iter().map(|_| std::path::Component::ParentDir).collect();
    rel.extend(&b[common..]);
    if rel.as_os_str().is_empty() { PathBuf::from(".") } else { rel }
}

/// The members an average's model directory `dir` names ([`AVERAGE_FILE`], paths from `dir`);
/// `None` for a
/// model that is not an average; `Err` for a file that does not say.
pub fn average_members(dir: &Path) -> Result<Option<Vec<String>>> {
    let file = dir.join(AVERAGE_FILE);
    let Ok(text) = std::fs::read_to_string(&file) else { return Ok(None) };
    let bad = || LearnError::corrupt(&file, "expected `members = [\"DIR\", …]` (two or more)");
    let t: toml::Table = toml::from_str(&text).map_err(|_| bad())?;
    let members = t.get("members").and_then(|m| m.as_array()).ok_or_else(bad)?;
    let names: Option<Vec<String>> = members.iter().map(|m| m.as_str().map(str::to_string)).collect();
    names.filter(|n| n.len() >= 2).map(Some).ok_or_else(bad)
}

/// Whether the model directory at `path` serves a team of `agents` UAVs; `Err` says why not
/// (INDI and JOINT models serve only the team they were trained with).
pub fn model_serves(path: &Path, agents: usize) -> Result<()> {
    let cfg = TrainConfig::load(&model_dir(path).join(CONFIG_FILE))?;
    cfg.method.check_serves(cfg.env.uav.agents, agents)
}

/// `Err` when a model of `trained` (`name` in the message) whose vector input holds pose or
/// forest-centre features (`network.pose_input`, `network.centre_input`: positions over the
/// grid's height and width) would run on a grid of another size: its features would be off.
pub fn check_grid(trained: &TrainConfig, env: &firefront_sim::EnvConfig, name: &str) -> Result<()> {
    let (t, e) = (&trained.env.fire, &env.fire);
    let poses = trained.network.pose_input || trained.network.centre_input;
    if poses && (t.height, t.width) != (e.height, e.width) {
        return Err(LearnError::config(
            "fire.height",
            format!(
                "{name} was trained on a {}×{} grid and reads positions relative to it, not a {}×{} one",
                t.height, t.width, e.height, e.width
            ),
        ));
    }
    Ok(())
}

/// The environment a model of `trained` deploys in: `scenario` (the paper preset, a config
/// file, keyword arguments) with the model's UAV type and observation config, and its belief
/// rule where it has one (`act.belief`). The team is
/// `scenario`'s when `agents_given`, else a team model's own trained team (the natural
/// default), else `scenario`'s. `Err` when `scenario` asks for another UAV type (`kind_given`),
/// a team the model does not serve, or another grid where the model reads positions ([`check_grid`]).
pub fn deployment_env(
    trained: &TrainConfig,
    mut scenario: firefront_sim::EnvConfig,
    kind_given: bool,
    agents_given: bool,
) -> Result<firefront_sim::EnvConfig> {
    let t = &trained.env;
    if kind_given && scenario.uav.kind != t.uav.kind {
        return Err(LearnError::config(
            "uav.kind",
            format!("the model was trained for {} UAVs, not {}", t.uav.kind, scenario.uav.kind),
        ));
    }
    if !agents_given && t.uav.agents > 1 {
        scenario.uav.agents = t.uav.agents;
    }
    trained.method.check_serves(t.uav.agents, scenario.uav.agents)?;
    check_grid(trained, &scenario, "the model")?;
    scenario.uav.kind = t.uav.kind;
    scenario.observation = t.observation.clone();
    if let Some(rule) = trained.act.belief {
        scenario.sensor.belief = rule;
    }
    scenario.validate().map_err(LearnError::from_env)?;
    Ok(scenario)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_climb_to_the_common_prefix() {
        let rel = |a: &str, b: &str| relative_path(Path::new(a), Path::new(b));
        assert_eq!(rel("/r/models/soup", "/r/models/distilled"), PathBuf::from("../distilled"));
        assert_eq!(
            rel("/r/models/soup", "/r/checkpoints/x/best-model"),
            PathBuf::from("../../checkpoints/x/best-model")
        );
        assert_eq!(rel("/r/models/soup", "/r/models/soup"), PathBuf::from("."));
        assert_eq!(rel("/r/a", "/r/a/b"), PathBuf::from("b"));
    }

    fn vars(names: &[&str]) -> Vec<Buffer> {
        names.iter().map(|n| Buffer { name: n.to_string(), shape: vec![1], data: vec![0.0] }).collect()
    }

    #[test]
    fn members_are_counted_from_the_prefixes() {
        assert_eq!(members(&vars(&["conv0.weight", "agent1.out.bias"])), Ok(1));
        assert_eq!(members(&vars(&["member0.conv0.weight", "member1.conv0.weight"])), Ok(2));
        assert!(members(&vars(&["member0.conv0.weight", "conv0.weight"])).unwrap_err().contains("some are not"));
        assert!(members(&vars(&["member0.a", "member2.a"])).unwrap_err().contains("member 1 of 3"));
        let v = vars(&["member1.agent0.a", "member1.agent1.b", "member0.agent1.c"]);
        assert_eq!(network_vars(&v, 1, 2, 1, 2).iter().map(|b| b.name.as_str()).collect::<Vec<_>>(), ["b"]);
    }
}
