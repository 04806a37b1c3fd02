//! The one matrix product of the native network: `C ← A · B + β C` on strided views of `f32`
//! slices, checked against the slices' lengths and then handed to `matrixmultiply::sgemm`
//! (single-threaded, so results do not depend on the thread count), or, for a product of a
//! few rows whose operands both run contiguously along the inner dimension (the dense layers
//! when acting and validating), computed as dot products, which saves sgemm's packing of the
//! whole of `B` on every call. Every convolution (as im2col), dense layer and their gradients
//! go through [`gemm`].

/// A read-only `rows × cols` matrix view of a slice with arbitrary (non-negative) strides.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a> View<'a> {
    /// The row-major matrix `rows × cols` at the start of `data`.
    pub fn rows(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self { data, rows, cols, rs: cols, cs: 1 }
    }

    /// The `rows × cols` matrix at the start of `data` with row stride `rs` and column stride
    /// `cs` (a block of columns of a wider matrix, say).
    pub fn strided(data: &'a [f32], rows: usize, cols: usize, rs: usize, cs: usize) -> Self {
        Self { data, rows, cols, rs, cs }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Self { data: self.data, rows: self.cols, cols: self.rows, rs: self.cs, cs: self.rs }
    }

    /// Whether every element lies inside the slice.
    fn in_bounds(&self) -> bool {
        self.rows == 0 || self.cols == 0 || (self.rows - 1) * self.rs + (self.cols - 1) * self.cs < self.data.len()
    }
}

/// `c ← a · b + beta · c` with `c` row-major `a.rows × b.cols` at the start of the slice.
/// `beta = 0` overwrites `c` (its old values are not read).
///
/// # Panics
/// When the shapes disagree or a view reaches past its slice: the callers size every buffer
/// from one layout, so this is a bug, not bad input.
pub fn gemm(a: View<'_>, b: View<'_>, beta: f32, c: &mut [f32]) {
    gemm_part(a, b, beta, c, a.rows);
}

/// [`gemm`] of some rows of a product of `whole` rows (a task of a pass split by rows): the
/// dot products or sgemm as the whole product would take them, so that the parts' results are
/// the whole's bit for bit (each element of `C` is one row of `A` against one column of `B`,
/// summed over the same `k` in the same order whatever rows are around it).
pub fn gemm_part(a: View<'_>, b: View<'_>, beta: f32, c: &mut [f32], whole: usize) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert!(b.rows == k, "gemm: inner dimensions {k} and {} differ", b.rows);
    assert!(a.in_bounds() && b.in_bounds() && c.len() >= m * n, "gemm: a view reaches past its slice");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        c[..m * n].iter_mut().for_each(|x| *x *= beta);
        return;
    }
    if whole <= FEW_ROWS && a.cs == 1 && b.rs == 1 {
        for (i, ci) in c[..m * n].chunks_exact_mut(n).enumerate() {
            let ai = &a.data[i * a.rs..i * a.rs + k];
            for (j, cij) in ci.iter_mut().enumerate() {
                let v = dot(ai, &b.data[j * b.cs..j * b.cs + k]);
                *cij = if beta == 0.0 { v } else { v + beta * *cij };
            }
        }
        return;
    }
    // SAFETY: the asserts above keep every element that sgemm reads (a, b) or writes (c, row
    // major with strides n and 1, which do not alias) inside its slice; `c` is borrowed
    // mutably, so it overlaps neither `a` nor `b`.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.data.as_ptr(),
            a.rs as isize,
            a.cs as isize,
            b.data.as_ptr(),
            b.rs as isize,
            b.cs as isize,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// At most this many rows of `A` are multiplied as dot products (see the module docs).
const FEW_ROWS: usize = 4;

/// `Σ a_i b_i` in eight interleaved partial sums (a fixed order that vectorises).
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in ca.zip(cb) {
        for j in 0..8 {
            acc[j] += x[j] * y[j];
        }
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_products_by_hand() {
        // [[1, 2, 3], [4, 5, 6]] · [[1, 0], [0, 1], [1, 1]] = [[4, 5], [10, 11]]
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let b = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut c = [0.0; 4];
        gemm(View::rows(&a, 2, 3), View::rows(&b, 3, 2), 0.0, &mut c);
        assert_eq!(c, [4.0, 5.0, 10.0, 11.0]);
        // Accumulating a transposed product: aᵀ · a' with a' = a (3 × 3), plus the old c.
        let mut d = [1.0; 9];
        gemm(View::rows(&a, 2, 3).t(), View::rows(&a, 2, 3), 1.0, &mut d);
        assert_eq!(d, [18.0, 23.0, 28.0, 23.0, 30.0, 37.0, 28.0, 37.0, 46.0]);
    }

    #[test]
    fn few_row_dot_products_agree_with_sgemm() {
        // A = 3 × 20 rows, B = Wᵀ of a 7 × 20 row-major W: the dot-product path; the same
        // product with A's rows strided (not contiguous along k) takes sgemm.
        let a: Vec<f32> = (0..60).map(|i| ((i * 37 % 23) as f32 - 11.0) / 7.0).collect();
        let w: Vec<f32> = (0..140).map(|i| ((i * 53 % 31) as f32 - 15.0) / 9.0).collect();
        let at: Vec<f32> = (0..60).map(|i| a[(i % 3) * 20 + i / 3]).collect();
        let (mut c1, mut c2) = (vec![0.5; 21], vec![0.5; 21]);
        gemm(View::rows(&a, 3, 20), View::rows(&w, 7, 20).t(), 1.0, &mut c1);
        gemm(View::rows(&at, 20, 3).t(), View::rows(&w, 7, 20).t(), 1.0, &mut c2);
        for (i, (x, y)) in c1.iter().zip(&c2).enumerate() {
            let want: f64 = 0.5 + (0..20).map(|t| a[(i / 7) * 20 + t] as f64 * w[(i % 7) * 20 + t] as f64).sum::<f64>();
            assert!((*x as f64 - want).abs() < 1e-4 && (*y as f64 - want).abs() < 1e-4, "[{i}] {x} {y} {want}");
        }
    }
}
