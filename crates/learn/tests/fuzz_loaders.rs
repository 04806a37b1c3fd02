//! Fuzzing of the loaders that read files a user can hand over (issue 10, item 6): the training
//! config ([`TrainConfig::from_toml_str`]), the model directory (`NativeModel::load`, the one
//! deployment path, and the libtorch loader of the parity tests, which must agree with it on
//! what they accept; `config.toml` + `model.safetensors`) and the checkpoint ([`checkpoint::read_state`], [`checkpoint::config_of`]
//! and [`checkpoint::load`], `state.json` + safetensors + `replay.bin`). docs/fuzzing.md says how
//! to run them, what they found and what was fixed.
//!
//! Each target is a time-bounded mutation fuzzer (no coverage instrumentation: libtorch-linked
//! code under `cargo fuzz` sanitizers is fragile; see docs/fuzzing.md): it starts from the seed
//! corpus in `tests/fuzz-corpus/<target>/` plus freshly generated valid files, mutates them
//! (bytes, and structure-aware: TOML tokens and keys, JSON values, safetensors headers, replay
//! headers; checkpoint inputs get their CRCs rewritten most of the time so that the inner parsers
//! are reached), and keeps every input that gives a new *outcome* (an error class such as
//! `Config(dqn.gamma)` or `Corrupt(replay layout)`) as a new seed — the distinct outcomes are
//! the coverage proxy reported. A successful load is then used (round trip, forward pass, a
//! short training episode), so a checkpoint that loads but cannot be trained on is found too.
//!
//! A finding is a panic (caught, the run goes on and fails at the end), an abort, an allocation
//! over [`ALLOC_LIMIT`] (this binary's allocator aborts; libtorch's allocations are bounded
//! through `RLIMIT_AS`) or an input running over [`HANG_SECS`]; the input is in
//! `target/fuzz-artifacts/<target>/` (the one running when the process died is `current/`).
//!
//! `FIREFRONT_FUZZ_SECS` (default 8) is the time per target; `cargo test` runs them briefly,
//! a long run is `FIREFRONT_FUZZ_SECS=600 cargo test --release -p firefront-learn --test
//! fuzz_loaders -- TARGET`. `FIREFRONT_FUZZ_REPLAY=DIR` runs one saved input instead.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Once};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use common::torch_policy::load_model;
use firefront_learn::config::TrainConfig;
use firefront_learn::dqn::Learner;
use firefront_learn::model::{CONFIG_FILE, MODEL_FILE, save as save_model};
use firefront_learn::net::torch::QNetwork;
use firefront_learn::train::checkpoint;
use firefront_learn::{LearnError, presets};
use firefront_sim::{Env, Observations, UavKind};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Tensor};

/// Largest single allocation of Rust code in this binary; any larger one is a finding.
const ALLOC_LIMIT: usize = 1 << 30;
/// Address space granted to the process beyond what it has mapped at start (bounds libtorch).
const EXTRA_ADDRESS_SPACE: u64 = 6 << 30;
/// An input running longer than this is a hang.
const HANG_SECS: u64 = 60;

struct Limited;

