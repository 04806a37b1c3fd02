//! `firefront export`: a trained model's Q-network as an ONNX file (`firefront_learn::onnx`),
//! for deployment on a UAV's companion computer; read on the native network, without libtorch.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use firefront_learn::native_policy::NativeModel;

/// Writes the agent network of a model directory as ONNX: inputs `image` `[batch, C, S, S]` and
/// `vector` `[batch, V]`, output `q_values`, batch norm folded, the training config (method,
/// UAV type, observation) in the metadata.
#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The ONNX file to write.
    #[arg(long, value_name = "OUT.onnx")]
    pub onnx: PathBuf,
    /// The model directory (or its `model.safetensors`), e.g. `models/qmix-fixed-wing-cpu`.
    #[arg(long, value_name = "MODEL")]
    pub policy: PathBuf,
    /// Which agent network: 0, or the UAV's for an INDI model (one network per UAV).
    #[arg(long, default_value_t = 0)]
    pub agent: usize,
}

pub fn run(args: &ExportArgs) -> Result<()> {
    let model =
        NativeModel::load(&args.policy).with_context(|| format!("cannot load the model {}", args.policy.display()))?;
    firefront_learn::onnx::write(&model, args.agent, &args.onnx)
        .with_context(|| format!("cannot export {} to {}", args.policy.display(), args.onnx.display()))?;
    eprintln!("wrote {} ({})", args.onnx.display(), model.name());
    Ok(())
}
