//! Multivariable signals as the crate holds them: one slice per channel (CV or MV), as a
//! CSV's columns are, run through `nomsens-lti`'s sample-major [`MimoSimulator`] in
//! cache-sized chunks.

use nomsens_lti::MimoSimulator;

use crate::error::{Error, Result};

/// Samples interleaved and simulated per chunk: small enough for the sample-major buffers
/// of a few channels to stay in the first-level cache.
const CHUNK_SAMPLES: usize = 256;

/// Checks that every channel is finite, naming the channel and the first bad sample; a
/// single channel is named as the SISO signal it is.
pub(crate) fn check_finite_channels(signal: &'static str, channels: &[&[f64]]) -> Result<()> {
    for (channel, values) in channels.iter().enumerate() {
        if let Some(sample) = values.iter().position(|v| !v.is_finite()) {
            let value = values[sample];
            return Err(if channels.len() == 1 {
                Error::NonFinite {
                    signal,
                    sample,
                    value,
                }
            } else {
                Error::NonFiniteChannel {
                    signal,
                    channel,
                    sample,
                    value,
                }
            });
        }
    }
    Ok(())
}

/// Checks the number of channels and that each is `n` samples long.
pub(crate) fn check_channels(
    signal: &'static str,
    channels: &[&[f64]],
    expected_channels: usize,
    reason: &'static str,
    n: usize,
) -> Result<()> {
    if channels.len() != expected_channels {
        return Err(Error::ChannelCount {
            what: signal,
            expected: expected_channels,
            found: channels.len(),
            reason,
        });
    }
    for (channel, values) in channels.iter().enumerate() {
        if values.len() != n {
            return Err(Error::ChannelLength {
                signal,
                channel,
                expected: n,
                found: values.len(),
            });
        }
    }
    Ok(())
}

/// Runs the channels `inputs` (each n samples; the simulator's inputs in order) through
/// `simulator` from zero state into `outputs` (each n samples), chunk by chunk. The
/// caller checks the counts and lengths.
///
/// A non-finite output sample is an error naming the first non-finite input sample of
/// its chunk or earlier when there is one (a bad input), else the output itself (an
/// unstable system overflowing on finite data), `output_name` with its channel.
pub(crate) fn run_channels(
    simulator: &mut MimoSimulator,
    inputs: &[&[f64]],
    outputs: &mut [Vec<f64>],
    input_name: &'static str,
    output_name: &'static str,
) -> Result<()> {
    let (m, p) = (inputs.len(), outputs.len());
    let n = outputs.first().map_or(0, Vec::len);
    let mut u = vec![0.0; CHUNK_SAMPLES * m];
    let mut y = vec![0.0; CHUNK_SAMPLES * p];
    let mut state = vec![0.0; simulator.n_states()];
    let mut start = 0;
    while start < n {
        let rows = CHUNK_SAMPLES.min(n - start);
        for (j, channel) in inputs.iter().enumerate() {
            for (row, value) in channel[start..start + rows].iter().enumerate() {
                u[row * m + j] = *value;
            }
        }
        let (u_chunk, y_chunk) = (&u[..rows * m], &mut y[..rows * p]);
        if !crate::nominal_output::all_finite(u_chunk) {
            let chunk: Vec<&[f64]> = inputs.iter().map(|c| &c[start..start + rows]).collect();
            return Err(offset(check_finite_channels(input_name, &chunk), start));
        }
        simulator.run(u_chunk, y_chunk, &mut state)?;
        for (i, channel) in outputs.iter_mut().enumerate() {
            for (row, value) in channel[start..start + rows].iter_mut().enumerate() {
                *value = y_chunk[row * p + i];
            }
        }
        if !crate::nominal_output::all_finite(y_chunk) {
            let chunk: Vec<&[f64]> = outputs.iter().map(|c| &c[start..start + rows]).collect();
            return Err(offset(check_finite_channels(output_name, &chunk), start));
        }
        start += rows;
    }
    Ok(())
}

/// The error of a chunk's check, its sample moved to the record's index.
fn offset(checked: Result<()>, start: usize) -> Error {
    match checked {
        Err(Error::NonFinite {
            signal,
            sample,
            value,
        }) => Error::NonFinite {
            signal,
            sample: sample + start,
            value,
        },
        Err(Error::NonFiniteChannel {
            signal,
            channel,
            sample,
            value,
        }) => Error::NonFiniteChannel {
            signal,
            channel,
            sample: sample + start,
            value,
        },
        Err(other) => other,
        // all_finite said otherwise; a NaN sum has a non-finite term.
        Ok(()) => Error::NonFiniteIndex {
            quantity: "a simulated signal",
            value: f64::NAN,
        },
    }
}

/// The input `channel` of the combined (u, y) system named as the user's signal: the
/// first `m` are MVs, the rest CVs.
pub(crate) fn name_channel(channel: usize, m: usize, sample: usize, value: f64) -> Error {
    let (signal, channel) = if channel < m {
        ("input", channel)
    } else {
        ("output", channel - m)
    };
    Error::NonFiniteChannel {
        signal,
        channel,
        sample,
        value,
    }
}
