//! The sizes this crate accepts: every value that sizes an allocation or a dense
//! computation is checked against one of these bounds, with a typed error, before use.

use crate::{Error, Result};

/// The longest delay, in samples, that is simulated or discretised: 2²⁴ (194 days at
/// 1 s). A delay is simulated as a delay line holding one value per sample of delay
/// (128 MiB at this bound) and costs no time per sample; it is never realised as states.
pub const MAX_DELAY_SAMPLES: usize = 1 << 24;

/// The largest state dimension realised as dense matrices (state-space realisations of
/// transfer functions, ZOH through the matrix exponential, conversion to transfer
/// functions): 1000 states, 8 MB per matrix; the matrix exponential of the ZOH is O(n³),
/// which this bound keeps to one dense factorisation's scale. Delays are kept out of
/// realisations (see [`MAX_DELAY_SAMPLES`]).
pub const MAX_DENSE_ORDER: usize = 1000;

/// The largest polynomial degree whose roots are computed (poles, zeros, spectral radius):
/// roots come from the eigenvalues of the companion matrix, O(n³); 1000 takes about a
/// second. Stability does not need roots: [`crate::poly::is_schur_stable`] is O(n²) and
/// has no bound beyond the polynomial's own length.
pub const MAX_ROOT_ORDER: usize = 1000;

/// Fails with [`Error::DelayTooLongSamples`] above [`MAX_DELAY_SAMPLES`].
pub(crate) fn check_delay_samples(delay: usize) -> Result<()> {
    if delay > MAX_DELAY_SAMPLES {
        Err(Error::DelayTooLongSamples {
            delay,
            max: MAX_DELAY_SAMPLES,
        })
    } else {
        Ok(())
    }
}

/// Fails with [`Error::OrderTooHigh`] when `order` exceeds `max`.
pub(crate) fn check_order(operation: &'static str, order: usize, max: usize) -> Result<()> {
    if order > max {
        Err(Error::OrderTooHigh {
            operation,
            order,
            max,
        })
    } else {
        Ok(())
    }
}
