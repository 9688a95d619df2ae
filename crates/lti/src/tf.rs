//! Transfer functions: continuous in descending powers of s with a dead time in
//! seconds, discrete in ascending powers of z⁻¹ with an integer delay in samples.

use nalgebra::{Complex, DMatrix};

use crate::error::{check_finite, check_sample_time};
use crate::poly;
use crate::ss::{Continuous, ContinuousSs, Discrete, DiscreteSs, StateSpace};
use crate::{Error, Result};

/// Validates a denominator: non-empty, finite, not all zero, leading coefficient non-zero.
fn check_den(den: &[f64]) -> Result<()> {
    if den.is_empty() {
        return Err(Error::EmptyPolynomial { field: "den" });
    }
    check_finite("den", den)?;
    if den.iter().all(|&c| c == 0.0) {
        return Err(Error::ZeroPolynomial { field: "den" });
    }
    if den[0] == 0.0 {
        return Err(Error::LeadingZero { field: "den" });
    }
    Ok(())
}

fn check_num(num: &[f64]) -> Result<()> {
    if num.is_empty() {
        return Err(Error::EmptyPolynomial { field: "num" });
    }
    check_finite("num", num)
}

/// A continuous transfer function G(s) = num(s)/den(s)·e^(−τs).
///
/// `num` and `den` are in descending powers of s, as in MATLAB's `tf` and scipy;
/// `dead_time` τ is in seconds (an input delay).
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousTf {
    num: Vec<f64>,
    den: Vec<f64>,
    dead_time: f64,
}

impl ContinuousTf {
    /// A delay-free continuous transfer function.
    ///
    /// Leading zeros of `num` are dropped; `den[0]` must be non-zero. Improper
    /// transfer functions are representable, but cannot be realised or discretised.
    pub fn new(num: Vec<f64>, den: Vec<f64>) -> Result<Self> {
        check_num(&num)?;
        check_den(&den)?;
        let num = match poly::trim_leading_zeros(&num) {
            [] => vec![0.0],
            trimmed => trimmed.to_vec(),
        };
        Ok(Self {
            num,
            den,
            dead_time: 0.0,
        })
    }

    /// The same system with an input dead time in seconds (non-negative, finite).
    pub fn with_dead_time(mut self, dead_time: f64) -> Result<Self> {
        if !(dead_time.is_finite() && dead_time >= 0.0) {
            return Err(Error::InvalidDeadTime { value: dead_time });
        }
        self.dead_time = dead_time;
        Ok(self)
    }

    /// Numerator, descending powers of s.
    pub fn num(&self) -> &[f64] {
        &self.num
    }
    /// Denominator, descending powers of s.
    pub fn den(&self) -> &[f64] {
        &self.den
    }
    /// Dead time in seconds.
    pub fn dead_time(&self) -> f64 {
        self.dead_time
    }
    /// Degree of the denominator (the order of a minimal realisation without cancellations).
    pub fn order(&self) -> usize {
        self.den.len() - 1
    }
    /// True when deg num ≤ deg den.
    pub fn is_proper(&self) -> bool {
        self.num.len() <= self.den.len()
    }
    /// True when deg num < deg den.
    pub fn is_strictly_proper(&self) -> bool {
        self.num.len() < self.den.len() || self.num.iter().all(|&c| c == 0.0)
    }

    fn require_proper(&self) -> Result<()> {
        if self.is_proper() {
            Ok(())
        } else {
            Err(Error::Improper {
                num_degree: self.num.len() - 1,
                den_degree: self.den.len() - 1,
            })
        }
    }

    /// Poles: roots of the denominator.
    pub fn poles(&self) -> Result<Vec<Complex<f64>>> {
        poly::roots(&self.den, "den")
    }
    /// Zeros: roots of the numerator (the dead time adds none).
    pub fn zeros(&self) -> Result<Vec<Complex<f64>>> {
        poly::roots(&self.num, "num")
    }
    /// Steady-state gain num(0)/den(0); infinite for an integrating system.
    pub fn dc_gain(&self) -> f64 {
        let n = *self.num.last().unwrap_or(&0.0);
        let d = *self.den.last().unwrap_or(&0.0);
        n / d
    }
    /// True when every pole has a negative real part.
    pub fn is_stable(&self) -> Result<bool> {
        Ok(self.poles()?.iter().all(|p| p.re < 0.0))
    }

    /// The controllable canonical realisation of the rational part (scipy's `tf2ss`).
    ///
    /// The dead time is not a state-space quantity: discretisation handles it.
    pub fn to_ss(&self) -> Result<ContinuousSs> {
        self.require_proper()?;
        let (a, b, c, d) = controllable_canonical(&self.num, &self.den);
        StateSpace::new(a, b, c, d, Continuous)
    }

