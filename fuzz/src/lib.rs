//! Helpers shared by the `cargo fuzz` targets of `fuzz_targets/` (docs/fuzzing.md): a
//! per-process scratch directory the targets write their inputs into (the loaders read files),
//! the input layouts that turn one fuzz input into several files, the replay memories of a run
//! as the learner builds them, a small episode for a loaded model, and a protocol-buffer walker
//! for the ONNX writer's output.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use firefront_learn::method::Replays;
use firefront_learn::method::state::StateShape;
use firefront_learn::replay::ReplayMemory;
use firefront_learn::{NativeModel, NativePolicy, TrainConfig};
use firefront_sim::{Env, Observations, Policy};

/// The model directory's files.
pub const CONFIG_FILE: &str = "config.toml";
/// The model directory's weights.
pub const MODEL_FILE: &str = "model.safetensors";

/// The files of a checkpoint, by the index an input's entry names them with
/// ([`checkpoint_files`]).
pub const CHECKPOINT_FILES: [&str; 5] =
    ["state.json", "online.safetensors", "target.safetensors", "adam.safetensors", "replay.bin"];

/// This process's scratch directory for `target` (created once, under the system's temporary
/// directory, named by the process id so that parallel fuzzers (`-fork`, `-jobs`) do not share it).
pub fn scratch(target: &str) -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("firefront-fuzz-{target}-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("the scratch directory");
        d
    })
}

/// Replaces the files of `dir` by `files` (the directory is created; files not named are removed).
pub fn write_dir(dir: &Path, files: &[(&str, &[u8])]) {
    if dir.exists() {
        std::fs::remove_dir_all(dir).expect("clear the scratch directory");
    }
    std::fs::create_dir_all(dir).expect("the scratch directory");
    for (name, bytes) in files {
        std::fs::write(dir.join(name), bytes).expect("write a scratch file");
    }
}

/// A model directory's input: a little-endian `u32` length `n`, then `n` bytes of
/// `config.toml`, then `model.safetensors` (the rest). `n` is capped at what is there; an input
/// shorter than 4 bytes has neither file.
pub fn split_model(data: &[u8]) -> Option<(&[u8], &[u8])> {
    let (len, rest) = data.split_first_chunk::<4>()?;
    let n = (u32::from_le_bytes(*len) as usize).min(rest.len());
    Some(rest.split_at(n))
}

/// The model directory of a `model`-style input ([`split_model`]) written into `target`'s
/// scratch directory, and the model if `NativeModel::load` accepts it (the `model` and `onnx`
/// targets' start).
pub fn load_model(target: &str, data: &[u8]) -> Option<(PathBuf, NativeModel)> {
    let (config, weights) = split_model(data)?;
    let dir = scratch(target).join("m");
    write_dir(&dir, &[(CONFIG_FILE, config), (MODEL_FILE, weights)]);
    let model = NativeModel::load(&dir).ok()?;
    Some((dir, model))
}

