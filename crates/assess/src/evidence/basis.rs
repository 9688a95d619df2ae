//! The Laguerre functions of the model error's tail and the impulse responses of a
//! channel's parameters.

/// The K discrete Laguerre functions of pole a applied to `signal`, each segment from
/// zero state, in their undelayed form: w_0 = √(1 − a²)/(1 − a·q⁻¹)·x and
/// w_k = (q⁻¹ − a)/(1 − a·q⁻¹)·w_(k−1). Lag 1 of w_k is the orthonormal Laguerre function
/// L_k(q) = √(1 − a²)/(q − a)·((1 − a·q)/(q − a))^k applied to x. One vector per function.
pub(crate) fn laguerre_forms(
    signal: &[f64],
    segment_lengths: &[usize],
    pole: f64,
    k_tail: usize,
) -> Vec<Vec<f64>> {
    let n = signal.len();
    // One zeroed allocation per form: `vec![vec![0.0; n]; k]` would copy the first into
    // every other, a pass over fresh memory that the recursion writes again anyway.
    let mut forms: Vec<Vec<f64>> = (0..k_tail).map(|_| vec![0.0; n]).collect();
    let mut offset = 0;
    for &length in segment_lengths {
        laguerre_forms_into(signal, offset..offset + length, pole, &mut forms);
        offset += length;
    }
    forms
}

/// The Laguerre forms of pole `pole` of one segment of `signal` (its samples `segment`,
/// from rest) into the same samples of each of `forms`, as [`laguerre_forms`] makes them.
pub(crate) fn laguerre_forms_into(
    signal: &[f64],
    segment: std::ops::Range<usize>,
    pole: f64,
    forms: &mut [Vec<f64>],
) {
    let mut stream = FormStream::new(pole, forms.len());
    let mut chunk_start = segment.start;
    while chunk_start < segment.end {
        let chunk_end = (chunk_start + FORM_CHUNK).min(segment.end);
        stream.extend(&signal[chunk_start..chunk_end], forms, chunk_start);
        chunk_start = chunk_end;
    }
}

/// The samples of every form computed at a time, so that the form before stays in cache.
pub(crate) const FORM_CHUNK: usize = 2048;

/// The K Laguerre forms of one segment of a signal ([`laguerre_forms`]), computed a run
/// of samples at a time into buffers of the caller's, so that a pass over the forms needs
/// no vector of the record's length per form. Runs whose lengths are multiples of four
/// (but the segment's last) give the forms of [`laguerre_forms`] bit for bit.
pub(crate) struct FormStream {
    pole: f64,
    gain: f64,
    /// Each form's last sample.
    last: Vec<f64>,
    /// Each form's input's last sample (form k − 1's).
    input_last: Vec<f64>,
}

impl FormStream {
    /// K forms of pole `pole`, at rest.
    pub(crate) fn new(pole: f64, k_tail: usize) -> Self {
        Self {
            pole,
            gain: (1.0 - pole * pole).sqrt(),
            last: vec![0.0; k_tail],
            input_last: vec![0.0; k_tail],
        }
    }

    /// Back to rest, for a new segment.
    pub(crate) fn reset(&mut self) {
        self.last.fill(0.0);
        self.input_last.fill(0.0);
    }

    /// The forms of the segment's next samples `signal` into
    /// `forms[k][at..at + signal.len()]`.
    pub(crate) fn extend(&mut self, signal: &[f64], forms: &mut [Vec<f64>], at: usize) {
        if signal.is_empty() || self.last.is_empty() {
            return;
        }
        pulp::Arch::new().dispatch(Extend {
            stream: self,
            signal,
            forms,
            at,
        });
    }

    /// [`FormStream::extend`]'s recursions, compiled for the instruction set `pulp`
    /// dispatches to (the same operations in the same order whatever it is).
    #[inline(always)]
    fn extend_here(&mut self, signal: &[f64], forms: &mut [Vec<f64>], at: usize) {
        let len = signal.len();
        let (pole, gain) = (self.pole, self.gain);
        let span = at..at + len;
        // w_0 = a·w_0(t − 1) + g·x(t); w_k = a·w_k(t − 1) + w_(k−1)(t − 1) − a·w_(k−1)(t).
        first_order(pole, &mut self.last[0], &mut forms[0][span.clone()], |i| {
            gain * signal[i]
        });
        for k in 1..self.last.len() {
            let (before, after) = forms.split_at_mut(k);
            let input = &before[k - 1][span.clone()];
            let previous = self.input_last[k];
            self.input_last[k] = input[len - 1];
            first_order(pole, &mut self.last[k], &mut after[0][span.clone()], |i| {
                let earlier = if i == 0 { previous } else { input[i - 1] };
                earlier - pole * input[i]
            });
        }
    }
}

/// [`FormStream::extend`] through `pulp`'s runtime dispatch.
struct Extend<'s, 'b> {
    stream: &'s mut FormStream,
    signal: &'b [f64],
    forms: &'b mut [Vec<f64>],
    at: usize,
}

