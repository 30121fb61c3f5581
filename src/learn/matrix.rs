//! A bounds-checked matrix product over `matrixmultiply`, in f32 (DDPG's networks, BO's
//! candidate scorer) and f64 (the GP's batched posterior).
//!
//! `matrixmultiply`'s entry points take raw pointers and strides; [`Mat`] checks once, when a
//! view is made, that every element it can address lies inside its slice, so [`gemm`] is the
//! only `unsafe` call site and every caller stays safe code.

/// An element type `matrixmultiply` multiplies: `f32` (sgemm) or `f64` (dgemm).
pub trait Scalar: Copy + PartialEq + std::ops::Mul<Output = Self> + sealed::Sealed {
    /// Zero.
    const ZERO: Self;

    /// `C ← α·A·B + β·C` through `matrixmultiply`, with (row, column) strides per matrix.
    ///
    /// # Safety
    /// Every element `(r, c)` of the `m×k` A, the `k×n` B and the `m×n` C must lie inside the
    /// allocation its pointer points into, and C must not alias A or B.
    #[allow(clippy::too_many_arguments)]
    unsafe fn gemm_raw(
        m: usize,
        k: usize,
        n: usize,
        alpha: Self,
        a: (*const Self, isize, isize),
        b: (*const Self, isize, isize),
        beta: Self,
        c: (*mut Self, isize, isize),
    );
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// `Scalar` for one element type, forwarding to its `matrixmultiply` kernel.
macro_rules! scalar {
    ($t:ty, $kernel:path) => {
        impl Scalar for $t {
            const ZERO: $t = 0.0;

            unsafe fn gemm_raw(
                m: usize,
                k: usize,
                n: usize,
                alpha: $t,
                a: (*const $t, isize, isize),
                b: (*const $t, isize, isize),
                beta: $t,
                c: (*mut $t, isize, isize),
            ) {
                // SAFETY: forwarded from the caller's contract.
                unsafe {
                    $kernel(
                        m, k, n, alpha, a.0, a.1, a.2, b.0, b.1, b.2, beta, c.0, c.1, c.2,
                    )
                }
            }
        }
    };
}

scalar!(f32, matrixmultiply::sgemm);
scalar!(f64, matrixmultiply::dgemm);

/// A strided view of a matrix: element `(r, c)` is `data[r·rs + c·cs]`.
///
/// Transposing is swapping the strides, which is how the backward passes read `Xᵀ` without
/// copying.
#[derive(Clone, Copy, Debug)]
pub struct Mat<'a, T = f32> {
    data: &'a [T],
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a, T: Scalar> Mat<'a, T> {
    /// A row-major `rows × cols` matrix at the start of `data`.
    pub fn rm(data: &'a [T], rows: usize, cols: usize) -> Mat<'a, T> {
        Mat::strided(data, rows, cols, cols, 1)
    }

    /// A matrix with explicit row and column strides.
    pub fn strided(data: &'a [T], rows: usize, cols: usize, rs: usize, cs: usize) -> Mat<'a, T> {
        assert!(
            rows == 0 || cols == 0 || (rows - 1) * rs + (cols - 1) * cs < data.len(),
            "a {rows}×{cols} matrix with strides ({rs}, {cs}) does not fit in {} values",
            data.len()
        );
        Mat {
            data,
            rows,
            cols,
            rs,
            cs,
        }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Mat<'a, T> {
        Mat {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
        }
    }
}

/// `C ← α·A·B + β·C` with `C` row-major `a.rows × b.cols` at the start of `c`. With `β = 0`,
/// `C`'s old contents are never read (they may be garbage).
pub fn gemm<T: Scalar>(alpha: T, a: Mat<'_, T>, b: Mat<'_, T>, beta: T, c: &mut [T]) {
    assert_eq!(
        a.cols, b.rows,
        "inner dimensions differ: {}×{} · {}×{}",
        a.rows, a.cols, b.rows, b.cols
    );
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert!(
        c.len() >= m * n,
        "output of {m}×{n} does not fit in {}",
        c.len()
    );
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        for x in &mut c[..m * n] {
            *x = if beta == T::ZERO { T::ZERO } else { beta * *x };
        }
        return;
    }
    // SAFETY: `Mat::strided` checked that every element (r, c) of A and B lies inside its
    // slice, and `c` holds the m·n row-major outputs; the slices do not alias (`c` is `&mut`).
    unsafe {
        T::gemm_raw(
            m,
            k,
            n,
            alpha,
            (a.data.as_ptr(), a.rs as isize, a.cs as isize),
            (b.data.as_ptr(), b.rs as isize, b.cs as isize),
            beta,
            (c.as_mut_ptr(), n as isize, 1),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gemm_matches_naive_products_with_transposes() {
        let a: Vec<f32> = (0..12).map(|i| i as f32 * 0.5 - 2.0).collect(); // 3×4
        let b: Vec<f32> = (0..20).map(|i| (i as f32).sin()).collect(); // 4×5
        let mut c = vec![f32::NAN; 15];
        gemm(1.0, Mat::rm(&a, 3, 4), Mat::rm(&b, 4, 5), 0.0, &mut c);
        for r in 0..3 {
            for j in 0..5 {
                let e: f32 = (0..4).map(|k| a[r * 4 + k] * b[k * 5 + j]).sum();
                assert!((c[r * 5 + j] - e).abs() < 1e-5, "{r},{j}");
            }
        }
        // (Aᵀ)ᵀ·B with beta = 1 accumulates.
        let at: Vec<f32> = (0..12).map(|i| a[(i % 3) * 4 + i / 3]).collect(); // 4×3 = Aᵀ
        let c0 = c.clone();
        gemm(1.0, Mat::rm(&at, 4, 3).t(), Mat::rm(&b, 4, 5), 1.0, &mut c);
        for (x, y) in c.iter().zip(&c0) {
            assert!((x - 2.0 * y).abs() < 1e-4);
        }
    }

    #[test]
    fn f64_gemm_reads_a_transpose_through_its_strides() {
        // C = A·Bᵀ with B stored row-major 5×4, as the GP's C·Xᵀ.
        let a: Vec<f64> = (0..12).map(|i| i as f64 * 0.25 - 1.0).collect(); // 3×4
        let b: Vec<f64> = (0..20).map(|i| (i as f64).cos()).collect(); // 5×4
        let mut c = vec![f64::NAN; 15];
        gemm(1.0, Mat::rm(&a, 3, 4), Mat::rm(&b, 5, 4).t(), 0.0, &mut c);
        for r in 0..3 {
            for j in 0..5 {
                let e: f64 = (0..4).map(|k| a[r * 4 + k] * b[j * 4 + k]).sum();
                assert!((c[r * 5 + j] - e).abs() < 1e-12, "{r},{j}");
            }
        }
    }

    #[test]
    #[should_panic(expected = "does not fit")]
    fn a_view_larger_than_its_slice_is_refused() {
        Mat::rm(&[0.0f32; 5], 2, 3);
    }

    #[test]
    #[should_panic(expected = "does not fit")]
    fn an_output_too_small_is_refused() {
        let a = [1.0f64; 6];
        gemm(
            1.0,
            Mat::rm(&a, 2, 3),
            Mat::rm(&a, 3, 2),
            0.0,
            &mut [0.0; 3],
        );
    }
}