unsafe impl GlobalAlloc for Limited {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > ALLOC_LIMIT {
            too_big(layout.size());
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > ALLOC_LIMIT {
            too_big(layout.size());
        }
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > ALLOC_LIMIT {
            too_big(new_size);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Limited = Limited;

/// Reports a huge allocation without allocating, and aborts (the input is in `current/`).
fn too_big(size: usize) -> ! {
    let mut msg = *b"fuzz finding: allocation of 0x0000000000000000 bytes (over the limit); the input is in target/fuzz-artifacts/*/current/\n";
    for k in 0..16 {
        msg[31 + k] = b"0123456789abcdef"[(size >> (60 - 4 * k)) & 15];
    }
    unsafe { libc::write(2, msg.as_ptr().cast(), msg.len()) };
    std::process::abort()
}

/// One libtorch thread for the calling thread; once per process, bounds the address space (so
/// that a huge libtorch allocation fails instead of swapping) and starts the hang watchdog.
fn setup() {
    // libtorch's OpenMP thread count is per calling thread: one, or its spinning barriers
    // starve on a loaded machine and look like hangs.
    tch::set_num_threads(1);
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            let msg = info.payload().downcast_ref::<String>().cloned().or_else(|| info.payload().downcast_ref::<&str>().map(|s| s.to_string()));
            let at = info.location().map(|l| format!("{}:{}", l.file(), l.line())).unwrap_or_default();
            let msg = format!("{} (at {at})", msg.unwrap_or_default());
            // Outside an attempt (the harness or a mutator) a panic fails the test: say why.
            if !IN_ATTEMPT.with(|a| a.get()) {
                eprintln!("panic outside a fuzz input: {msg}");
            }
            LAST_PANIC.with(|p| *p.borrow_mut() = Some(msg));
        }));
        let mapped = std::fs::read_to_string("/proc/self/status")
            .ok()
            .and_then(|s| s.lines().find(|l| l.starts_with("VmSize:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok()))
            .map(|kb| kb * 1024);
        if let Some(mapped) = mapped {
            let lim = libc::rlimit { rlim_cur: mapped + EXTRA_ADDRESS_SPACE, rlim_max: libc::RLIM_INFINITY };
            unsafe { libc::setrlimit(libc::RLIMIT_AS, &lim) };
        }
        std::thread::spawn(|| {
            loop {
                std::thread::sleep(Duration::from_secs(1));
                let now = now_secs();
                for w in WATCH.lock().unwrap_or_else(|e| e.into_inner()).iter() {
                    let started = w.1.load(Ordering::Relaxed);
                    if started != 0 && now > started + HANG_SECS {
                        eprintln!("fuzz finding: target `{}` ran one input for over {HANG_SECS} s (hang); the input is in target/fuzz-artifacts/{}/current/", w.0, w.0);
                        std::process::abort();
                    }
                }
            }
        });
    });
}

thread_local! {
    /// The message and place of this thread's last panic (the hook keeps it instead of printing).
    static LAST_PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
    /// Whether this thread is running a target on an input (its panics are findings, kept).
    static IN_ATTEMPT: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

type Watch = (&'static str, Arc<AtomicU64>);
static WATCH: Mutex<Vec<Watch>> = Mutex::new(Vec::new());

fn now_secs() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

/// One input: file name → bytes (a model directory or checkpoint has several files).
type Input = BTreeMap<String, Vec<u8>>;

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn artifacts(target: &str) -> PathBuf {
    crate_dir().join("../../target/fuzz-artifacts").join(target)
}

fn write_input(dir: &Path, input: &Input) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    for (name, bytes) in input {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

fn read_input(dir: &Path) -> Input {
    let mut input = Input::new();
    if dir.is_file() {
        input.insert(dir.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(dir).unwrap());
        return input;
    }
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_file() {
            input.insert(p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap());
        }
    }
    input
}

/// The seed corpus of `target`: every sub-directory (or file) of `tests/fuzz-corpus/<target>/`.
fn corpus(target: &str) -> Vec<Input> {
    let dir = crate_dir().join("tests/fuzz-corpus").join(target);
    let mut paths: Vec<PathBuf> =
        std::fs::read_dir(&dir).map(|d| d.map(|e| e.unwrap().path()).collect()).unwrap_or_default();
    paths.sort();
    paths.iter().map(|p| read_input(p)).filter(|i| !i.is_empty()).collect()
}

/// A tiny but complete setup: 8-pixel observation, tiny network, 40-step episodes, replay of 64.
fn tiny() -> TrainConfig {
    let mut c = presets::tiny(UavKind::FixedWing);
    c.seed = 7;
    c.network.centre_input = true;
    c.dqn.n_step = 3;
    c.replay.capacity = 64;
    c.replay.keyframe_every = 8;
    c.train.threads = 1;
    c.validate().unwrap();
    c
}

// ---------------------------------------------------------------------------------------------
// Mutations.

/// Values that tend to break parsers and size computations.
const INTERESTING_NUMBERS: &[&str] = &[
    "0",
    "1",
    "-1",
    "2",
    "3",
    "7",
    "8",
    "15",
    "16",
    "255",
    "256",
    "1024",
    "65536",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
    "1e308",
    "1e400",
    "-0.0",
    "0.5",
    "1.0000001",
    "nan",
    "inf",
    "-inf",
    "100000000",
    "99999999999",
    "1e-320",
];
const TOML_TOKENS: &[&str] = &[
    "[",
    "]",
    "[[",
    "]]",
    "=",
    "\"",
    "'",
    "'''",
    "\"\"\"",
    ",",
    ".",
    "{",
    "}",
    "#",
    "\n",
    "\\u",
    "\\",
    "true",
    "false",
    "[env]",
    "[env.fire]",
    "[env.uav]",
    "[env.observation]",
    "[env.episode]",
    "[network]",
    "[dqn]",
    "[train]",
    "[replay]",
    "[exploration]",
    "[act]",
    "method = \"msta\"",
    "method = \"vdn\"",
    "kind = \"multi-copter\"",
    "scales = []",
    "scales = [1, 0]",
    "conv_channels = []",
    "size = 0",
    "= []",
    "= {}",
    "= [[]]",
    "1979-05-27T07:32:00Z",
];

fn pick<'a, T>(rng: &mut ChaCha8Rng, xs: &'a [T]) -> &'a T {
    &xs[rng.random_range(0..xs.len())]
}

/// Byte-level mutations (libFuzzer's usual ones).
fn mutate_bytes(rng: &mut ChaCha8Rng, b: &mut Vec<u8>, pool: &[Vec<u8>]) {
    let n = b.len();
    match rng.random_range(0..10) {
        0 if n > 0 => {
            let i = rng.random_range(0..n);
            b[i] ^= 1 << rng.random_range(0..8);
        }
        1 if n > 0 => {
            let i = rng.random_range(0..n);
            b[i] = *pick(rng, &[0u8, 0xff, 0x7f, 0x80, b'0', b'9', b'"', b'\n', b'{', b'[']);
        }
        2 if n > 0 => {
            let i = rng.random_range(0..n);
            let k = rng.random_range(1..=(n - i).min(64));
            b.drain(i..i + k);
        }
        3 => {
            let i = rng.random_range(0..=n);
            let k = rng.random_range(1..=16);
            let ins: Vec<u8> = (0..k).map(|_| rng.random()).collect();
            b.splice(i..i, ins);
        }
        4 if n >= 8 => {
            // An interesting little-endian integer at a random (often aligned) offset.
            let i = if rng.random_bool(0.5) { rng.random_range(0..n / 8) * 8 } else { rng.random_range(0..=n - 8) };
            let v: u64 =
                *pick(rng, &[0, 1, u64::MAX, u64::MAX / 2, 1 << 32, 1 << 40, 1 << 62, 0x8000_0000, 255, 65_535]);
            b[i..i + 8].copy_from_slice(&v.to_le_bytes());
        }
        5 if n > 0 => b.truncate(rng.random_range(0..n)),
        6 if n > 0 => {
            // Duplicate a chunk.
            let i = rng.random_range(0..n);
            let k = rng.random_range(1..=(n - i).min(256));
            let chunk = b[i..i + k].to_vec();
            let j = rng.random_range(0..=n);
            b.splice(j..j, chunk);
        }
        7 if !pool.is_empty() => {
            // Splice with another input's bytes.
            let other = pick(rng, pool);
            if !other.is_empty() {
                let i = rng.random_range(0..other.len());
                let k = rng.random_range(1..=(other.len() - i).min(512));
                let j = rng.random_range(0..=n);
                b.splice(j..j, other[i..i + k].iter().copied());
            }
        }
        8 if n > 0 => {
            let i = rng.random_range(0..n);
            let k = rng.random_range(1..=(n - i).min(8));
            for x in &mut b[i..i + k] {
                *x = rng.random();
            }
        }
        _ => b.extend((0..rng.random_range(1..64)).map(|_| rng.random::<u8>())),
    }
}

/// Mutations of TOML text: numbers, tokens, keys of the config, lines; sometimes raw bytes.
fn mutate_toml(rng: &mut ChaCha8Rng, text: &mut Vec<u8>, keys: &[String], pool: &[Vec<u8>]) {
    let s = String::from_utf8_lossy(text).into_owned();
    let mut lines: Vec<String> = s.lines().map(str::to_string).collect();
    match rng.random_range(0..8) {
        0 | 1 if !lines.is_empty() => {
            // Replace a line's value by an interesting one.
            let i = rng.random_range(0..lines.len());
            if let Some(eq) = lines[i].find('=') {
                let v = pick(rng, INTERESTING_NUMBERS).to_string();
                let v = match rng.random_range(0..4) {
                    0 => format!("[{v}, {v}]"),
                    1 => format!("\"{v}\""),
                    _ => v,
                };
                lines[i] = format!("{}= {v}", &lines[i][..eq]);
            }
        }
        2 => {
            // A key of the config, with an interesting value, somewhere.
            let k = pick(rng, keys);
            let i = rng.random_range(0..=lines.len());
            lines.insert(i, format!("{k} = {}", pick(rng, INTERESTING_NUMBERS)));
        }
        3 if !lines.is_empty() => {
            let i = rng.random_range(0..lines.len());
            lines.remove(i);
        }
        4 if !lines.is_empty() => {
            let (i, j) = (rng.random_range(0..lines.len()), rng.random_range(0..lines.len()));
            let l = lines[i].clone();
            lines.insert(j, l);
        }
        5 => {
            let i = rng.random_range(0..=lines.len());
            lines.insert(i, pick(rng, TOML_TOKENS).to_string());
        }
        _ => {
            mutate_bytes(rng, text, pool);
            return;
        }
    }
    *text = (lines.join("\n") + "\n").into_bytes();
}

/// Every dotted key of a serialised config (`dqn.gamma`, `env.fire.kappa`, …) and bare keys.
fn config_keys(cfg: &TrainConfig) -> Vec<String> {
    fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            if let toml::Value::Table(sub) = v {
                walk(&key, sub, out);
            } else {
                out.push(key);
                out.push(k.clone());
            }
        }
    }
    let mut out = Vec::new();
    walk("", &toml::from_str::<toml::Table>(&cfg.to_toml()).unwrap(), &mut out);
    out
}