impl pulp::WithSimd for Extend<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.stream.extend_here(self.signal, self.forms, self.at);
    }
}

/// y(t) = a·y(t − 1) + c(t) over `out` from the state `*y` (the sample before), which it
/// leaves at the last sample: four samples at a time from the state four samples back, so
/// that the recursion's chain of dependent operations is a quarter as long.
#[inline(always)]
fn first_order(a: f64, y: &mut f64, out: &mut [f64], c: impl Fn(usize) -> f64) {
    let (a2, a3) = (a * a, a * a * a);
    let a4 = a2 * a2;
    let main = out.len() / 4 * 4;
    let mut state = *y;
    for (q, o) in out[..main].chunks_exact_mut(4).enumerate() {
        let i = 4 * q;
        let c0 = c(i);
        let p1 = a * c0 + c(i + 1);
        let p2 = a * p1 + c(i + 2);
        let p3 = a * p2 + c(i + 3);
        o[0] = a * state + c0;
        o[1] = a2 * state + p1;
        o[2] = a3 * state + p2;
        o[3] = a4 * state + p3;
        state = o[3];
    }
    for (i, o) in out.iter_mut().enumerate().skip(main) {
        state = a * state + c(i);
        *o = state;
    }
    *y = state;
}

/// The samples that hold all but 1e-4 of every tail function's (unit) energy.
const TAIL_ENERGY: f64 = 1.0 - 1e-4;

/// The longest a tail may make the score window, in samples beyond L_g.
const MAX_TAIL_WINDOW: usize = 100_000;

/// The impulse responses of the K undelayed Laguerre functions over the score window's
/// tail (function k at k·window ..), and that window: the samples that hold
/// [`TAIL_ENERGY`] of every function's energy, at most [`MAX_TAIL_WINDOW`].
pub(crate) fn laguerre_impulses(pole: f64, k_tail: usize) -> (Vec<f64>, usize) {
    if k_tail == 0 {
        return (Vec::new(), 0);
    }
    let mut horizon = 64;
    loop {
        let mut pulse = vec![0.0; horizon];
        pulse[0] = 1.0;
        let responses = laguerre_forms(&pulse, &[horizon], pole, k_tail);
        let settled = responses.iter().map(|r| {
            let mut energy = 0.0;
            r.iter()
                .position(|v| {
                    energy += v * v;
                    energy >= TAIL_ENERGY
                })
                .map(|t| t + 1)
        });
        let needed: Option<usize> = settled.into_iter().try_fold(0, |a, t| Some(a.max(t?)));
        match needed {
            Some(window) => {
                let impulses = responses.iter().flat_map(|r| r[..window].iter().copied());
                return (impulses.collect(), window);
            }
            None if horizon >= MAX_TAIL_WINDOW => {
                let impulses = responses.iter().flat_map(|r| r.iter().copied());
                return (impulses.collect(), horizon);
            }
            None => horizon = (2 * horizon).min(MAX_TAIL_WINDOW),
        }
    }
}

/// One channel's parameters (L_g FIR coefficients, then K tail weights) as its impulse
/// response over lags 1..=W into `impulse` (W = L_g + the tail's window), times `scale`.
pub(crate) fn expand(
    parameters: &[f64],
    (fir, tail_impulses, tail_window): (usize, &[f64], usize),
    scale: f64,
    impulse: &mut [f64],
) {
    for (h, theta) in impulse[..fir].iter_mut().zip(parameters) {
        *h = theta * scale;
    }
    impulse[fir..].fill(0.0);
    for (k, theta) in parameters[fir..].iter().enumerate() {
        let basis = &tail_impulses[k * tail_window..(k + 1) * tail_window];
        for (h, f) in impulse[fir..].iter_mut().zip(basis) {
            *h += theta * scale * f;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evidence::direct_prefilter;

    /// The prefilter commutes with the Laguerre forms, each segment from rest (the filtered
    /// equation's forms are those of the filtered source): to 1e-12 of the forms' size, on
    /// segments of lengths that are and are not multiples of the chunk, for a filter with
    /// a unit root.
    #[test]
    fn the_prefilter_commutes_with_the_forms() {
        let lengths = [3 * FORM_CHUNK + 5, 700, 4];
        let n: usize = lengths.iter().sum();
        let x: Vec<f64> = (0..n)
            .map(|t| (t as f64 * 0.013).sin() + 0.5 * (t as f64 * 0.31).cos())
            .collect();
        let (pole, k) = (0.87, 3);
        let poly = [1.0, -1.6, 0.75, -0.15];
        let filtered = direct_prefilter(&x, &poly, &lengths);
        let forms_of_filtered = laguerre_forms(&filtered, &lengths, pole, k);
        for (form, commuted) in laguerre_forms(&x, &lengths, pole, k)
            .iter()
            .zip(&forms_of_filtered)
        {
            let want = direct_prefilter(form, &poly, &lengths);
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (t, (a, b)) in commuted.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-12 * scale,
                    "sample {t}: {a} against {b}"
                );
            }
        }
    }
}