    /// Frequency response G(jω)·e^(−jωτ) at angular frequencies in rad/s.
    pub fn freq_response(&self, omegas: &[f64]) -> Vec<Complex<f64>> {
        omegas
            .iter()
            .map(|&w| {
                let s = Complex::new(0.0, w);
                let delay = Complex::new(0.0, -w * self.dead_time).exp();
                poly::eval_descending(&self.num, s) / poly::eval_descending(&self.den, s) * delay
            })
            .collect()
    }

    /// Magnitude and unwrapped phase for a Bode plot, at frequencies in rad/s.
    pub fn bode(&self, omegas: &[f64]) -> Bode {
        Bode::from_response(omegas, &self.freq_response(omegas))
    }
}

/// The controllable canonical form of num/den (descending powers), scipy's `tf2ss`:
/// A's first row is −den[1..]/den[0], B = e₁, C = num − num₀·den (normalised), D = num₀.
fn controllable_canonical(
    num: &[f64],
    den: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = den.len() - 1;
    let lead = den[0];
    let den: Vec<f64> = den.iter().map(|c| c / lead).collect();
    let mut padded = vec![0.0; den.len() - num.len()];
    padded.extend(num.iter().map(|c| c / lead));
    let d0 = padded[0];
    let mut a = DMatrix::zeros(n, n);
    for j in 0..n {
        a[(0, j)] = -den[j + 1];
    }
    for i in 1..n {
        a[(i, i - 1)] = 1.0;
    }
    let mut b = DMatrix::zeros(n, 1);
    if n > 0 {
        b[(0, 0)] = 1.0;
    }
    let c = DMatrix::from_fn(1, n, |_, j| padded[j + 1] - d0 * den[j + 1]);
    let d = DMatrix::from_element(1, 1, d0);
    (a, b, c, d)
}

/// A discrete transfer function H(z) = z^(−d)·num(z⁻¹)/den(z⁻¹).
///
/// `num` and `den` are in ascending powers of z⁻¹ (`num[0] + num[1] z⁻¹ + …`), as in
/// MATLAB's `filt` and scipy's `lfilter`; `delay` d is a whole number of samples.
/// The denominator is stored monic (`den[0] = 1`). The difference equation is
/// `y(k) = Σᵢ num[i]·u(k − d − i) − Σ_{j≥1} den[j]·y(k − j)`.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteTf {
    num: Vec<f64>,
    den: Vec<f64>,
    delay: usize,
    domain: Discrete,
}

impl DiscreteTf {
    /// A discrete transfer function with sample time `sample_time` in seconds.
    ///
    /// `den[0]` must be non-zero; both polynomials are divided by it.
    pub fn new(num: Vec<f64>, den: Vec<f64>, sample_time: f64) -> Result<Self> {
        check_num(&num)?;
        check_den(&den)?;
        let domain = Discrete::new(check_sample_time(sample_time)?)?;
        let lead = den[0];
        let num: Vec<f64> = num.iter().map(|c| c / lead).collect();
        let den: Vec<f64> = den.iter().map(|c| c / lead).collect();
        // Dividing by a tiny den[0] can overflow coefficients that were finite.
        check_finite("num (divided by den[0])", &num)?;
        check_finite("den (divided by den[0])", &den)?;
        Ok(Self {
            num,
            den,
            delay: 0,
            domain,
        })
    }

    /// The same system with an extra input delay of `delay` samples (added to any present,
    /// saturating). Discretisation bounds delays from dead times by [`crate::MAX_DELAY_SAMPLES`].
    pub fn with_delay(mut self, delay: usize) -> Self {
        self.delay = self.delay.saturating_add(delay);
        self
    }

    /// A static gain.
    pub fn gain(k: f64, sample_time: f64) -> Result<Self> {
        Self::new(vec![k], vec![1.0], sample_time)
    }

    /// The pure delay z^(−d).
    pub fn delay_only(delay: usize, sample_time: f64) -> Result<Self> {
        Ok(Self::gain(1.0, sample_time)?.with_delay(delay))
    }

    /// Numerator, ascending powers of z⁻¹ (after normalisation by the original `den[0]`).
    pub fn num(&self) -> &[f64] {
        &self.num
    }
    /// Monic denominator, ascending powers of z⁻¹.
    pub fn den(&self) -> &[f64] {
        &self.den
    }
    /// Input delay in samples.
    pub fn delay(&self) -> usize {
        self.delay
    }
    /// Sample time in seconds.
    pub fn sample_time(&self) -> f64 {
        self.domain.sample_time()
    }
    /// The time domain.
    pub fn domain(&self) -> Discrete {
        self.domain
    }