/// Replaces a random leaf of a JSON value: numbers and strings by interesting ones.
fn mutate_json_value(rng: &mut ChaCha8Rng, v: &mut serde_json::Value, toml_keys: &[String]) {
    use serde_json::Value;
    match v {
        Value::Object(m) if !m.is_empty() && rng.random_range(0..8) != 0 => {
            let k = m.keys().nth(rng.random_range(0..m.len())).unwrap().clone();
            if rng.random_range(0..12) == 0 {
                m.remove(&k);
            } else {
                mutate_json_value(rng, m.get_mut(&k).unwrap(), toml_keys);
            }
        }
        Value::Array(a) if !a.is_empty() && rng.random_range(0..8) != 0 => {
            let i = rng.random_range(0..a.len());
            mutate_json_value(rng, &mut a[i], toml_keys);
        }
        Value::String(s) if rng.random_bool(0.7) => {
            let mut b = s.clone().into_bytes();
            if s.contains('\n') {
                mutate_toml(rng, &mut b, toml_keys, &[]);
            } else {
                match rng.random_range(0..4) {
                    0 => {
                        b = pick(
                            rng,
                            &["", "é", "aé", "zz", "0", "-1", "340282366920938463463374607431768211456", "ffé0"],
                        )
                        .as_bytes()
                        .to_vec()
                    }
                    1 => {
                        let i = rng.random_range(0..=b.len());
                        b.splice(i..i, pick(rng, &["é", "€", "0", "g", "😀"]).bytes());
                    }
                    _ => mutate_bytes(rng, &mut b, &[]),
                }
            }
            *s = String::from_utf8_lossy(&b).into_owned();
        }
        _ => {
            *v = match rng.random_range(0..9) {
                0 => Value::Null,
                1 => Value::Bool(rng.random()),
                2 => Value::from(-1),
                3 => Value::from(u64::MAX),
                4 => Value::from(i64::MIN),
                5 => Value::from(1e300),
                6 => Value::from(rng.random::<u32>()),
                7 => Value::String("x".into()),
                _ => Value::from(0),
            }
        }
    }
}

