//! What the examples' generators share: normal numbers from a stored seed, and a DMC's
//! step-response table as products export it, with the model the config reads from it.

use std::fmt::Write as _;

use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteTf, DiscreteTfm};

/// SplitMix64, then Box–Muller: standard normal numbers from a stored seed.
pub struct Normal(pub u64);

impl Normal {
    /// A uniform number in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A standard normal number.
    pub fn sample(&mut self) -> f64 {
        let (a, b) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// First-order-plus-dead-time channels ((gain, time constant, dead time) in minutes, rows
/// CVs) as a discrete transfer matrix at 1 min, with the gain of `channel` scaled by
/// `gain`. The rows `integrating[i]` (none when empty) are levels: their channels
/// gain·e^(−θs)/(s·(τ s + 1)), the gain per minute.
///
/// # Errors
/// A channel that is not a valid transfer function.
pub fn fopdt_matrix<const N: usize>(
    channels: &[[(f64, f64, f64); N]],
    integrating: &[bool],
    channel: (usize, usize),
    gain: f64,
) -> Result<DiscreteTfm, Box<dyn std::error::Error>> {
    let mut rows = Vec::new();
    for (i, row) in channels.iter().enumerate() {
        let mut elements = Vec::new();
        for (j, &(k, tau, dead)) in row.iter().enumerate() {
            let k = if (i, j) == channel { k * gain } else { k };
            let den = match integrating.get(i).copied().unwrap_or(false) {
                true => vec![tau, 1.0, 0.0],
                false => vec![tau, 1.0],
            };
            elements.push(ContinuousTf::new(vec![k], den)?.with_dead_time(dead)?);
        }
        rows.push(elements);
    }
    Ok(ContinuousTfm::new(rows)?.zoh(1.0)?)
}

/// The step-response table of `g0` (its channels' responses s(0) = 0, s(1..=n), six
/// significant digits, one column per channel headed `CV:input` by the tags `cvs` and
/// `inputs`, a channel whose `present` is false left out), and the model a config reads
/// from that text: each channel the FIR of its rounded rows, an absent one zero; a CV
/// of `integrating` ramps beyond the table at its last slope, Δh/(1 − z⁻¹) (as
/// `[model] integrating` reads it).
///
/// # Errors
/// Writing the text, or building the FIR.
pub fn step_table(
    g0: &DiscreteTfm,
    (cvs, inputs): (&[&str], &[&str]),
    n: usize,
    present: impl Fn(usize, usize) -> bool,
    integrating: &[bool],
) -> Result<(String, DiscreteTfm), Box<dyn std::error::Error>> {
    let mut table = String::from("k");
    let mut steps: Vec<((usize, usize), Vec<f64>)> = Vec::new();
    for (i, cv) in cvs.iter().enumerate() {
        for (j, input) in inputs.iter().enumerate() {
            if present(i, j) {
                write!(table, ",{cv}:{input}")?;
                steps.push(((i, j), g0.element(i, j).step(n + 1)));
            }
        }
    }
    table.push('\n');
    for k in 0..=n {
        write!(table, "{k}")?;
        for (_, s) in &steps {
            // Six significant digits, as exports round them.
            write!(table, ",{:.6e}", s[k])?;
        }
        table.push('\n');
    }
    let rows: Vec<Vec<f64>> = table
        .lines()
        .skip(1)
        .map(|line| {
            line.split(',')
                .skip(1)
                .map(|v| v.parse().unwrap_or(0.0))
                .collect()
        })
        .collect();
    let fir: Vec<Vec<DiscreteTf>> = (0..cvs.len())
        .map(|i| {
            (0..inputs.len())
                .map(|j| {
                    let h: Vec<f64> = match steps.iter().position(|(c, _)| *c == (i, j)) {
                        Some(c) => (1..=n).map(|k| rows[k][c] - rows[k - 1][c]).collect(),
                        None => vec![0.0],
                    };
                    let ramps = integrating.get(i).copied().unwrap_or(false);
                    match ramps && h.iter().any(|&v| v != 0.0) {
                        true => {
                            let dh: Vec<f64> = (0..h.len())
                                .map(|k| h[k] - if k > 0 { h[k - 1] } else { 0.0 })
                                .collect();
                            Ok(DiscreteTf::new(dh, vec![1.0, -1.0], 1.0)?.with_delay(1))
                        }
                        false => Ok(DiscreteTf::new(h, vec![1.0], 1.0)?.with_delay(1)),
                    }
                })
                .collect::<Result<_, nomsens_lti::Error>>()
        })
        .collect::<Result<_, _>>()?;
    Ok((table, DiscreteTfm::new(fir)?))
}
