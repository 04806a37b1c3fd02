//! serde's `skip_serializing_if` predicates of the config sections: a SPEC §10 key left at its
//! default is not written, so configs without those keys round-trip unchanged. A leaf, so that
//! every section can live beside the code that reads it.

/// Whether `v` is 0 (a key whose default is 0).
pub(crate) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// Whether `v` is 0.
pub(crate) fn is_zero_usize(v: &usize) -> bool {
    *v == 0
}

/// Whether `v` is 1 (a count whose default is 1).
pub(crate) fn is_one(v: &usize) -> bool {
    *v == 1
}

/// Whether `v` is 1 (a probability whose default is 1).
pub(crate) fn is_one_f64(v: &f64) -> bool {
    *v == 1.0
}
