//! The multivariable DMC's per-step kernel: several rows of coefficients applied to the
//! past-move window of every input at once,
//!
//! out[r] = Σ_j Σ_{n=0}^{len−1} c_j[r][n]·w_j[n],
//!
//! w_j the window of input j and c_j[r] row r of that input's coefficient block. The
//! unconstrained law's past-move term (rows: the output moves) and the truncated model's
//! output (rows: the outputs) are both of this form.
//!
//! Each window is read once per block of up to [`MAX_BLOCK_ROWS`] rows and multiplied
//! into all of them: the coefficients of one input are stored row after row
//! ([`CoefficientRows`]), so the block reads contiguous memory, and every row keeps several
//! vector accumulators (independent chains that hide the multiply-add latency).
//! The loops are compiled, through `pulp`'s runtime dispatch, for the widest instruction
//! set the processor has (AVX2 and FMA on x86-64), with a portable fallback.
//!
//! The step is bound by loads (every coefficient is used once per step), so the rows start
//! on cache-line boundaries and are zero-padded to whole lines: no coefficient load spans
//! two lines, and a row's last vector is a plain load. A window's last, partial vector is
//! loaded with zeros in the missing lanes, so no value outside the window enters the sum.
//!
//! The newest value of each window (n = 0, the move the previous step has just made) is
//! kept out of the vectors and added last, by scalars: the vector sums then depend only on
//! moves stored at least one step earlier, so a controller's next step can run them while
//! the previous step is still finishing, and no vector load waits on the store of a move
//! just made.
//!
//! [`window_products_ahead`] also computes, in the same pass, the part of the *next*
//! step's products that is already known: the next window is this one shifted by one
//! (w'_j[n] = w_j[n−1] for n ≥ 1) with a new move in front, so
//!
//! ahead[r] = Σ_j Σ_{n=1}^{len−1} c_j[r][n]·w_j[n−1],
//!
//! and the next step needs only ahead[r] + Σ_j c_j[r][0]·w'_j[0]. Each coefficient vector,
//! once loaded, multiplies both the window and the window shifted by one; the step is bound
//! by the coefficient loads, so two steps' products cost about one and a third of one's.

use std::sync::atomic::{AtomicU64, Ordering};

use pulp::{Arch, Simd, WithSimd};

/// The source of [`CoefficientRows::id`].
static NEXT_ID: AtomicU64 = AtomicU64::new(0);

/// The most rows one pass over the windows serves (their accumulators: `block`'s caller).
const MAX_BLOCK_ROWS: usize = 4;

/// Values per cache line (64 bytes): the rows' alignment and padding, a whole number of
/// vectors for every instruction set.
const LINE: usize = 8;

/// Coefficient rows c_j[r][n], `n_rows` rows of `len` values per input: c_j[r][0] apart,
/// input by input; the rest (n ≥ 1) stored input by input and row by row, each row
/// zero-padded to a whole number of cache lines and the first one on a cache-line
/// boundary.
#[derive(Debug)]
pub(crate) struct CoefficientRows {
    /// c_j[r][0] at `j·n_rows + r` (empty when `len` is zero).
    newest: Vec<f64>,
    /// The rows' values n ≥ 1 from `values[start]` on; `start` aligns them.
    values: Vec<f64>,
    start: usize,
    n_inputs: usize,
    n_rows: usize,
    len: usize,
    /// Values from one row's start to the next (`len − 1` rounded up to [`LINE`]).
    stride: usize,
    /// Unique to this set of rows (a clone gets its own): what a product computed ahead
    /// is tagged with, so that it is never used with other coefficients.
    id: u64,
}

impl CoefficientRows {
    /// The rows with c_j[r][n] = `coefficient(j, r, n)`.
    pub(crate) fn new(
        n_inputs: usize,
        n_rows: usize,
        len: usize,
        coefficient: impl Fn(usize, usize, usize) -> f64,
    ) -> Self {
        let older = len.saturating_sub(1);
        let stride = older.div_ceil(LINE) * LINE;
        let mut values = vec![0.0; n_inputs * n_rows * stride + LINE];
        // The allocation is aligned to one value; skip to the first line boundary.
        let start = (LINE - (values.as_ptr() as usize / size_of::<f64>()) % LINE) % LINE;
        let mut newest = Vec::with_capacity(if len > 0 { n_inputs * n_rows } else { 0 });
        for j in 0..n_inputs {
            for r in 0..n_rows {
                if len > 0 {
                    newest.push(coefficient(j, r, 0));
                }
                let row = start + (j * n_rows + r) * stride;
                for (n, value) in values[row..row + older].iter_mut().enumerate() {
                    *value = coefficient(j, r, n + 1);
                }
            }
        }
        Self {
            newest,
            values,
            start,
            n_inputs,
            n_rows,
            len,
            stride,
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
        }
    }

