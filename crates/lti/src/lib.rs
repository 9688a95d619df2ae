//! Linear time-invariant systems: the vocabulary of nomsens.
//!
//! This crate defines the systems every other nomsens crate speaks of, and nothing else:
//! it depends on no sibling crate, does no I/O and prints nothing.
//!
//! - [`ContinuousTf`]: num(s)/den(s)·e^(−τs), descending powers of s, dead time τ in seconds.
//! - [`DiscreteTf`]: z^(−d)·num(z⁻¹)/den(z⁻¹), ascending powers of z⁻¹, whole-sample delay d.
//! - [`StateSpace<T>`]: (A, B, C, D) with the time domain `T` in the type, [`Continuous`] or
//!   [`Discrete`] with its sample time; shapes B n×m, C p×n, D p×m, so MIMO fits the type.
//!   Only discrete systems can be simulated or used as filters.
//! - MIMO: [`MimoSimulator`] simulates a discrete [`StateSpace`] on caller buffers
//!   (sample-major, no allocation per sample; direct and lifted kernels); `series`,
//!   `parallel`, `feedback` and `one_minus` interconnect MIMO state space (SISO is the
//!   1 × 1 case); `dc_gain_matrix`, `dc_gain_conditioning`, `frequency_response` (one
//!   Hessenberg form, O(n²) per frequency) and `singular_values_over_frequency` analyse it.
//! - [`ContinuousTfm`], [`DiscreteTfm`]: p × m transfer matrices, each element a SISO
//!   transfer function with its own dead time; ZOH and its inverse element by element,
//!   and [`DiscreteTfm::to_ss`], one compact realisation (a shift register per input);
//!   [`StateSpace::minreal`] removes what does not reach the input–output behaviour
//!   (a system that is not stable through its image on a larger circle), and
//!   [`DiscreteTf::minreal`] the near pole–zero cancellations of a transfer function.
//!
//! Conversions go both ways (controllable canonical realisation, scipy's `tf2ss`;
//! numerator from Markov parameters and denominator from the eigenvalues), with poles,
//! zeros, DC gain and stability. [`ContinuousTf::zoh`] is the exact zero-order hold by the
//! matrix exponential of the augmented matrix [[A, B], [0, 0]], a dead time that is not a
//! multiple of the sample time included (MATLAB's `c2d`); [`ContinuousTf::tustin`] is the
//! bilinear transform.
//!
//! # Sizes
//! Every value that sizes an allocation or a dense computation is bounded, with a typed
//! error: delays by [`MAX_DELAY_SAMPLES`], dense realisations (and the ZOH's matrix
//! exponential) by [`MAX_DENSE_ORDER`] states, roots by [`MAX_ROOT_ORDER`]. A transfer
//! function's delay is never realised as states for simulation: [`DiscreteTf::filter`]
//! shifts the input, [`TfSimulator`] runs a delay line (O(d) memory, O(1) per sample).
//! Stability of a transfer function is the Schur–Cohn test ([`poly::is_schur_stable`]),
//! O(n²) and without roots.
//!
//! # Timing convention
//! At sample k the output y(k) is measured, then u(k) is computed and held over [k, k+1).
//! Plants and models are strictly proper after ZOH, so y(k) depends on u(k−1) and
//! earlier. All simulation here follows it: y(k) = C x(k) + D u(k), x(k+1) = A x(k) + B u(k).
//!
//! # Example
//! The paper's controller model 3.04/(63.1 s + 1) at ts = 15 s, and its step response:
//! ```
//! use nomsens_lti::ContinuousTf;
//!
//! let g = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])?;
//! let gd = g.zoh(15.0)?;
//! // y(k) = 0.7884 y(k−1) + 0.6432 u(k−1): one sample of delay from the hold.
//! assert_eq!(gd.delay(), 1);
//! let step = gd.step(60);
//! println!("{:?}", &step[..5]);
//! assert_eq!(step[0], 0.0);
//! assert!((gd.den()[1] + (-15.0f64 / 63.1).exp()).abs() < 1e-15);
//! assert!((step[59] - 3.04).abs() < 1e-5);
//! # Ok::<(), nomsens_lti::Error>(())
//! ```
#![deny(missing_docs)]

mod bounds;
mod connect;
mod d2c;
mod discretize;
mod error;
mod freq;
mod minreal;
pub mod poly;
mod sim;
mod singular;
mod ss;
mod tf;
mod tfm;

pub use bounds::{MAX_DELAY_SAMPLES, MAX_DENSE_ORDER, MAX_ROOT_ORDER};
pub use discretize::{Method, split_dead_time, zoh_matrices};
pub use error::{Error, Result, number_text, radius_text};
pub use freq::{DcGainConditioning, SingularValueRange};
pub use minreal::MINREAL_TOLERANCE;
pub use nalgebra::{Complex, DMatrix};
pub use sim::{
    BLOCKED_MIN_STATES, LiftedSiso, MIMO_FIXED_MAX_STATES, MimoKernel, MimoSimulator, TfSimulator,
};
pub use singular::{singular_value_extremes, singular_values, svd};
pub use ss::{Continuous, ContinuousSs, Discrete, DiscreteSs, StateSpace, TimeDomain};
pub use tf::{Bode, ContinuousTf, DiscreteTf};
pub use tfm::{ContinuousElement, ContinuousTfm, DiscreteElement, DiscreteTfm};