/// Structure-aware mutation of a safetensors file: its JSON header's dtypes, shapes and
/// offsets, with a consistent length prefix; or raw bytes.
fn mutate_safetensors(rng: &mut ChaCha8Rng, b: &mut Vec<u8>, pool: &[Vec<u8>]) {
    let header =
        (b.len() >= 8).then(|| u64::from_le_bytes(b[..8].try_into().unwrap()) as usize).filter(|&h| h <= b.len() - 8);
    let parsed = header.and_then(|h| serde_json::from_slice::<serde_json::Value>(&b[8..8 + h]).ok().map(|v| (h, v)));
    match (parsed, rng.random_range(0..3)) {
        (Some((h, mut v)), 0 | 1) => {
            if let Some(m) = v.as_object_mut() {
                let names: Vec<String> = m.keys().filter(|k| *k != "__metadata__").cloned().collect();
                if let Some(name) = names.get(rng.random_range(0..names.len().max(1))) {
                    let t = m.get_mut(name).unwrap();
                    if !t.is_object() {
                        mutate_json_value(rng, t, &[]);
                    } else {
                        match rng.random_range(0..5) {
                            0 => {
                                t["dtype"] = pick(
                                    rng,
                                    &[
                                        "F16", "BF16", "F64", "I64", "I32", "U8", "I8", "BOOL", "F8_E4M3", "U64",
                                        "C64", "X",
                                    ],
                                )
                                .to_string()
                                .into()
                            }
                            1 => {
                                let dims = rng.random_range(0..5);
                                t["shape"] = (0..dims)
                                    .map(|_| *pick(rng, &[0u64, 1, 2, 3, 8, 1 << 31, 1 << 62, u64::MAX]))
                                    .collect::<Vec<u64>>()
                                    .into()
                            }
                            2 => {
                                t["data_offsets"] = vec![
                                    *pick(rng, &[0u64, 4, 1 << 40, u64::MAX]),
                                    *pick(rng, &[0u64, 16, 1 << 40, u64::MAX]),
                                ]
                                .into()
                            }
                            3 => {
                                let new = format!("{name}.x");
                                let val = m.remove(name).unwrap();
                                m.insert(if rng.random_bool(0.5) { new } else { pick(rng, &names).clone() + "_" }, val);
                            }
                            _ => mutate_json_value(rng, t, &[]),
                        }
                    }
                }
            }
            let json = serde_json::to_vec(&v).unwrap();
            let mut out = (json.len() as u64).to_le_bytes().to_vec();
            out.extend(json);
            out.extend_from_slice(&b[8 + h..]);
            *b = out;
        }
        _ => mutate_bytes(rng, b, pool),
    }
}