    /// The numerator with the delay folded in: z^(−d)·num as one polynomial in z⁻¹.
    ///
    /// Fails when the delay exceeds [`crate::MAX_DELAY_SAMPLES`] (the result holds one
    /// coefficient per sample of delay).
    pub fn delayed_num(&self) -> Result<Vec<f64>> {
        crate::bounds::check_delay_samples(self.delay)?;
        Ok(poly::shift_ascending(&self.num, self.delay))
    }

    /// The state dimension of the direct-form realisation: max(d + nb, na).
    pub fn order(&self) -> usize {
        self.delay
            .saturating_add(self.num.len())
            .max(self.den.len())
            - 1
    }

    /// True when the output at sample k does not depend on u(k).
    pub fn is_strictly_proper(&self) -> bool {
        self.delay > 0 || self.num[0] == 0.0
    }

    /// Numerator and denominator as polynomials in descending powers of z, equally long
    /// (the dense form of a realisation; bounded by [`crate::MAX_DENSE_ORDER`]).
    fn z_polynomials(&self, operation: &'static str) -> Result<(Vec<f64>, Vec<f64>)> {
        crate::bounds::check_order(operation, self.order(), crate::MAX_DENSE_ORDER)?;
        let mut num = self.delayed_num()?;
        let mut den = self.den.clone();
        let len = num.len().max(den.len());
        num.resize(len, 0.0);
        den.resize(len, 0.0);
        Ok((num, den))
    }

    /// Poles, including those at z = 0 that the delay brings (the denominator's roots,
    /// then one zero per state of the delay).
    ///
    /// Fails above denominator degree [`crate::MAX_ROOT_ORDER`] or delay
    /// [`crate::MAX_DELAY_SAMPLES`].
    pub fn poles(&self) -> Result<Vec<Complex<f64>>> {
        crate::bounds::check_delay_samples(self.delay)?;
        let mut poles = self.den_roots()?;
        poles.resize(self.order(), Complex::new(0.0, 0.0));
        Ok(poles)
    }

    /// The roots of the denominator in z (without the delay's poles at the origin).
    fn den_roots(&self) -> Result<Vec<Complex<f64>>> {
        // Ascending powers of z⁻¹ read as descending powers of z: den(z)·z^(−n_a).
        poly::roots(&self.den, "den")
    }

    /// Zeros, including those at z = 0 when the numerator is shorter than the state
    /// dimension (the numerator's roots, then the zeros at the origin).
    ///
    /// Fails above numerator degree [`crate::MAX_ROOT_ORDER`] or delay
    /// [`crate::MAX_DELAY_SAMPLES`].
    pub fn zeros(&self) -> Result<Vec<Complex<f64>>> {
        crate::bounds::check_delay_samples(self.delay)?;
        let lead = self.num.iter().take_while(|&&c| c == 0.0).count();
        if lead == self.num.len() {
            return Ok(Vec::new());
        }
        // Leading zeros of num are more delay: they shift the numerator, adding no zero.
        let mut zeros = poly::roots(&self.num[lead..], "num")?;
        let at_origin = self.order() + 1 - self.delay - self.num.len();
        zeros.resize(zeros.len() + at_origin, Complex::new(0.0, 0.0));
        Ok(zeros)
    }
    /// Steady-state gain H(1) = Σ num / Σ den; infinite for an integrator.
    pub fn dc_gain(&self) -> f64 {
        self.num.iter().sum::<f64>() / self.den.iter().sum::<f64>()
    }
    /// How many times (1 − z⁻¹) divides the denominator: the poles at z = 1 (integrators),
    /// each accepted when the polynomial's value at z = 1 is within rounding (64 ε times
    /// the sum of its coefficients' moduli, that sum's error bound).
    pub fn poles_at_one(&self) -> usize {
        deflated_at_one(&self.den).0
    }
    /// (1 − z⁻¹)·H by its numerator: the rate of a system without an integrator (its
    /// numerator convolved with 1 − z⁻¹, the denominator and delay kept).
    pub fn differenced(&self) -> Self {
        let num: Vec<f64> = (0..=self.num.len())
            .map(|k| {
                self.num.get(k).copied().unwrap_or(0.0)
                    - k.checked_sub(1).map_or(0.0, |l| self.num[l])
            })
            .collect();
        Self {
            num,
            den: self.den.clone(),
            delay: self.delay,
            domain: self.domain,
        }
    }
    /// The rate (1 − z⁻¹)·H of a system with exactly one pole at z = 1 (an integrating
    /// channel, such as a level): its denominator divided by (1 − z⁻¹), the numerator and
    /// delay kept. Its step response is H's impulse response. `None` unless H has exactly
    /// one pole at one.
    pub fn rate(&self) -> Option<Self> {
        match deflated_at_one(&self.den) {
            (1, quotient) => Some(Self {
                num: self.num.clone(),
                den: quotient,
                delay: self.delay,
                domain: self.domain,
            }),
            _ => None,
        }
    }
    /// The largest pole modulus (the delay's poles at the origin do not count), from the
    /// denominator's roots; fails above degree [`crate::MAX_ROOT_ORDER`].
    pub fn spectral_radius(&self) -> Result<f64> {
        Ok(self
            .den_roots()?
            .iter()
            .map(|p| p.norm())
            .fold(0.0, f64::max))
    }
    /// True when every pole lies strictly inside the unit circle: the Schur–Cohn test on
    /// the denominator ([`poly::is_schur_stable`]), O(n²) and without roots, so it has no
    /// order bound and any delay is stable. The `Result` is kept for compatibility; this
    /// never fails.
    pub fn is_stable(&self) -> Result<bool> {
        Ok(poly::is_schur_stable(&self.den))
    }

