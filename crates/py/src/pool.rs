//! Observation arrays that are fresh to Python yet cost no allocation in steady state.
//!
//! Learners keep the observations they are given (replay memories, n-step buffers), so an
//! environment must never overwrite an array it has returned while Python can still see it.
//! Allocating a new array every step is safe but not free: the multi-megabyte batch arrays
//! then cost more in zeroing and page faults than rendering them. So each environment keeps a
//! few arrays and reuses one only when its reference count shows that nothing but the pool
//! refers to it any more: every NumPy view, slice, `memoryview` or buffer export of an array
//! holds a reference to it, so a count of 1 means Python has dropped every way to reach it.
//! The simulator then overwrites every element, so nothing of the previous contents survives.

use numpy::ndarray::{Dimension, IntoDimension};
use numpy::{PyArray, PyArrayMethods};
use pyo3::prelude::*;

/// Arrays kept per shape; beyond that, arrays Python still holds are replaced round-robin.
const CAPACITY: usize = 4;

/// Recycled `f32` arrays of one shape.
struct ArrayPool<D: Dimension> {
    dims: D,
    arrays: Vec<Py<PyArray<f32, D>>>,
    next: usize,
}

impl<D: Dimension> ArrayPool<D> {
    fn new(dims: D) -> Self {
        Self { dims, arrays: Vec::with_capacity(CAPACITY), next: 0 }
    }

    /// An array to which nothing but the pool refers: a recycled one, or a new zeroed one.
    fn take<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray<f32, D>> {
        // SAFETY: the pointers are live objects, read with the interpreter attached.
        let unreferenced = self.arrays.iter().find(|a| unsafe { pyo3::ffi::Py_REFCNT(a.as_ptr()) } == 1);
        if let Some(a) = unreferenced {
            return a.bind(py).clone();
        }
        let a = PyArray::zeros(py, self.dims.clone(), false);
        if self.arrays.len() < CAPACITY {
            self.arrays.push(a.clone().unbind());
        } else {
            self.arrays[self.next] = a.clone().unbind();
            self.next = (self.next + 1) % CAPACITY;
        }
        a
    }
}

/// Filled images and vectors arrays, and what the filling returned.
pub type Filled<'py, DI, DV, R> = (Bound<'py, PyArray<f32, DI>>, Bound<'py, PyArray<f32, DV>>, R);

/// The two arrays of each observation, images and vectors.
pub struct ObsPool<DI: Dimension, DV: Dimension> {
    images: ArrayPool<DI>,
    vectors: ArrayPool<DV>,
}

impl<DI: Dimension, DV: Dimension> ObsPool<DI, DV> {
    /// Arrays of these shapes.
    pub fn new(image_dims: impl IntoDimension<Dim = DI>, vector_dims: impl IntoDimension<Dim = DV>) -> Self {
        Self {
            images: ArrayPool::new(image_dims.into_dimension()),
            vectors: ArrayPool::new(vector_dims.into_dimension()),
        }
    }

    /// Takes an images and a vectors array and lets `fill`, which must write every element,
    /// write them with the GIL released; returns them for Python with `fill`'s result.
    pub fn fill<'py, R: Send>(
        &mut self,
        py: Python<'py>,
        fill: impl Send + FnOnce(&mut [f32], &mut [f32]) -> R,
    ) -> Filled<'py, DI, DV, R> {
        let (images, vectors) = (self.images.take(py), self.vectors.take(py));
        // SAFETY: `take` returns initialised, C-contiguous, aligned arrays that no Python object
        // and no Rust borrow refers to (the pool's own handle aside), and the pool's owner is
        // borrowed mutably for this call: these slices are the only access to that memory.
        let out = unsafe {
            let is = images.as_slice_mut().expect("a pooled array is contiguous");
            let vs = vectors.as_slice_mut().expect("a pooled array is contiguous");
            py.detach(|| fill(is, vs))
        };
        (images, vectors, out)
    }
}