/// Mutations of a replay file: its header's u64 fields, or raw bytes.
fn mutate_replay(rng: &mut ChaCha8Rng, b: &mut Vec<u8>, pool: &[Vec<u8>]) {
    if b.len() >= 72 && rng.random_bool(0.4) {
        let field = rng.random_range(0..8);
        let old = u64::from_le_bytes(b[8 + 8 * field..16 + 8 * field].try_into().unwrap());
        let v = *pick(
            rng,
            &[
                0,
                1,
                old.wrapping_add(1),
                old.wrapping_sub(1),
                old.wrapping_mul(2),
                u64::MAX,
                1 << 40,
                old.wrapping_mul(1000),
            ],
        );
        b[8 + 8 * field..16 + 8 * field].copy_from_slice(&v.to_le_bytes());
    } else {
        mutate_bytes(rng, b, pool)
    }
}

// ---------------------------------------------------------------------------------------------
// The fuzzing loop.

/// The outcome class of a load: `ok`, or the error's kind and its stable part (words with
/// digits, such as CRCs and versions, become `#`).
fn outcome(r: &Result<(), LearnError>) -> String {
    let class = outcome_text(r);
    class.split(' ').map(|w| if w.bytes().any(|b| b.is_ascii_digit()) { "#" } else { w }).collect::<Vec<_>>().join(" ")
}

fn outcome_text(r: &Result<(), LearnError>) -> String {
    match r {
        Ok(()) => "ok".into(),
        Err(LearnError::Config { key, .. }) => format!("Config({key})"),
        Err(LearnError::ConfigParse { why, .. }) => {
            // The parser's message is its last line (after the location and the excerpt).
            let last = why.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").trim();
            format!(
                "ConfigParse({})",
                last.split(['`', '\'', '"']).next().unwrap_or("").chars().take(40).collect::<String>()
            )
        }
        Err(LearnError::Io { path, source }) => format!("Io({}: {:?})", known_name(path), source.kind()),
        Err(LearnError::Corrupt { path, why }) => format!(
            "Corrupt({}: {})",
            known_name(path),
            why.split([':', '(', '`', '{', '['])
                .next()
                .unwrap_or("")
                .split_whitespace()
                .take(5)
                .collect::<Vec<_>>()
                .join(" ")
        ),
        Err(LearnError::Torch(e)) => format!("Torch({})", e.to_string().chars().take(40).collect::<String>()),
        Err(e) => e.to_string().split_whitespace().take(4).collect::<Vec<_>>().join(" "),
    }
}

/// A file's name if it is one the loaders know, else `other` (mutated names in `state.json`
/// would make every name a new outcome).
fn known_name(path: &Path) -> String {
    let name = path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    if CHECKPOINT_FILES.contains(&name.as_str()) || name == CONFIG_FILE || name == MODEL_FILE {
        name
    } else {
        "other".into()
    }
}

/// Completes partial corpus inputs with the files of `full` (a corpus entry holds only the files
/// that make its case, e.g. one `state.json`), so that they follow the current format.
fn complete(partial: Vec<Input>, full: &Input) -> Vec<Input> {
    partial
        .into_iter()
        .map(|mut p| {
            for (name, bytes) in full {
                p.entry(name.clone()).or_insert_with(|| bytes.clone());
            }
            p
        })
        .collect()
}

type Mutate = dyn Fn(&mut ChaCha8Rng, &mut Input, &[Vec<u8>]);
type Run = dyn Fn(&Input) -> Result<(), LearnError>;

