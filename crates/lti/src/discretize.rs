//! Discretisation: exact zero-order hold (with fractional dead time) and Tustin.

use nalgebra::DMatrix;

use crate::bounds::{MAX_DELAY_SAMPLES, MAX_DENSE_ORDER, check_order};
use crate::error::{check_finite, check_sample_time};
use crate::poly;
use crate::ss::{Continuous, ContinuousSs, Discrete, DiscreteSs, StateSpace};
use crate::tf::{ContinuousTf, DiscreteTf};
use crate::{Error, Result};

/// A discretisation method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Method {
    /// Zero-order hold on the input: exact for piecewise-constant inputs (MATLAB's
    /// `c2d(sys, ts, 'zoh')`, scipy's `cont2discrete(..., method='zoh')`).
    Zoh,
    /// The bilinear (Tustin) transform s = (2/ts)·(z − 1)/(z + 1).
    Tustin,
}

/// Relative tolerance under which τ/ts counts as a whole number of samples, so that
/// 0.3 s at 0.1 s is three samples despite 0.3/0.1 = 2.9999999999999996.
const WHOLE_SAMPLES_RTOL: f64 = 1e-9;

fn check_delay(dead_time: f64, sample_time: f64, whole: usize) -> Result<()> {
    if whole > MAX_DELAY_SAMPLES {
        return Err(Error::DelayTooLong {
            dead_time,
            sample_time,
            samples: whole,
            max: MAX_DELAY_SAMPLES,
        });
    }
    Ok(())
}

/// Splits a dead time into whole samples and a fractional remainder in seconds, 0 ≤ rem < ts.
pub fn split_dead_time(dead_time: f64, sample_time: f64) -> (usize, f64) {
    let q = dead_time / sample_time;
    let nearest = q.round();
    if (q - nearest).abs() <= WHOLE_SAMPLES_RTOL * q.max(1.0) {
        return (nearest as usize, 0.0);
    }
    let whole = q.floor();
    (whole as usize, dead_time - whole * sample_time)
}

/// Φ = e^(A h) and Γ = ∫₀ʰ e^(Aσ) dσ · B from one matrix exponential of the
/// augmented matrix [[A, B], [0, 0]]·h (Van Loan's construction).
pub fn zoh_matrices(a: &DMatrix<f64>, b: &DMatrix<f64>, h: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let m = b.ncols();
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * h));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * h));
    let e = exp_of_any_norm(aug);
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

/// The 1-norm bound above which [`exp_of_any_norm`] scales the matrix itself.
const EXP_SELF_SCALING_NORM: f64 = 1e20;

/// e^M, also for a matrix whose norm is beyond what nalgebra's `exp` survives.
///
/// nalgebra sizes its scaling and squaring from norm estimates of powers of M up to M¹³,
/// which overflow to infinity once ‖M‖ passes about 1e23, and it then squares u64::MAX
/// times: `nomsens discretize` hung on den = [-9.125, 0.625, -1e308] (found by fuzzing).
/// Beyond [`EXP_SELF_SCALING_NORM`] M is scaled by a power of two (exactly) to norm at most
/// 1 first and the result squared back; below it, nalgebra alone, as before. An infinite or
/// NaN entry gives a NaN matrix, which the state-space constructor then rejects.
fn exp_of_any_norm(m: DMatrix<f64>) -> DMatrix<f64> {
    let norm = m.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
    if m.iter().any(|x| !x.is_finite()) || !norm.is_finite() {
        return DMatrix::from_element(m.nrows(), m.ncols(), f64::NAN);
    }
    if norm <= EXP_SELF_SCALING_NORM {
        return m.exp();
    }
    // norm ≤ f64::MAX < 2^1024, so at most 1024 squarings.
    let squarings = norm.log2().ceil() as i32;
    let mut e = (m * 2f64.powi(-squarings)).exp();
    for _ in 0..squarings {
        e = &e * &e;
    }
    e
}

impl StateSpace<Continuous> {
    /// Exact ZOH discretisation at `sample_time` seconds: Φ = e^(A ts), Γ = ∫ e^(Aσ)dσ B,
    /// C and D unchanged. Fails above [`MAX_DENSE_ORDER`] states.
    pub fn zoh(&self, sample_time: f64) -> Result<DiscreteSs> {
        let domain = Discrete::new(sample_time)?;
        check_order("ZOH discretisation", self.n_states(), MAX_DENSE_ORDER)?;
        let (phi, gamma) = zoh_matrices(self.a(), self.b(), sample_time);
        StateSpace::new(phi, gamma, self.c().clone(), self.d().clone(), domain)
    }

