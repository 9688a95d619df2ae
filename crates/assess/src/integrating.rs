//! Integrating CVs (levels, DMC's ramp CVs). With an integrating model row,
//! G0_i = (1 − z⁻¹)⁻¹·G0′_i, the model error of that row integrates too, and an FIR with a
//! Laguerre tail of pole below one cannot hold it. The matched Ivar therefore works on the
//! row's rate: the residual's difference e′_i = (1 − z⁻¹)·e_i = ΔG′_i·u + (1 − z⁻¹)·v_i
//! (each segment from rest, so that (1 − z⁻¹)⁻¹ of e′ is e again), whose model error
//! ΔG′ = (1 − z⁻¹)·ΔG settles, and the effect on the loop is S0·ΔG·u = S0′·ΔG′·u with
//! S0′ = S0·D⁻¹, D = diag(1 − z⁻¹ on the integrating CVs, 1 elsewhere). S0′ is stable
//! because S0 vanishes at z = 1 on an integrating CV's column (the loop removes a constant
//! there), and its realisation is exact and of S0's order: for a column with
//! S0_k(1) = C·(I − A)⁻¹·B_k + D_k = 0, S0_k(z)/(1 − z⁻¹) = −C·B̃ − C·A·(zI − A)⁻¹·B̃ with
//! B̃ = (I − A)⁻¹·B_k (docs/method.md §9). A constant in the rate equation is a ramp of
//! the level: an error of the MVs' operating point, which the estimator's constant takes.

use nalgebra::DMatrix;
use nomsens_lti::{DiscreteSs, DiscreteTf, StateSpace};

use crate::error::{Error, Result};
use crate::systems::{ColumnFilter, Form, NominalSensitivity, Siso};

/// The largest |S0_ik(1)| of an integrating CV's column accepted as zero, relative to
/// 1 + the column's direct term (S0's direct term is the identity for a strictly proper
/// loop). The loop's S0 vanishes there exactly, but a reduced realisation holds the zero
/// only to its reduction's accuracy (a DMC's nominal loop is accepted within 1e-3 of its
/// law, and a balanced truncation does not keep DC gains), so S0′ is formed from S0 less
/// that residue, S0_k − S0_k(1), whose effect on y0's rate is of the residue's size; a
/// column far from zero is a loop without integral action on the level, which is
/// refused.
pub const INTEGRAL_ACTION_TOLERANCE: f64 = 1e-2;

impl NominalSensitivity {
    /// The same S0 for a loop whose CVs with `integrating[i]` true integrate (one flag per
    /// CV): the matched Ivar then works on those CVs' rates (module documentation), and
    /// S0 itself, which y0 uses, is unchanged. All false is S0 as it was.
    ///
    /// # Errors
    /// [`Error::ChannelCount`] without one flag per CV; [`Error::NoIntegralAction`] when
    /// S0's column of an integrating CV does not vanish at z = 1 (within
    /// [`INTEGRAL_ACTION_TOLERANCE`]); [`Error::NotSiso`] for an S0 given element by
    /// element.
    pub fn with_integrating_outputs(mut self, integrating: &[bool]) -> Result<Self> {
        if integrating.len() != self.n_channels() {
            return Err(Error::ChannelCount {
                what: "integrating CVs",
                expected: self.n_channels(),
                found: integrating.len(),
                reason: "the nominal sensitivity's channels",
            });
        }
        self.integrating = match integrating.iter().any(|&b| b) {
            true => integrating.to_vec(),
            false => Vec::new(),
        };
        self.estimator_column_filters()?;
        Ok(self)
    }

    /// Per CV, whether it integrates (all false unless
    /// [`NominalSensitivity::with_integrating_outputs`] said so).
    pub fn integrating_outputs(&self) -> Vec<bool> {
        match self.integrating.is_empty() {
            true => vec![false; self.n_channels()],
            false => self.integrating.clone(),
        }
    }

    /// S0′ = S0·D⁻¹ applied to p channels from zero state (D = 1 − z⁻¹ on the integrating
    /// CVs, 1 on the others): what the matched Ivar's estimate filters an integrating
    /// CV's rate with. On the rates (1 − z⁻¹)·x of signals x from rest it is S0·x.
    ///
    /// # Errors
    /// [`Error::ChannelCount`] without one input per channel, [`Error::LengthMismatch`]
    /// for inputs of different lengths, and as [`NominalSensitivity::with_integrating_outputs`].
    pub fn filter_rates(&self, inputs: &[&[f64]]) -> Result<Vec<Vec<f64>>> {
        let p = self.n_channels();
        if inputs.len() != p {
            return Err(Error::ChannelCount {
                what: "rates",
                expected: p,
                found: inputs.len(),
                reason: "the nominal sensitivity's channels",
            });
        }
        let n = inputs.first().map_or(0, |x| x.len());
        for x in inputs {
            crate::error::check_len("rate", x.len(), "the first rate", n)?;
        }
        let mut out = vec![vec![0.0; n]; p];
        let mut response = vec![0.0; n * p];
        for (mut filter, x) in self.estimator_column_filters()?.into_iter().zip(inputs) {
            filter.run(x, &mut response)?;
            for (t, sample) in response.chunks_exact(p).enumerate() {
                for (channel, v) in out.iter_mut().zip(sample) {
                    channel[t] += v;
                }
            }
        }
        Ok(out)
    }