/// A checkpoint's input: a flags byte, then entries of one byte (the file, an index into
/// [`CHECKPOINT_FILES`] modulo 5), a little-endian `u32` length and that many bytes (capped at
/// what is there). A file named twice keeps its last entry. Flags: bit 0, rewrite
/// `state.json`'s recorded CRC-32Cs to match the files (so that mutations reach the parsers
/// behind the CRC check); bit 1, the light checkpoint (`checkpoint-light/`) instead of the full one.
pub fn checkpoint_files(data: &[u8]) -> (u8, Vec<(&'static str, Vec<u8>)>) {
    let Some((&flags, mut rest)) = data.split_first() else { return (0, Vec::new()) };
    let mut files: Vec<(&'static str, Vec<u8>)> = Vec::new();
    while let Some((&which, after)) = rest.split_first() {
        let Some((len, after)) = after.split_first_chunk::<4>() else { break };
        let n = (u32::from_le_bytes(*len) as usize).min(after.len());
        let name = CHECKPOINT_FILES[which as usize % CHECKPOINT_FILES.len()];
        files.retain(|(f, _)| *f != name);
        files.push((name, after[..n].to_vec()));
        rest = &after[n..];
    }
    if flags & 1 == 1 {
        fix_crcs(&mut files);
    }
    (flags, files)
}

/// Rewrites `state.json`'s CRCs to match the other files, when it is a JSON object with `files`.
fn fix_crcs(files: &mut [(&'static str, Vec<u8>)]) {
    let Some(i) = files.iter().position(|(f, _)| *f == "state.json") else { return };
    let Ok(mut v) = serde_json::from_slice::<serde_json::Value>(&files[i].1) else { return };
    let Some(recorded) = v.get_mut("files").and_then(|f| f.as_object_mut()) else { return };
    for (name, crc) in recorded.iter_mut() {
        if let Some((_, bytes)) = files.iter().find(|(f, _)| f == name) {
            *crc = crc32c::crc32c(bytes).into();
        }
    }
    files[i].1 = serde_json::to_vec(&v).expect("a JSON value serialises");
}

/// The replay memory of learner unit `unit` for team size `agents` of a run of `cfg`, as
/// `Learner::new` builds it, keeping what `cfg.env` needs (per-UAV maps, believed poses,
/// presence) as `Worlds::prepare` does for a run without scenarios. `None` where the memory
/// would be large (the fuzzer looks for panics, not for big allocations the config asks for).
pub fn replay_memory(cfg: &TrainConfig, unit: usize, agents: usize) -> Option<ReplayMemory> {
    let mut env = cfg.env.clone();
    env.uav.agents = agents;
    let cells = env.fire.width.saturating_mul(env.fire.height);
    if cfg.replay.capacity > 4096 || cells > 1 << 16 || agents > 8 {
        return None;
    }
    let memory = ReplayMemory::new(&env, cfg.replay.capacity, cfg.replay.keyframe_every);
    let mut memory = match cfg.method.parts().replays {
        Replays::Team => memory,
        Replays::PerUav => memory.with_view(unit),
        Replays::TeamWithState => memory.with_state(StateShape { agents, ..StateShape::of_run(cfg) }),
    };
    let e = &cfg.env;
    if !e.comm.is_full() {
        memory.keep_own_maps();
    }
    if !e.localisation.is_exact() {
        memory.keep_believed_poses();
    }
    if firefront_sim::roster::Roster::changes(&e.start, e.uav.loss_rate, e.uav.agents) {
        memory.keep_presence();
    }
    Some(memory)
}

/// A few steps of an episode of `model`'s own environment (its trained team, short), acted by
/// the model on the native network; skipped for large networks or grids. Panics where the
/// model fits the environment but cannot act in it.
pub fn act_briefly(model: NativeModel) {
    let cfg = model.config();
    let mut env_cfg = cfg.env.clone();
    let cells = env_cfg.fire.width.saturating_mul(env_cfg.fire.height);
    if model.arch().n_params > 200_000 || cells > 1 << 16 || env_cfg.observation.size > 64 {
        return;
    }
    env_cfg.episode.length = env_cfg.episode.length.min(3);
    env_cfg.episode.pre_burn_steps = env_cfg.episode.pre_burn_steps.min(5);
    let Ok(mut env) = Env::new(env_cfg) else { return };
    let mut policy = NativePolicy::new(Arc::new(model));
    env.reset(1);
    if policy.reset(&env).is_err() {
        return;
    }
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    let mut actions = vec![0; env.agents()];
    while !env.is_over() {
        env.observe(&mut obs).expect("the model's own environment renders");
        policy.act(&env, Some(&obs), &mut actions);
        let n = env.n_actions();
        assert!(actions.iter().all(|&a| a < n), "an action out of range: {actions:?} of {n}");
        env.step(&actions).expect("the model's actions are valid");
    }
}

/// A protocol-buffer field as the walker sees it.
pub enum Field<'a> {
    /// Wire type 0.
    Varint(u64),
    /// Wire type 2.
    Bytes(&'a [u8]),
    /// Wire types 1 and 5.
    Fixed,
}

/// The fields of one protocol-buffer message, in order, or why the bytes are not one.
pub fn fields(mut b: &[u8]) -> Result<Vec<(u32, Field<'_>)>, String> {
    fn varint(b: &mut &[u8]) -> Result<u64, String> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let (&byte, rest) = b.split_first().ok_or("varint truncated")?;
            *b = rest;
            v |= u64::from(byte & 0x7f) << shift;
            if byte & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err("varint longer than 10 bytes".into())
    }
    let mut out = Vec::new();
    while !b.is_empty() {
        let key = varint(&mut b)?;
        let (field, wire) = ((key >> 3) as u32, key & 7);
        if field == 0 {
            return Err("field number 0".into());
        }
        let f = match wire {
            0 => Field::Varint(varint(&mut b)?),
            2 => {
                let n = varint(&mut b)? as usize;
                if n > b.len() {
                    return Err(format!("field {field}: {n} bytes, {} left", b.len()));
                }
                let (v, rest) = b.split_at(n);
                b = rest;
                Field::Bytes(v)
            }
            1 | 5 => {
                let n = if wire == 1 { 8 } else { 4 };
                b = b.get(n..).ok_or("fixed field truncated")?;
                Field::Fixed
            }
            w => return Err(format!("field {field}: wire type {w}")),
        };
        out.push((field, f));
    }
    Ok(out)
}

/// The sub-messages of `msg` in field `field`.
pub fn messages<'a>(msg: &[(u32, Field<'a>)], field: u32) -> Vec<&'a [u8]> {
    msg.iter()
        .filter_map(|(f, v)| match v {
            Field::Bytes(b) if *f == field => Some(*b),
            _ => None,
        })
        .collect()
}