    /// Unique to these rows: no other `CoefficientRows` of the process has it.
    pub(crate) fn id(&self) -> u64 {
        self.id
    }

    /// c_j[r][n].
    ///
    /// # Panics
    /// When an index is out of range (a bug in the caller).
    pub(crate) fn get(&self, input: usize, row: usize, n: usize) -> f64 {
        assert!(input < self.n_inputs && row < self.n_rows && n < self.len);
        match n {
            0 => self.newest[input * self.n_rows + row],
            _ => self.values[self.start + (input * self.n_rows + row) * self.stride + n - 1],
        }
    }

    /// Row r of input j from n = 1 on, with its zero padding (`stride` values).
    #[inline(always)]
    fn padded_row(&self, input: usize, row: usize) -> &[f64] {
        let start = self.start + (input * self.n_rows + row) * self.stride;
        &self.values[start..start + self.stride]
    }
}

impl Clone for CoefficientRows {
    /// A copy in a new allocation, aligned anew.
    fn clone(&self) -> Self {
        Self::new(self.n_inputs, self.n_rows, self.len, |j, r, n| {
            self.get(j, r, n)
        })
    }
}

/// The past-move windows of every input: input j's is `moves[j·stride + offset..][..len]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Windows<'a> {
    moves: &'a [f64],
    n_inputs: usize,
    stride: usize,
    offset: usize,
    len: usize,
}

impl<'a> Windows<'a> {
    /// The windows of `n_inputs` doubled ring buffers of `len` moves each, laid end to end
    /// (2·`len` values per input), the newest move at `head`.
    #[inline(always)]
    pub(crate) fn doubled_ring(moves: &'a [f64], n_inputs: usize, len: usize, head: usize) -> Self {
        Self {
            moves,
            n_inputs,
            stride: 2 * len,
            offset: head,
            len,
        }
    }

    #[inline(always)]
    fn get(&self, input: usize) -> &'a [f64] {
        let start = input * self.stride + self.offset;
        &self.moves[start..start + self.len]
    }
}

/// out[r] = Σ_j Σ_n c_j[r][n]·w_j[n] for every row r of `coefficients`, and into `ahead`
/// (as long as `out`) the known part of the next step's products, ahead[r] =
/// Σ_j Σ_{n=1}^{len−1} c_j[r][n]·w_j[n−1] (module documentation), through the instruction
/// set of `arch`.
///
/// # Panics
/// When `coefficients` and `windows` differ in inputs or length, or `out` or `ahead` in
/// rows (a bug in the caller).
#[inline]
fn window_products_ahead(
    arch: Arch,
    coefficients: &CoefficientRows,
    windows: Windows<'_>,
    out: &mut [f64],
    ahead: &mut [f64],
) {
    arch.dispatch(WindowProducts {
        coefficients,
        windows,
        out,
        ahead,
    });
}

/// The kernel for one instruction set (`pulp`'s `WithSimd`).
struct WindowProducts<'a> {
    coefficients: &'a CoefficientRows,
    windows: Windows<'a>,
    out: &'a mut [f64],
    ahead: &'a mut [f64],
}

impl WithSimd for WindowProducts<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> Self::Output {
        let Self {
            coefficients,
            windows,
            out,
            ahead,
        } = self;
        let n_rows = out.len();
        assert!(
            coefficients.n_inputs == windows.n_inputs
                && coefficients.len == windows.len
                && coefficients.n_rows == n_rows
        );
        assert_eq!(ahead.len(), n_rows);
        // Two sums per row: up to three rows keep two vector accumulators per sum (twelve
        // chains, enough to keep both multiply-add pipes busy through their latency), four
        // rows one; with the window's vectors they fit in the sixteen registers of AVX2.
        let mut first = 0;
        while first < n_rows {
            let rows = (n_rows - first).min(MAX_BLOCK_ROWS);
            let out = &mut out[first..first + rows];
            let ahead = &mut ahead[first..first + rows];
            match rows {
                1 => block::<S, 1, 2>(simd, coefficients, first, windows, out, ahead),
                2 => block::<S, 2, 2>(simd, coefficients, first, windows, out, ahead),
                3 => block::<S, 3, 2>(simd, coefficients, first, windows, out, ahead),
                _ => block::<S, MAX_BLOCK_ROWS, 1>(simd, coefficients, first, windows, out, ahead),
            }
            first += rows;
        }
    }
}

