//! placeholder
pub fn hello() -> i64 { tch::Tensor::from(3i64).int64_value(&[]) }