    /// The controllable canonical realisation, the delay absorbed into states.
    ///
    /// Fails with [`Error::OrderTooHigh`] above [`crate::MAX_DENSE_ORDER`] states (delay
    /// included): a long delay is simulated as a delay line, never realised densely.
    pub fn to_ss(&self) -> Result<DiscreteSs> {
        let (num, den) = self.z_polynomials("a state-space realisation")?;
        let (a, b, c, d) = controllable_canonical(&num, &den);
        StateSpace::new(a, b, c, d, self.domain)
    }

    /// The observer canonical realisation, the delay absorbed into states: the
    /// state-space form of direct form II transposed (A's first column is −a, its
    /// superdiagonal ones, B = b − a·b_0, C = e₁ᵀ, D = b_0).
    ///
    /// Its states are partial sums of the output, so they stay on the output's scale,
    /// where the controllable canonical form's states are the input filtered by 1/den,
    /// which for high orders with slow poles is many orders of magnitude larger than the
    /// output and loses digits when the numerator recombines it. Fails with
    /// [`Error::OrderTooHigh`] above [`crate::MAX_DENSE_ORDER`] states.
    pub fn to_observer_ss(&self) -> Result<DiscreteSs> {
        crate::bounds::check_order(
            "a state-space realisation",
            self.order(),
            crate::MAX_DENSE_ORDER,
        )?;
        let n = self.order();
        let mut b = self.delayed_num()?;
        b.resize(n + 1, 0.0);
        let mut a = self.den.clone();
        a.resize(n + 1, 0.0);
        let b0 = b[0];
        let a_mat = DMatrix::from_fn(n, n, |i, j| {
            if j == 0 {
                -a[i + 1]
            } else if j == i + 1 {
                1.0
            } else {
                0.0
            }
        });
        let b_mat = DMatrix::from_fn(n, 1, |i, _| b[i + 1] - a[i + 1] * b0);
        let c_mat = DMatrix::from_fn(1, n, |_, j| if j == 0 { 1.0 } else { 0.0 });
        StateSpace::new(
            a_mat,
            b_mat,
            c_mat,
            DMatrix::from_element(1, 1, b0),
            self.domain,
        )
    }

    /// Frequency response H(e^(jωts)) at angular frequencies in rad/s.
    pub fn freq_response(&self, omegas: &[f64]) -> Vec<Complex<f64>> {
        let ts = self.sample_time();
        omegas
            .iter()
            .map(|&w| {
                let zinv = Complex::new(0.0, -w * ts).exp();
                // e^(−jωts·d) directly: a power by repeated products would need d as u32.
                let delay = Complex::new(0.0, -w * ts * self.delay as f64).exp();
                poly::eval_ascending(&self.num, zinv) / poly::eval_ascending(&self.den, zinv)
                    * delay
            })
            .collect()
    }

    /// Magnitude and unwrapped phase for a Bode plot, at frequencies in rad/s.
    pub fn bode(&self, omegas: &[f64]) -> Bode {
        Bode::from_response(omegas, &self.freq_response(omegas))
    }

