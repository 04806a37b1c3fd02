//! A named `f32` buffer ([`Buffer`]): how every variable and optimiser moment travels between
//! the backends, checkpoints and model files. A leaf: it imports nothing of the crate, so every
//! module that moves weights can use it without importing the backends.

/// A named `f32` buffer: one variable of a network or mixer (weights, batch-norm running
/// statistics) or one optimiser moment, with libtorch's name, shape and row-major layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Buffer {
    /// Name as in files: `conv0.weight`, `agent1.out.bias`, `mixer.hyper_w1.0.weight`,
    /// `m.conv0.weight` (Adam's first moment of `conv0.weight`).
    pub name: String,
    /// Shape, as libtorch's.
    pub shape: Vec<usize>,
    /// The values, row-major.
    pub data: Vec<f32>,
}

impl Buffer {
    /// Number of scalars.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// Whether the buffer holds no scalar.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The buffer named `name` in `from`, checked to have `shape`; `Err` says which is missing
    /// or misshapen (what every import reports).
    pub fn find<'a>(from: &'a [Buffer], name: &str, shape: &[usize]) -> Result<&'a Buffer, String> {
        let b = from.iter().find(|b| b.name == name).ok_or_else(|| format!("`{name}` missing"))?;
        if b.shape != shape {
            return Err(format!("`{name}` has shape {:?}, expected {shape:?}", b.shape));
        }
        Ok(b)
    }
}