    /// The residual `e` of CV `channel` as the estimator's equation takes it: its rate
    /// within each segment for an integrating CV ([`difference_within`]), else itself.
    pub(crate) fn equation_of(
        &self,
        channel: usize,
        mut e: Vec<f64>,
        segments: &[usize],
    ) -> Vec<f64> {
        if self.integrates(channel) {
            difference_within(&mut e, segments);
        }
        e
    }

    /// Whether CV `channel` integrates.
    pub(crate) fn integrates(&self, channel: usize) -> bool {
        self.integrating.get(channel).copied().unwrap_or(false)
    }

    /// The filters the estimator applies per CV column: S0's, and S0′ = S0·(1 − z⁻¹)⁻¹
    /// for an integrating CV (module documentation).
    pub(crate) fn estimator_column_filters(&self) -> Result<Vec<ColumnFilter>> {
        if self.integrating.is_empty() {
            return self.column_filters();
        }
        match &self.inner {
            Form::Siso(Siso::Transfer { tf, .. }) => Ok(vec![ColumnFilter::Transfer(
                nomsens_lti::TfSimulator::new(&rate_transfer(tf)?)?,
            )]),
            Form::Siso(Siso::Realised { ss, .. }) => {
                Ok(vec![ColumnFilter::realised(&rate_column(ss, 0)?)])
            }
            Form::Mimo(ss) => (0..ss.n_inputs())
                .map(|k| {
                    let column = match self.integrates(k) {
                        true => rate_column(ss, k)?,
                        false => StateSpace::new(
                            ss.a().clone(),
                            ss.b().columns(k, 1).into_owned(),
                            ss.c().clone(),
                            ss.d().columns(k, 1).into_owned(),
                            ss.domain(),
                        )?,
                    };
                    Ok(ColumnFilter::realised(&column))
                })
                .collect(),
            Form::Elements { shape, .. } => Err(Error::NotSiso {
                system: "nominal sensitivity given element by element (S0 is a realisation)",
                n_inputs: shape.1,
                n_outputs: shape.0,
            }),
        }
    }
}

/// Column `k` of `ss` times (1 − z⁻¹)⁻¹: (A, B̃, −C·A, −C·B̃), B̃ = (I − A)⁻¹·B_k.
fn rate_column(ss: &DiscreteSs, k: usize) -> Result<DiscreteSs> {
    let n = ss.n_states();
    let b = ss.b().columns(k, 1).into_owned();
    let d = ss.d().columns(k, 1).into_owned();
    let b_tilde = match n {
        0 => DMatrix::zeros(0, 1),
        _ => (DMatrix::identity(n, n) - ss.a())
            .lu()
            .solve(&b)
            .ok_or(Error::NoIntegralAction {
                channel: k,
                dc_gain: f64::INFINITY,
            })?,
    };
    let dc = ss.c() * &b_tilde + &d;
    let largest = dc.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = 1.0 + d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if largest.is_nan() || largest > INTEGRAL_ACTION_TOLERANCE * scale {
        return Err(Error::NoIntegralAction {
            channel: k,
            dc_gain: largest,
        });
    }
    Ok(StateSpace::new(
        ss.a().clone(),
        b_tilde.clone(),
        -(ss.c() * ss.a()),
        -(ss.c() * &b_tilde),
        ss.domain(),
    )?)
}

/// z^(−d)·num/den times (1 − z⁻¹)⁻¹, for num(1) = 0: num = (1 − z⁻¹)·q, q the partial
/// sums of num.
fn rate_transfer(tf: &DiscreteTf) -> Result<DiscreteTf> {
    let num = tf.num();
    let at_one: f64 = num.iter().sum::<f64>() / tf.den().iter().sum::<f64>();
    let scale = 1.0 + num.first().map_or(0.0, |c| c.abs());
    if at_one.is_nan() || at_one.abs() > INTEGRAL_ACTION_TOLERANCE * scale {
        return Err(Error::NoIntegralAction {
            channel: 0,
            dc_gain: at_one.abs(),
        });
    }
    let mut acc = 0.0;
    let quotient: Vec<f64> = num[..num.len().saturating_sub(1).max(1)]
        .iter()
        .map(|c| {
            acc += c;
            acc
        })
        .collect();
    Ok(DiscreteTf::new(quotient, tf.den().to_vec(), tf.sample_time())?.with_delay(tf.delay()))
}

/// The rate of each integrating CV's residual in place: e′(t) = e(t) − e(t − 1) within
/// each segment, e(t − 1) = 0 before its start (the segment from rest).
fn difference_within(signal: &mut [f64], segment_lengths: &[usize]) {
    let mut start = 0;
    for &length in segment_lengths {
        let segment = &mut signal[start..start + length];
        for t in (1..segment.len()).rev() {
            segment[t] -= segment[t - 1];
        }
        start += length;
    }
}