    /// Moves leading zeros of the numerator into the delay, and drops trailing zeros:
    /// the form MATLAB displays, `z^(-d) * (...)`.
    pub fn normalized(&self) -> Self {
        let lead = self.num.iter().take_while(|&&c| c == 0.0).count();
        if lead == self.num.len() {
            return Self {
                num: vec![0.0],
                den: vec![1.0],
                delay: 0,
                domain: self.domain,
            };
        }
        Self {
            num: poly::trim_trailing_zeros(&self.num[lead..]).to_vec(),
            den: poly::trim_trailing_zeros(&self.den).to_vec(),
            delay: self.delay.saturating_add(lead),
            domain: self.domain,
        }
    }

    pub(crate) fn from_parts(num: Vec<f64>, den: Vec<f64>, delay: usize, domain: Discrete) -> Self {
        let lead = den[0];
        Self {
            num: num.iter().map(|c| c / lead).collect(),
            den: den.iter().map(|c| c / lead).collect(),
            delay,
            domain,
        }
    }
}

impl StateSpace<Continuous> {
    /// The transfer function of a SISO system (no dead time).
    pub fn to_tf(&self) -> Result<ContinuousTf> {
        let (num, den) = self.siso_polynomials()?;
        ContinuousTf::new(num, den)
    }
}

impl StateSpace<Discrete> {
    /// The transfer function of a SISO system, in z⁻¹, with zero delay.
    pub fn to_tf(&self) -> Result<DiscreteTf> {
        let (num, den) = self.siso_polynomials()?;
        Ok(DiscreteTf::from_parts(num, den, 0, self.domain()))
    }

    /// Frequency response C (zI − A)⁻¹ B + D at z = e^(jωts), ω in rad/s (SISO).
    pub fn freq_response(&self, omegas: &[f64]) -> Result<Vec<Complex<f64>>> {
        self.require_siso("freq_response")?;
        let ts = self.sample_time();
        Ok(omegas
            .iter()
            .map(|&w| self.eval_siso(Complex::new(0.0, w * ts).exp()))
            .collect())
    }
}

impl StateSpace<Continuous> {
    /// Frequency response C (jωI − A)⁻¹ B + D, ω in rad/s (SISO).
    pub fn freq_response(&self, omegas: &[f64]) -> Result<Vec<Complex<f64>>> {
        self.require_siso("freq_response")?;
        Ok(omegas
            .iter()
            .map(|&w| self.eval_siso(Complex::new(0.0, w)))
            .collect())
    }
}

/// Magnitude (absolute, not dB) and phase (degrees, unwrapped) over frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Bode {
    /// Angular frequencies in rad/s.
    pub omega: Vec<f64>,
    /// |H(jω)|.
    pub magnitude: Vec<f64>,
    /// arg H(jω) in degrees, unwrapped along the frequency axis.
    pub phase_deg: Vec<f64>,
}

impl Bode {
    /// Magnitude and unwrapped phase of a sampled frequency response.
    pub fn from_response(omegas: &[f64], response: &[Complex<f64>]) -> Self {
        let magnitude = response.iter().map(|h| h.norm()).collect();
        let mut phase_deg: Vec<f64> = Vec::with_capacity(response.len());
        let mut offset = 0.0;
        let mut previous: Option<f64> = None;
        for h in response {
            let raw = h.arg().to_degrees();
            if let Some(prev) = previous {
                let mut candidate = raw + offset;
                while candidate - prev > 180.0 {
                    offset -= 360.0;
                    candidate -= 360.0;
                }
                while candidate - prev < -180.0 {
                    offset += 360.0;
                    candidate += 360.0;
                }
            }
            let value = raw + offset;
            previous = Some(value);
            phase_deg.push(value);
        }
        Self {
            omega: omegas.to_vec(),
            magnitude,
            phase_deg,
        }
    }

    /// Magnitude in decibels, 20·log10|H|.
    pub fn magnitude_db(&self) -> Vec<f64> {
        self.magnitude.iter().map(|m| 20.0 * m.log10()).collect()
    }
}

/// The number of times (1 − z⁻¹) divides the monic `den` (ascending powers of z⁻¹) within
/// rounding, and the quotient: synthetic division, whose quotient coefficients are the
/// partial sums.
fn deflated_at_one(den: &[f64]) -> (usize, Vec<f64>) {
    let mut poly = den.to_vec();
    let mut count = 0;
    while poly.len() > 1 {
        let value: f64 = poly.iter().sum();
        let size: f64 = poly.iter().map(|c| c.abs()).sum();
        if value.abs() > 64.0 * f64::EPSILON * size {
            break;
        }
        let mut acc = 0.0;
        poly = poly[..poly.len() - 1]
            .iter()
            .map(|c| {
                acc += c;
                acc
            })
            .collect();
        count += 1;
    }
    (count, poly)
}
