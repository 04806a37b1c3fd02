//! The ONNX writer (`onnx::export`, `firefront export-onnx` and the Python package's export) on
//! what it is given: a model directory as the `model` target reads it. Every agent network of a
//! loaded single model exports (one past the last is an error, as is an
//! ensemble), and each export is a well-formed ONNX
//! graph as far as `firefront_fuzz::check_onnx` reads it (messages, initializer sizes, every
//! node input computed before it, the output computed).
#![no_main]

use firefront_fuzz::{check_onnx, load_model};
use firefront_learn::onnx;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((_, model)) = load_model("onnx", data) else { return };
    if model.arch().n_params > 2_000_000 {
        return;
    }
    if model.members() > 1 {
        assert!(onnx::export(&model, 0).is_err(), "an ensemble exports");
        return;
    }
    let nets = model.weights().len();
    for agent in 0..nets {
        let bytes = onnx::export(&model, agent).expect("every agent network of a loaded model exports");
        if let Err(e) = check_onnx(&bytes) {
            panic!("agent {agent}'s ONNX export is malformed: {e}");
        }
    }
    assert!(onnx::export(&model, nets).is_err(), "agent {nets} of {nets} networks exports");
});