    /// Tustin (bilinear) discretisation, scipy's `cont2discrete(..., method='bilinear')`:
    /// with M = I − A·ts/2, Ad = M⁻¹(I + A·ts/2), Bd = M⁻¹B·ts, Cd = C M⁻¹, Dd = D + C Bd/2.
    pub fn tustin(&self, sample_time: f64) -> Result<DiscreteSs> {
        let domain = Discrete::new(sample_time)?;
        let n = self.n_states();
        let half = 0.5 * sample_time;
        let id = DMatrix::<f64>::identity(n, n);
        let m = &id - self.a() * half;
        let lu = m.clone().lu();
        let singular = || Error::SingularTustin {
            pole: 2.0 / sample_time,
        };
        let ad = lu.solve(&(&id + self.a() * half)).ok_or_else(singular)?;
        let bd = lu.solve(&(self.b() * sample_time)).ok_or_else(singular)?;
        let cd = m
            .transpose()
            .lu()
            .solve(&self.c().transpose())
            .ok_or_else(singular)?
            .transpose();
        let dd = self.d() + self.c() * &bd * 0.5;
        StateSpace::new(ad, bd, cd, dd, domain)
    }
}

impl ContinuousTf {
    /// Discretises with the given method at `sample_time` seconds.
    pub fn discretize(&self, sample_time: f64, method: Method) -> Result<DiscreteTf> {
        match method {
            Method::Zoh => self.zoh(sample_time),
            Method::Tustin => self.tustin(sample_time),
        }
    }

    /// Exact ZOH discretisation, dead time included, as MATLAB's `c2d` does.
    ///
    /// The dead time τ = d·ts + τ′ (0 ≤ τ′ < ts) becomes d whole samples of delay plus,
    /// when τ′ > 0, one extra state holding u(k−1): over a sample the plant sees u(k−1)
    /// for τ′ seconds, then u(k), so
    /// x(k+1) = Φ x(k) + Φ(ts−τ′)Γ(τ′)·u(k−1) + Γ(ts−τ′)·u(k) and y(k) = C x(k) + D u(k−1).
    /// The result is normalised: leading zeros of the numerator are moved into the delay.
    ///
    /// Fails with [`Error::OrderTooHigh`] above [`MAX_DENSE_ORDER`] states (the matrix
    /// exponential is dense, O(n³)), with [`Error::DelayTooLong`] above
    /// [`MAX_DELAY_SAMPLES`] samples of dead time, and with [`Error::SampleTimeTooShort`]
    /// when the model is stable but its discrete denominator is not (the poles e^(p·ts)
    /// have rounded to 1 or beyond, because ts is tiny against the time constants) or the
    /// model is not zero but its ZOH is (Γ has underflowed).
    pub fn zoh(&self, sample_time: f64) -> Result<DiscreteTf> {
        let ts = check_sample_time(sample_time)?;
        check_order("ZOH discretisation", self.order(), MAX_DENSE_ORDER)?;
        let discrete = self.zoh_unchecked(ts)?;
        // Coefficients near the largest f64 can overflow on the way (num = [1e308] over a
        // fourth-order den gave NaN: found by fuzzing `nomsens discretize`).
        check_finite("the ZOH numerator", discrete.num())?;
        check_finite("the ZOH denominator", discrete.den())?;
        // A non-zero model whose ZOH is zero has had Γ underflow: ts is far too short.
        if discrete.num().iter().all(|&c| c == 0.0) && self.num().iter().any(|&c| c != 0.0) {
            return Err(self.sample_time_too_short(ts));
        }
        // A stable model whose ZOH is not stable has had e^(p·ts) round to 1 or beyond.
        if !crate::poly::is_schur_stable(discrete.den()) && self.is_stable().unwrap_or(false) {
            return Err(self.sample_time_too_short(ts));
        }
        Ok(discrete)
    }

    /// The error for a sample time too short for this model's time constants, with the
    /// slowest and fastest of them (NaN when the poles cannot be computed).
    fn sample_time_too_short(&self, ts: f64) -> Error {
        let poles = self.poles().unwrap_or_default();
        if poles.is_empty() {
            return Error::SampleTimeTooShort {
                sample_time: ts,
                slowest_time_constant: f64::NAN,
                fastest_time_constant: f64::NAN,
            };
        }
        let slowest = poles
            .iter()
            .map(|p| p.re.abs())
            .fold(f64::INFINITY, f64::min);
        let fastest = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
        Error::SampleTimeTooShort {
            sample_time: ts,
            slowest_time_constant: 1.0 / slowest,
            fastest_time_constant: 1.0 / fastest,
        }
    }