/// Fuzzes `run` from `seeds` with `mutate` for FIREFRONT_FUZZ_SECS seconds; prints the stats
/// and fails on any finding.
fn fuzz(target: &'static str, seeds: Vec<Input>, mutate: &Mutate, run: &Run) {
    setup();
    let art = artifacts(target);
    let current = art.join("current");
    let watch = Arc::new(AtomicU64::new(0));
    WATCH.lock().unwrap_or_else(|e| e.into_inner()).push((target, watch.clone()));
    let attempt = |input: &Input| -> Result<String, String> {
        write_input(&current, input);
        watch.store(now_secs(), Ordering::Relaxed);
        IN_ATTEMPT.with(|a| a.set(true));
        let r = catch_unwind(AssertUnwindSafe(|| run(input)));
        IN_ATTEMPT.with(|a| a.set(false));
        watch.store(0, Ordering::Relaxed);
        r.map(|r| outcome(&r)).map_err(|_| LAST_PANIC.with(|p| p.borrow_mut().take()).unwrap_or_default())
    };
    if let Ok(replay) = std::env::var("FIREFRONT_FUZZ_REPLAY") {
        // A partial input (a corpus entry) is completed from the generated seed, pushed last.
        let mut input = read_input(Path::new(&replay));
        let partial = seeds.last().is_some_and(|full| full.keys().any(|k| !input.contains_key(k)));
        if partial {
            input = complete(vec![input], seeds.last().unwrap()).remove(0);
            fix_crcs(&mut input);
        }
        match attempt(&input) {
            Ok(o) => eprintln!("{target}: {replay}: {o}"),
            Err(p) => {
                eprintln!("{target}: {replay} panics: {p}");
                panic!("{target}: {replay} panics: {p}")
            }
        }
        return;
    }
    let secs: f64 = std::env::var("FIREFRONT_FUZZ_SECS").ok().and_then(|s| s.parse().ok()).unwrap_or(8.0);
    let seed: u64 = std::env::var("FIREFRONT_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or_else(now_secs);
    // Printed first, so that a run the harness itself fails on can be repeated.
    eprintln!("fuzz {target}: seed {seed} (FIREFRONT_FUZZ_SEED={seed} repeats it)");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = Instant::now();
    let mut outcomes: BTreeMap<String, u64> = BTreeMap::new();
    let mut findings: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut pool: Vec<Input> = Vec::new();
    let mut execs = 0u64;
    // One input per outcome: the first that gave it.
    let mut firsts: Vec<(String, Input)> = Vec::new();
    let mut record =
        |input: &Input, r: Result<String, String>, pool: &mut Vec<Input>, outcomes: &mut BTreeMap<String, u64>| match r
        {
            Ok(o) => {
                let n = outcomes.entry(o.clone()).or_insert(0);
                if *n == 0 {
                    pool.push(input.clone());
                    firsts.push((o, input.clone()));
                }
                *n += 1;
            }
            Err(p) => {
                let key: String = p.lines().next().unwrap_or("").chars().take(120).collect();
                if !findings.contains_key(&key) {
                    let dir = art.join(format!("panic-{}", findings.len()));
                    write_input(&dir, input);
                    eprintln!("fuzz finding in {target}: panic `{key}`; input saved in {}", dir.display());
                    findings.insert(key, dir);
                }
            }
        };
    // The seeds themselves first (the corpus doubles as regression tests).
    for s in &seeds {
        let r = attempt(s);
        record(s, r, &mut pool, &mut outcomes);
        execs += 1;
    }
    pool.extend(seeds.iter().cloned());
    while start.elapsed().as_secs_f64() < secs {
        let mut input = pick(&mut rng, &pool).clone();
        let others: Vec<Vec<u8>> =
            (0..2).flat_map(|_| pick(&mut rng, &pool).values().cloned().collect::<Vec<_>>()).collect();
        for _ in 0..rng.random_range(1..=4) {
            mutate(&mut rng, &mut input, &others);
        }
        let r = attempt(&input);
        record(&input, r, &mut pool, &mut outcomes);
        execs += 1;
    }
    let _ = std::fs::remove_dir_all(&current);
    let dt = start.elapsed().as_secs_f64();
    eprintln!(
        "fuzz {target}: seed {seed}, {execs} inputs in {dt:.0} s ({:.0}/s), {} distinct outcomes, {} findings; pool {}",
        execs as f64 / dt,
        outcomes.len(),
        findings.len(),
        pool.len()
    );
    for (o, n) in &outcomes {
        eprintln!("  {n:>9}  {o}");
    }
    // FIREFRONT_FUZZ_SAVE_CORPUS=N: keep the inputs of the N rarest outcomes as seeds.
    if let Some(keep) = std::env::var("FIREFRONT_FUZZ_SAVE_CORPUS").ok().and_then(|s| s.parse::<usize>().ok()) {
        firsts.sort_by_key(|(o, _)| outcomes[o]);
        for (o, input) in firsts.iter().take(keep) {
            let crc = input.values().fold(0u32, |c, b| crc32c::crc32c_append(c, b));
            let dir = crate_dir().join("tests/fuzz-corpus").join(target).join(format!("{crc:08x}"));
            write_input(&dir, input);
            eprintln!("corpus: {} ({o})", dir.display());
        }
    }
    assert!(findings.is_empty(), "{target}: {} panicking inputs: {findings:#?}", findings.len());
}

// ---------------------------------------------------------------------------------------------
// (a) The training config.

#[test]
fn fuzz_train_config() {
    setup();
    let keys = config_keys(&tiny());
    let mut seeds = corpus("config");
    for e in std::fs::read_dir(crate_dir().join("../../configs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            seeds.push(Input::from([(CONFIG_FILE.to_string(), std::fs::read(&p).unwrap())]));
        }
    }
    seeds.push(Input::from([(CONFIG_FILE.to_string(), tiny().to_toml().into_bytes())]));
    let mutate = move |rng: &mut ChaCha8Rng, input: &mut Input, pool: &[Vec<u8>]| {
        let text = input.values_mut().next().unwrap();
        mutate_toml(rng, text, &keys, pool);
    };
    fuzz("config", seeds, &mutate, &|input| {
        let bytes = input.values().next().unwrap();
        // TrainConfig::load reads UTF-8 only; invalid bytes are tried in their lossy form.
        let text = String::from_utf8_lossy(bytes);
        let cfg = TrainConfig::from_toml_str(&text, Path::new("fuzz.toml"))?;
        // A valid config survives the round trip that model directories and checkpoints make.
        let back = TrainConfig::from_toml_str(&cfg.to_toml(), Path::new("round-trip.toml"))?;
        assert_eq!(back, cfg, "config round trip");
        Ok(())
    });
}

// ---------------------------------------------------------------------------------------------
// (a′) Scenario files (SPEC §10): parsed, applied over the paper preset, and a few steps of an
// episode of the world they describe, at both ends of their ranges.

#[test]
fn fuzz_scenario() {
    setup();
    let dir = crate_dir().join("../../scenarios");
    let mut seeds = corpus("scenario");
    let mut keys = Vec::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = std::fs::read(&p).unwrap();
            let table: toml::Table = toml::from_str(&String::from_utf8_lossy(&text)).unwrap();
            if let Some(toml::Value::Table(env)) = table.get("env") {
                for (section, v) in env {
                    for k in v.as_table().into_iter().flat_map(|t| t.keys()) {
                        keys.push(format!("{section}.{k}"));
                        keys.push(k.clone());
                    }
                }
            }
            seeds.push(Input::from([("scenario.toml".to_string(), text)]));
        }
    }
    keys.extend(["[env.sensor]", "[env.fire]", "[env.uav]", "[env.start]", "[env.localisation]"].map(String::from));
    let mutate = move |rng: &mut ChaCha8Rng, input: &mut Input, pool: &[Vec<u8>]| {
        let text = input.values_mut().next().unwrap();
        mutate_toml(rng, text, &keys, pool);
    };
    fuzz("scenario", seeds, &mutate, &|input| {
        let text = String::from_utf8_lossy(input.values().next().unwrap());
        let scenario = firefront_sim::scenario::Scenario::parse("fuzz", &text).map_err(LearnError::from_env)?;
        let mut cfg = scenario.apply(&firefront_sim::EnvConfig::default()).map_err(LearnError::from_env)?;
        // Keep an episode cheap: the fuzzer looks for panics, not for long fires.
        cfg.episode.length = cfg.episode.length.min(8);
        cfg.episode.pre_burn_steps = cfg.episode.pre_burn_steps.min(20);
        let mut env = Env::new(cfg).map_err(|e| LearnError::config("scenario", e.to_string()))?;
        let mut obs = Observations::new(env.observation_shape(), env.agents());
        for seed in 0..2 {
            env.reset(seed);
            while !env.is_over() {
                env.observe(&mut obs).map_err(|e| LearnError::config("observe", e.to_string()))?;
                env.step(&vec![0; env.agents()]).map_err(|e| LearnError::config("step", e.to_string()))?;
            }
        }
        Ok(())
    });
}