/// Rows `first..first + R` of the products into `out` and of the next step's known part
/// into `ahead` (each R long), from the same coefficient loads; C vector accumulators per
/// row and sum.
#[inline(always)]
fn block<S: Simd, const R: usize, const C: usize>(
    simd: S,
    coefficients: &CoefficientRows,
    first: usize,
    windows: Windows<'_>,
    out: &mut [f64],
    ahead: &mut [f64],
) {
    if windows.len == 0 {
        out.fill(0.0);
        ahead.fill(0.0);
        return;
    }
    let zero = simd.splat_f64s(0.0);
    let mut acc = [[zero; C]; R];
    let mut next = [[zero; C]; R];
    for input in 0..windows.n_inputs {
        let values = windows.get(input);
        let (window, window_tail) = S::as_simd_f64s(&values[1..]);
        // The window shifted by one (the next step's, without its new move): the same
        // number of whole vectors and the same tail length.
        let (shifted, shifted_tail) = S::as_simd_f64s(&values[..values.len() - 1]);
        let n = window.len();
        // The rows' vectors under the window's whole ones, and the one under its partial
        // vector (whole, zeros past the row's end, since the stride is whole lines).
        let with_tail = n + usize::from(!window_tail.is_empty());
        let rows: [&[S::f64s]; R] = std::array::from_fn(|r| {
            &S::as_simd_f64s(coefficients.padded_row(input, first + r)).0[..with_tail]
        });
        let whole = n / C * C;
        for q in (0..whole).step_by(C) {
            let x: [S::f64s; C] = std::array::from_fn(|c| window[q + c]);
            let y: [S::f64s; C] = std::array::from_fn(|c| shifted[q + c]);
            for r in 0..R {
                for c in 0..C {
                    let g = rows[r][q + c];
                    acc[r][c] = simd.mul_add_e_f64s(g, x[c], acc[r][c]);
                    next[r][c] = simd.mul_add_e_f64s(g, y[c], next[r][c]);
                }
            }
        }
        // The last whole vectors, fewer than C: each into its own accumulator (constant
        // indices, so that the accumulators stay in registers).
        for c in 0..C {
            if whole + c < n {
                let x = window[whole + c];
                for r in 0..R {
                    let g = rows[r][whole + c];
                    acc[r][c] = simd.mul_add_e_f64s(g, x, acc[r][c]);
                    next[r][c] = simd.mul_add_e_f64s(g, shifted[whole + c], next[r][c]);
                }
            }
        }
        if !window_tail.is_empty() {
            let x = simd.partial_load_f64s(window_tail);
            let y = simd.partial_load_f64s(shifted_tail);
            for r in 0..R {
                let g = rows[r][n];
                acc[r][C - 1] = simd.mul_add_e_f64s(g, x, acc[r][C - 1]);
                next[r][C - 1] = simd.mul_add_e_f64s(g, y, next[r][C - 1]);
            }
        }
    }
    let reduce = |acc: &[S::f64s; C]| {
        let mut sum = acc[0];
        for &a in &acc[1..] {
            sum = simd.add_f64s(sum, a);
        }
        simd.reduce_sum_f64s(sum)
    };
    // The newest values last (module documentation).
    for r in 0..R {
        let mut sum = reduce(&acc[r]);
        for input in 0..windows.n_inputs {
            sum += coefficients.newest[input * coefficients.n_rows + first + r]
                * windows.get(input)[0];
        }
        out[r] = sum;
        ahead[r] = reduce(&next[r]);
    }
}

/// The part of the next step's products that a step computed ahead, tagged with the
/// coefficients it is for and the step that may use it: a controller's state keeps one per
/// set of products and asks it for every step's ([`ProductsAhead::products`]).
///
/// The tag is sound because a window only ever changes by one shift and one new move,
/// which is also what advances the step count: a part computed at step k for step k + 1
/// stays valid while the step count is k + 1 (a step that fails and is retried finds it
/// again), and no other coefficients can use it.
#[derive(Debug, Clone)]
pub(crate) struct ProductsAhead {
    values: Vec<f64>,
    valid_for: Option<(u64, usize)>,
}

impl ProductsAhead {
    /// Room for `n_rows` products; nothing computed yet.
    pub(crate) fn new(n_rows: usize) -> Self {
        Self {
            values: vec![0.0; n_rows],
            valid_for: None,
        }
    }