/// Checks an ONNX file as the project writes it (`firefront_learn::onnx`): a well-formed
/// ModelProto with IR version, one graph (field 7) whose nodes (1), initializers (5), inputs
/// (11) and outputs (12) are well-formed messages; each node has an op type (4) and an output
/// (2); each initializer's raw data (9) is its dims' product (1) times its element size
/// (float32 or int64, data type 2); every node input is a graph input, an initializer or an
/// earlier node's output; the graph's output `q_values` is computed. Returns the node count.
pub fn check_onnx(bytes: &[u8]) -> Result<usize, String> {
    let model = fields(bytes)?;
    if !model.iter().any(|(f, v)| *f == 1 && matches!(v, Field::Varint(8))) {
        return Err("no IR version 8".into());
    }
    let graphs = messages(&model, 7);
    let [graph] = graphs.as_slice() else { return Err(format!("{} graphs", graphs.len())) };
    let graph = fields(graph)?;
    let text = |b: &[u8]| String::from_utf8(b.to_vec()).map_err(|_| "a name not UTF-8".to_string());
    let mut known: Vec<String> = Vec::new();
    for vi in messages(&graph, 11) {
        let vi = fields(vi)?;
        known.extend(messages(&vi, 1).into_iter().map(text).collect::<Result<Vec<_>, _>>()?);
    }
    for init in messages(&graph, 5) {
        let t = fields(init)?;
        let dims: Vec<u64> = t
            .iter()
            .filter_map(|(f, v)| match v {
                Field::Varint(d) if *f == 1 => Some(*d),
                _ => None,
            })
            .collect();
        let dtype = t.iter().find_map(|(f, v)| match v {
            Field::Varint(d) if *f == 2 => Some(*d),
            _ => None,
        });
        let size = match dtype {
            Some(1) => 4,
            Some(7) => 8,
            d => return Err(format!("initializer data type {d:?}")),
        };
        let raw = messages(&t, 9);
        let elements = dims.iter().try_fold(1u64, |a, &d| a.checked_mul(d)).ok_or("dims overflow")?;
        if raw.len() != 1 || raw[0].len() as u64 != elements * size {
            return Err(format!(
                "initializer of dims {dims:?}: {:?} raw bytes",
                raw.iter().map(|r| r.len()).collect::<Vec<_>>()
            ));
        }
        known.extend(messages(&t, 8).into_iter().map(text).collect::<Result<Vec<_>, _>>()?);
    }
    let nodes = messages(&graph, 1);
    for node in &nodes {
        let n = fields(node)?;
        if messages(&n, 4).is_empty() || messages(&n, 2).is_empty() {
            return Err("a node without op type or output".into());
        }
        for input in messages(&n, 1) {
            let input = text(input)?;
            if !known.contains(&input) {
                return Err(format!("node input `{input}` is computed nowhere before"));
            }
        }
        for attr in messages(&n, 5) {
            fields(attr)?;
        }
        known.extend(messages(&n, 2).into_iter().map(text).collect::<Result<Vec<_>, _>>()?);
    }
    for out in messages(&graph, 12) {
        let o = fields(out)?;
        for name in messages(&o, 1) {
            let name = text(name)?;
            if !known.contains(&name) {
                return Err(format!("graph output `{name}` is computed nowhere"));
            }
        }
    }
    Ok(nodes.len())
}