// ---------------------------------------------------------------------------------------------
// (b) The model directory.

fn model_seed() -> Input {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny();
    tch::manual_seed(1);
    let learner = Learner::new(&cfg, Device::Cpu).unwrap();
    save_model(dir.path(), &cfg, &learner.model_variables()).unwrap();
    read_input(dir.path())
}

/// A forward pass of a loaded network on zeros: its output is one Q-value per action.
fn forward_once(net: &QNetwork) {
    if net.parameter_count() > 2_000_000 {
        return;
    }
    let s = net.shape();
    let img = Tensor::zeros([2, s.channels as i64, s.size as i64, s.size as i64], (Kind::Float, Device::Cpu));
    let vec = Tensor::zeros([2, s.vector_len as i64], (Kind::Float, Device::Cpu));
    let q = tch::no_grad(|| net.forward(&img, &vec, false));
    assert_eq!(q.size(), [2, s.n_actions as i64]);
}

#[test]
fn fuzz_model_dir() {
    setup();
    let keys = config_keys(&tiny());
    let full = model_seed();
    let mut seeds = complete(corpus("model"), &full);
    seeds.push(full);
    let dir = tempfile::tempdir().unwrap();
    let mutate = move |rng: &mut ChaCha8Rng, input: &mut Input, pool: &[Vec<u8>]| {
        let name = if rng.random_bool(0.5) { CONFIG_FILE } else { MODEL_FILE };
        if rng.random_range(0..40) == 0 {
            input.remove(name);
            return;
        }
        let b = input.entry(name.to_string()).or_default();
        if name == CONFIG_FILE { mutate_toml(rng, b, &keys, pool) } else { mutate_safetensors(rng, b, pool) }
    };
    let path = dir.path().to_path_buf();
    fuzz("model", seeds, &mutate, &move |input| {
        write_input(&path, input);
        // The native loader (deployment: the CLI's eval and the Python package) on its own
        // safetensors reader: any outcome but a panic or a huge allocation.
        let native = firefront_learn::native_policy::NativeModel::load(&path);
        let torch = load_model(&path, Device::Cpu);
        // The two loaders accept the same single models (an ensemble runs natively only).
        let single = native.as_ref().is_ok_and(|m| m.members() == 1);
        assert_eq!(
            single,
            torch.is_ok(),
            "native {:?} against libtorch {:?}",
            native.as_ref().err(),
            torch.as_ref().err()
        );
        let native = native?;
        if let Ok((cfg, nets)) = &torch {
            assert_eq!(native.config(), cfg, "both loaders read the same config");
            nets.iter().for_each(forward_once);
        }
        // The same through the file's path.
        let again = firefront_learn::native_policy::NativeModel::load(&path.join(MODEL_FILE))?;
        assert_eq!(again.config(), native.config());
        Ok(())
    });
}

