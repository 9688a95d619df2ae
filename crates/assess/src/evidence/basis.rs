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
    let mut forms = vec![vec![0.0; n]; k_tail];
    if k_tail == 0 {
        return forms;
    }
    let gain = (1.0 - pole * pole).sqrt();
    let mut previous = vec![0.0; k_tail];
    let mut offset = 0;
    for &length in segment_lengths {
        previous.fill(0.0);
        for t in offset..offset + length {
            // w_0(t), then each w_k(t) from w_(k−1)(t) and w_(k−1)(t − 1).
            let mut value = pole * previous[0] + gain * signal[t];
            let mut input_previous = previous[0];
            previous[0] = value;
            forms[0][t] = value;
            for k in 1..k_tail {
                let next = pole * previous[k] + input_previous - pole * value;
                input_previous = previous[k];
                previous[k] = next;
                value = next;
                forms[k][t] = value;
            }
        }
        offset += length;
    }
    forms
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
