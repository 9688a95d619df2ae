//! Seeded noise sequences for disturbance and measurement-noise experiments.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::{Error, Result};

/// `n_samples` of zero-mean Gaussian white noise with the given standard deviation, from
/// `ChaCha8Rng::seed_from_u64(seed)`: the same seed gives the same sequence everywhere.
pub fn gaussian_noise(n_samples: usize, standard_deviation: f64, seed: u64) -> Result<Vec<f64>> {
    if !(standard_deviation.is_finite() && standard_deviation >= 0.0) {
        return Err(Error::InvalidStandardDeviation {
            value: standard_deviation,
        });
    }
    let normal =
        Normal::new(0.0, standard_deviation).map_err(|_| Error::InvalidStandardDeviation {
            value: standard_deviation,
        })?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Ok((0..n_samples).map(|_| normal.sample(&mut rng)).collect())
}