// ---------------------------------------------------------------------------------------------
// (c) The checkpoint.

const CHECKPOINT_FILES: [&str; 5] =
    ["state.json", "online.safetensors", "target.safetensors", "adam.safetensors", "replay.bin"];

/// A checkpoint of the tiny setup after two episodes (the replay memory has wrapped).
fn checkpoint_seed() -> Input {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny();
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let mut env = Env::new(cfg.env.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), 1);
    for e in 0..2 {
        learner.play_episode(&mut env, e, &mut obs).unwrap();
    }
    checkpoint::save(dir.path(), &learner, 2, Some(0.5), 1.0).unwrap();
    read_input(&dir.path().join("checkpoint"))
}

/// Rewrites `state.json`'s CRCs to match the other files, when it is a JSON object.
fn fix_crcs(input: &mut Input) {
    let Some(state) = input.get("state.json") else { return };
    let Ok(mut v) = serde_json::from_slice::<serde_json::Value>(state) else { return };
    let Some(files) = v.get_mut("files").and_then(|f| f.as_object_mut()) else { return };
    for (name, crc) in files.iter_mut() {
        if let Some(bytes) = input.get(name) {
            *crc = crc32c::crc32c(bytes).into();
        }
    }
    input.insert("state.json".into(), serde_json::to_vec_pretty(&v).unwrap());
}

#[test]
fn fuzz_checkpoint() {
    setup();
    let cfg = tiny();
    let keys = config_keys(&cfg);
    let full = checkpoint_seed();
    let mut seeds = complete(corpus("checkpoint"), &full);
    // A corpus state.json records the CRCs of its own run's files: match them to these.
    seeds.iter_mut().for_each(fix_crcs);
    seeds.push(full);
    let dir = tempfile::tempdir().unwrap();
    let mutate = move |rng: &mut ChaCha8Rng, input: &mut Input, pool: &[Vec<u8>]| {
        let name = *pick(rng, &CHECKPOINT_FILES);
        if rng.random_range(0..60) == 0 {
            input.remove(name);
            return;
        }
        let b = input.entry(name.to_string()).or_default();
        match name {
            "state.json" => match serde_json::from_slice::<serde_json::Value>(b) {
                Ok(mut v) if rng.random_bool(0.8) => {
                    mutate_json_value(rng, &mut v, &keys);
                    *b = serde_json::to_vec_pretty(&v).unwrap();
                }
                _ => mutate_bytes(rng, b, pool),
            },
            "replay.bin" => mutate_replay(rng, b, pool),
            _ => mutate_safetensors(rng, b, pool),
        }
        if rng.random_bool(0.85) {
            fix_crcs(input);
        }
    };
    let out = dir.path().to_path_buf();
    fuzz("checkpoint", seeds, &mutate, &move |input| {
        write_input(&out.join("checkpoint"), input);
        // What `firefront train --resume` does, in order.
        let (_, state) = checkpoint::read_state(&out)?;
        checkpoint::config_of(&state)?;
        let mut learner = Learner::new(&cfg, Device::Cpu)?;
        checkpoint::load(&out, &mut learner)?;
        // A checkpoint that loads must be trainable: one more episode, with gradient steps.
        let mut env = Env::new(cfg.env.clone())?;
        let mut obs = Observations::new(env.observation_shape(), 1);
        learner.play_episode(&mut env, 99, &mut obs)?;
        Ok(())
    });
}