    fn zoh_unchecked(&self, ts: f64) -> Result<DiscreteTf> {
        let ct = self.to_ss()?;
        let (whole, frac) = split_dead_time(self.dead_time(), ts);
        check_delay(self.dead_time(), ts, whole)?;
        let (a, b, c) = (ct.a(), ct.b(), ct.c());
        let d0 = ct.d()[(0, 0)];
        let domain = Discrete::new(ts)?;
        let phi = zoh_matrices(a, b, ts).0;
        let num_of = |gamma: DMatrix<f64>, den: &[f64]| -> Result<Vec<f64>> {
            let sys = StateSpace::new(phi.clone(), gamma, c.clone(), DMatrix::zeros(1, 1), domain)?;
            Ok(sys.siso_numerator(den))
        };
        let den = poly::characteristic(&phi);
        let num = if frac == 0.0 {
            let gamma = zoh_matrices(a, b, ts).1;
            let mut num = num_of(gamma, &den)?;
            num[0] += d0;
            for (n, &dj) in num.iter_mut().zip(&den).skip(1) {
                *n += d0 * dj;
            }
            num
        } else {
            let (phi1, gamma0) = zoh_matrices(a, b, ts - frac);
            let gamma1 = &phi1 * zoh_matrices(a, b, frac).1;
            let n0 = num_of(gamma0, &den)?;
            let n1 = num_of(gamma1, &den)?;
            // z⁻¹·(N1 + D·den) from the held sample u(k−1).
            let late: Vec<f64> = n1.iter().zip(&den).map(|(n, dj)| n + d0 * dj).collect();
            poly::add_ascending(&n0, &poly::shift_ascending(&late, 1))
        };
        let discrete = DiscreteTf::from_parts(num, den, whole, domain).normalized();
        // The hold adds a sample of delay to a strictly proper model (and the fractional
        // part one more): the bound is on the delay that will be simulated.
        check_delay(self.dead_time(), ts, discrete.delay())?;
        Ok(discrete)
    }

    /// Tustin discretisation by substituting s = (2/ts)(1 − z⁻¹)/(1 + z⁻¹).
    ///
    /// A dead time must be a whole number of samples; a fractional one is an error
    /// (MATLAB would approximate it by a Thiran filter).
    pub fn tustin(&self, sample_time: f64) -> Result<DiscreteTf> {
        let ts = check_sample_time(sample_time)?;
        if !self.is_proper() {
            return Err(Error::Improper {
                num_degree: self.num().len() - 1,
                den_degree: self.den().len() - 1,
            });
        }
        check_order("Tustin discretisation", self.order(), MAX_DENSE_ORDER)?;
        let (whole, frac) = split_dead_time(self.dead_time(), ts);
        check_delay(self.dead_time(), ts, whole)?;
        if frac != 0.0 {
            return Err(Error::FractionalDelay {
                method: "Tustin",
                dead_time: self.dead_time(),
                sample_time: ts,
            });
        }
        let n = self.order();
        let c = 2.0 / ts;
        // p(s) = Σ p_k s^k  ->  Σ p_k c^k (1 − w)^k (1 + w)^(n−k), w = z⁻¹.
        let substitute = |p: &[f64]| -> Vec<f64> {
            let mut out = vec![0.0; n + 1];
            for (i, &coef) in p.iter().enumerate() {
                let k = p.len() - 1 - i;
                let mut term = vec![coef * c.powi(k as i32)];
                for _ in 0..k {
                    term = poly::mul(&term, &[1.0, -1.0]);
                }
                for _ in 0..n - k {
                    term = poly::mul(&term, &[1.0, 1.0]);
                }
                out = poly::add_ascending(&out, &term);
            }
            out
        };
        let num = substitute(self.num());
        let den = substitute(self.den());
        if den[0] == 0.0 || !den[0].is_finite() {
            return Err(Error::SingularTustin { pole: c });
        }
        let domain = Discrete::new(ts)?;
        Ok(DiscreteTf::from_parts(num, den, whole, domain))
    }
}

impl ContinuousSs {
    /// Discretises with the given method at `sample_time` seconds.
    pub fn discretize(&self, sample_time: f64, method: Method) -> Result<DiscreteSs> {
        match method {
            Method::Zoh => self.zoh(sample_time),
            Method::Tustin => self.tustin(sample_time),
        }
    }
}