    /// The products of step `step` into `out`: from the part computed ahead when the step
    /// before computed it with these coefficients, else in full, then with the part ahead
    /// for step `step + 1`. The two routes differ only in rounding.
    ///
    /// # Panics
    /// As [`window_products_ahead`], and when `out` and the rows this was made for differ
    /// in length.
    #[inline]
    pub(crate) fn products(
        &mut self,
        arch: Arch,
        coefficients: &CoefficientRows,
        windows: Windows<'_>,
        step: usize,
        out: &mut [f64],
    ) {
        let id = coefficients.id();
        if self.valid_for == Some((id, step)) {
            products_from_ahead(coefficients, windows, &self.values, out);
        } else {
            window_products_ahead(arch, coefficients, windows, out, &mut self.values);
            self.valid_for = Some((id, step + 1));
        }
    }

    /// Whether a part ahead is kept for some step (for tests).
    #[cfg(test)]
    pub(crate) fn is_kept(&self) -> bool {
        self.valid_for.is_some()
    }

    /// Forgets the part ahead: the next step computes its products in full (for tests).
    #[cfg(test)]
    pub(crate) fn clear(&mut self) {
        self.valid_for = None;
    }
}

/// out[r] = ahead[r] + Σ_j c_j[r][0]·w_j[0]: a step's products from the part a
/// [`window_products_ahead`] of the step before computed (`ahead`) and the windows' newest
/// values, the moves made since.
///
/// # Panics
/// When `coefficients` and `windows` differ in inputs or length, or `ahead` and `out` in
/// rows (a bug in the caller).
#[inline]
fn products_from_ahead(
    coefficients: &CoefficientRows,
    windows: Windows<'_>,
    ahead: &[f64],
    out: &mut [f64],
) {
    let n_rows = out.len();
    assert!(
        coefficients.n_inputs == windows.n_inputs
            && coefficients.len == windows.len
            && coefficients.n_rows == n_rows
            && ahead.len() == n_rows
    );
    if windows.len == 0 {
        out.copy_from_slice(ahead);
        return;
    }
    // Row by row, the sum in a register (not through `out` in memory, input by input).
    for (r, (out, &ahead)) in out.iter_mut().zip(ahead).enumerate() {
        let mut sum = ahead;
        for input in 0..windows.n_inputs {
            sum += coefficients.newest[input * n_rows + r] * windows.get(input)[0];
        }
        *out = sum;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain double sum, for comparison.
    fn reference(coefficients: &CoefficientRows, windows: Windows<'_>) -> Vec<f64> {
        (0..coefficients.n_rows)
            .map(|r| {
                (0..windows.n_inputs)
                    .map(|j| {
                        windows
                            .get(j)
                            .iter()
                            .enumerate()
                            .map(|(n, w)| coefficients.get(j, r, n) * w)
                            .sum::<f64>()
                    })
                    .sum()
            })
            .collect()
    }

    /// Every block size, window lengths around the vector widths (zero included) and ring
    /// buffer offsets, through the dispatched instruction set and through the portable
    /// fallback that machines without AVX2 run; a clone (realigned) gives the same.
    #[test]
    fn products_match_the_plain_sum() {
        let value = |k: usize| ((k * 7919 % 1013) as f64 / 1013.0 - 0.5) * 2.0;
        for len in [0, 1, 3, 4, 5, 7, 8, 9, 16, 17, 119] {
            for n_rows in [1, 2, 3, 4, 5, 7, 9] {
                for n_inputs in [1, 2, 3, 5] {
                    let moves: Vec<f64> = (0..n_inputs * 2 * len).map(|k| value(k + 11)).collect();
                    let coefficients = CoefficientRows::new(n_inputs, n_rows, len, |j, r, n| {
                        value((j * n_rows + r) * len + n)
                    });
                    let copy = coefficients.clone();
                    // The newest move sits anywhere in the first half of its buffer.
                    for head in [0, 1, len.saturating_sub(1)]
                        .into_iter()
                        .filter(|&h| h < len.max(1))
                    {
                        let windows = Windows::doubled_ring(&moves, n_inputs, len, head);
                        let expected = reference(&coefficients, windows);
                        let mut ahead = vec![0.0; n_rows];
                        let mut dispatched = vec![f64::NAN; n_rows];
                        window_products_ahead(
                            Arch::new(),
                            &coefficients,
                            windows,
                            &mut dispatched,
                            &mut ahead,
                        );
                        let mut cloned = vec![f64::NAN; n_rows];
                        window_products_ahead(Arch::new(), &copy, windows, &mut cloned, &mut ahead);
                        let mut portable = vec![f64::NAN; n_rows];
                        WindowProducts {
                            coefficients: &coefficients,
                            windows,
                            out: &mut portable,
                            ahead: &mut ahead,
                        }
                        .with_simd(pulp::Scalar::new());
                        for (name, got) in [
                            ("dispatched", &dispatched),
                            ("cloned", &cloned),
                            ("portable", &portable),
                        ] {
                            for (g, e) in got.iter().zip(&expected) {
                                assert!(
                                    (g - e).abs() <= 1e-13 * (1.0 + e.abs()),
                                    "{name}, len {len}, rows {n_rows}, inputs {n_inputs}, \
                                     head {head}: {g} against {e}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    /// The part computed ahead, plus the newest moves of the next window, is the next
    /// window's products: every block size, window lengths around the vector widths and
    /// ring offsets, dispatched and portable; the products of the same call are the plain
    /// ones.
    #[test]
    fn products_ahead_are_the_next_steps() {
        let value = |k: usize| ((k * 7919 % 1013) as f64 / 1013.0 - 0.5) * 2.0;
        for len in [0, 1, 2, 4, 5, 8, 9, 17, 119] {
            for n_rows in [1, 2, 3, 4, 5, 7] {
                for n_inputs in [1, 2, 3] {
                    let coefficients = CoefficientRows::new(n_inputs, n_rows, len, |j, r, n| {
                        value((j * n_rows + r) * len + n + 3)
                    });
                    // A ring at head 1 and the same ring one push later (head 0).
                    let mut moves: Vec<f64> = vec![0.0; n_inputs * 2 * len];
                    for j in 0..n_inputs {
                        for n in 0..len {
                            let v = value(j * 31 + n + 7);
                            moves[j * 2 * len + n] = v;
                            moves[j * 2 * len + n + len] = v;
                        }
                    }
                    let head = usize::from(len > 1);
                    let mut next = moves.clone();
                    for j in 0..n_inputs {
                        if len > 0 {
                            let new = value(j + 1000);
                            next[j * 2 * len] = new;
                            next[j * 2 * len + len] = new;
                        }
                    }
                    let windows = Windows::doubled_ring(&moves, n_inputs, len, head);
                    let next_windows = Windows::doubled_ring(&next, n_inputs, len, 0);
                    if len > 1 {
                        // The next window is this one shifted by one.
                        for j in 0..n_inputs {
                            assert_eq!(&next_windows.get(j)[1..], &windows.get(j)[..len - 1]);
                        }
                    }
                    let expected = reference(&coefficients, windows);
                    let expected_next = reference(&coefficients, next_windows);
                    for portable in [false, true] {
                        let mut out = vec![f64::NAN; n_rows];
                        let mut ahead = vec![f64::NAN; n_rows];
                        let kernel = WindowProducts {
                            coefficients: &coefficients,
                            windows,
                            out: &mut out,
                            ahead: &mut ahead,
                        };
                        if portable {
                            kernel.with_simd(pulp::Scalar::new());
                        } else {
                            Arch::new().dispatch(kernel);
                        }
                        let mut from_ahead = vec![f64::NAN; n_rows];
                        products_from_ahead(&coefficients, next_windows, &ahead, &mut from_ahead);
                        for (got, want) in [(&out, &expected), (&from_ahead, &expected_next)] {
                            for (g, e) in got.iter().zip(want) {
                                assert!(
                                    (g - e).abs() <= 1e-13 * (1.0 + e.abs()),
                                    "portable {portable}, len {len}, rows {n_rows}, inputs \
                                     {n_inputs}: {g} against {e}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    /// A non-finite move beside the window (in the ring buffer, outside it) changes
    /// nothing: the partial vector's missing lanes are zeros, never neighbouring memory.
    #[test]
    fn nothing_outside_the_windows_is_read() {
        let len = 6;
        let mut moves = vec![f64::INFINITY; 2 * 2 * len];
        for j in 0..2 {
            for n in 0..len {
                moves[j * 2 * len + 1 + n] = (j * len + n) as f64;
            }
        }
        let coefficients = CoefficientRows::new(2, 3, len, |_, _, _| 1.0);
        let windows = Windows::doubled_ring(&moves, 2, len, 1);
        let mut out = vec![0.0; 3];
        let mut ahead = vec![0.0; 3];
        window_products_ahead(Arch::new(), &coefficients, windows, &mut out, &mut ahead);
        assert_eq!(out, vec![66.0; 3]);
        // The window shifted by one drops its oldest value, 5 + 6·j.
        assert_eq!(ahead, vec![66.0 - 5.0 - 11.0; 3]);
    }
}
