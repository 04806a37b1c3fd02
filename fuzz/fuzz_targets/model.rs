//! A model directory (`config.toml` + `model.safetensors`, `NativeModel::load`: `firefront eval
//! --policy DIR`, the Python package's `load_policy`). The input is split into the two files
//! (`firefront_fuzz::split_model`); any input is a model or a `LearnError`, never a panic; a
//! model that loads also loads through its weights file's path, and acts for a few steps of its
//! own environment.
#![no_main]

use firefront_fuzz::{MODEL_FILE, act_briefly, load_model};
use firefront_learn::NativeModel;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((dir, model)) = load_model("model", data) else { return };
    let again = NativeModel::load(&dir.join(MODEL_FILE)).expect("a model loads through its weights file too");
    assert_eq!(again.config(), model.config());
    act_briefly(model);
});
