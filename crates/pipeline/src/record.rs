//! The record: p set-points, m inputs and p outputs in absolute units, cut into segments
//! that are each assessed from their own start.

use serde::Serialize;

use crate::error::{Error, Place, Result};

/// The largest |sample| a record may hold: squares of samples below it, and their sums
/// over any record, stay finite.
pub const MAX_MAGNITUDE: f64 = 1e150;

/// The names of a loop's signals, as the report and the messages use them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Names {
    /// The CVs (outputs y), in order.
    pub cvs: Vec<String>,
    /// The MVs (inputs u), in order.
    pub mvs: Vec<String>,
    /// The set-points, one per CV in CV order.
    pub set_points: Vec<String>,
}

impl Names {
    /// `r`, `u`, `y` for a 1 × 1 loop, else `r1`, `u1`, `y1`, … .
    pub fn numbered(p: usize, m: usize) -> Self {
        let list = |role: &str, count: usize| -> Vec<String> {
            if count == 1 {
                vec![role.to_string()]
            } else {
                (1..=count).map(|i| format!("{role}{i}")).collect()
            }
        };
        Self {
            cvs: list("y", p),
            mvs: list("u", m),
            set_points: list("r", p),
        }
    }
}

/// A time stamp as reported: a number in the time unit, or ISO 8601 text when the data's
/// time column held date-times.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TimeStamp {
    /// A time-column number (or k·sample_time without a time column).
    Number(f64),
    /// An ISO 8601 date-time.
    Iso(String),
}

impl std::fmt::Display for TimeStamp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Number(value) => write!(f, "{value}"),
            Self::Iso(text) => f.write_str(text),
        }
    }
}

/// The first and last samples assessed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeRange {
    /// The time stamp of the first sample assessed.
    pub first: TimeStamp,
    /// The time stamp of the last sample assessed.
    pub last: TimeStamp,
    /// Whether the stamps come from a time column (else k·sample_time from row 0).
    pub from_column: bool,
}

/// The unit of the sample time, of a time column and of a continuous model's time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum TimeUnit {
    /// Seconds.
    #[default]
    #[serde(rename = "s")]
    Seconds,
    /// Minutes.
    #[serde(rename = "min")]
    Minutes,
    /// Hours.
    #[serde(rename = "h")]
    Hours,
}

impl TimeUnit {
    /// The unit in seconds.
    pub fn seconds(self) -> f64 {
        match self {
            Self::Seconds => 1.0,
            Self::Minutes => 60.0,
            Self::Hours => 3600.0,
        }
    }

    /// The symbol: `s`, `min` or `h`.
    pub fn symbol(self) -> &'static str {
        match self {
            Self::Seconds => "s",
            Self::Minutes => "min",
            Self::Hours => "h",
        }
    }
}

/// Where a record comes from, carried into the report as it is given.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    /// The loop's description (a config file, or a placeholder for arrays).
    pub config: String,
    /// The data (a file, or a placeholder for arrays).
    pub data: String,
    /// The unit of the sample time and of the time axis.
    pub time_unit: TimeUnit,
    /// The first and last samples assessed.
    pub time_range: TimeRange,
    /// What reading the record found that may make the verdict untrustworthy (the
    /// report's first warnings).
    pub warnings: Vec<String>,
}

/// Segments left out before the record was formed (shorter than the settings allow, by
/// the front end's selection).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Dropped {
    /// How many segments.
    pub segments: usize,
    /// Their samples.
    pub samples: usize,
}

/// A segmented p × m record in absolute units: one vector per channel, the segments
/// concatenated, each to be filtered from its own start.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub(crate) names: Names,
    pub(crate) time: Vec<f64>,
    pub(crate) set_points: Vec<Vec<f64>>,
    pub(crate) inputs: Vec<Vec<f64>>,
    pub(crate) outputs: Vec<Vec<f64>>,
    pub(crate) segment_lengths: Vec<usize>,
    pub(crate) dropped: Dropped,
    pub(crate) base: Option<BaseCase>,
    /// The measured disturbances (DVs): their names and signals, one per DV (none by
    /// default).
    pub(crate) disturbances: Disturbances,
    /// Per CV, its zone when it is zone-controlled (none by default: every CV at its
    /// set-point).
    pub(crate) zones: Vec<Option<Zone>>,
}

/// A zone-controlled CV's zone (range): its low and high limits at every sample, in
/// absolute units, an infinite value leaving that side open. The controller keeps the CV
/// within them and acts only when it is predicted outside (`docs/method.md` §9).
#[derive(Debug, Clone, PartialEq)]
pub struct Zone {
    /// The low limit's source as the report names it: a column's header, or the constant.
    pub low_name: String,
    /// The high limit's source.
    pub high_name: String,
    /// The low limit per sample (−∞ for none).
    pub low: Vec<f64>,
    /// The high limit per sample (+∞ for none).
    pub high: Vec<f64>,
}

impl Zone {
    /// The zone's centre at sample k: the middle when both ends are finite, else the
    /// finite end, else zero. It stands in for the set-point where one is needed (the
    /// estimator's instruments, the set-point moves, the start's judgement).
    pub fn centre(&self, k: usize) -> f64 {
        let (low, high) = (self.low[k], self.high[k]);
        match (low.is_finite(), high.is_finite()) {
            (true, true) => 0.5 * (low + high),
            (true, false) => low,
            (false, true) => high,
            (false, false) => 0.0,
        }
    }

    /// y − clamp(y, low, high) at sample k: how far `y` lies outside the zone (zero
    /// inside it).
    pub fn violation(&self, k: usize, y: f64) -> f64 {
        y - y.clamp(self.low[k], self.high[k])
    }
}

/// A record's measured disturbances (DVs, feedforward signals): one signal per DV, in
/// absolute units, as long as the record.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Disturbances {
    /// The DVs' names, in the order of G0's last columns.
    pub names: Vec<String>,
    /// Per DV, its samples.
    pub values: Vec<Vec<f64>>,
}

/// A base case for SQR (the paper's Table 5): one output per CV over the same samples.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseCase {
    /// Where it comes from, for the report.
    pub label: String,
    /// Per CV, the base case's output.
    pub outputs: Vec<Vec<f64>>,
}

impl Record {
    /// A record of `set_points` (p), `inputs` (m) and `outputs` (p), each channel's samples
    /// the segments of `segment_lengths` concatenated; `time` is each sample's time in the
    /// time unit (for the plots and `y0.csv`).
    ///
    /// Fails when a channel count does not match `names`, a channel's length differs
    /// from the segments' total or the time axis, or a sample is not finite (named by its
    /// signal and index).
    pub fn new(
        names: Names,
        time: Vec<f64>,
        set_points: Vec<Vec<f64>>,
        inputs: Vec<Vec<f64>>,
        outputs: Vec<Vec<f64>>,
        segment_lengths: Vec<usize>,
    ) -> Result<Self> {
        let (p, m) = (names.cvs.len(), names.mvs.len());
        if p == 0 || m == 0 || names.set_points.len() != p {
            return Err(Error::Shape {
                place: Place::Data,
                signal: "the record".to_string(),
                requirement: format!(
                    "names {} set-points, {m} MVs and {p} CVs; it needs at least one MV and one CV, and one set-point per CV",
                    names.set_points.len()
                ),
            });
        }
        let n: usize = segment_lengths.iter().sum();
        for (role, channels, expected, names) in [
            ("r", &set_points, p, &names.set_points),
            ("u", &inputs, m, &names.mvs),
            ("y", &outputs, p, &names.cvs),
        ] {
            if channels.len() != expected {
                return Err(Error::Shape {
                    place: Place::Data,
                    signal: role.to_string(),
                    requirement: format!(
                        "has {} channels; the loop is {p} × {m} (CVs × MVs), so it needs {expected}",
                        channels.len()
                    ),
                });
            }
            for (channel, name) in channels.iter().zip(names) {
                if channel.len() != n {
                    return Err(Error::Shape {
                        place: Place::Data,
                        signal: format!("{role} ({name})"),
                        requirement: format!(
                            "has {} samples; the segments hold {n}",
                            channel.len()
                        ),
                    });
                }
                if let Some(sample) = channel.iter().position(|v| !v.is_finite()) {
                    return Err(Error::NonFinite {
                        signal: format!("{role} ({name})"),
                        sample,
                        value: channel[sample],
                    });
                }
                if let Some(sample) = channel.iter().position(|v| v.abs() > MAX_MAGNITUDE) {
                    return Err(Error::TooLarge {
                        signal: format!("{role} ({name})"),
                        sample,
                        value: channel[sample],
                    });
                }
            }
        }
        if time.len() != n {
            return Err(Error::Shape {
                place: Place::Data,
                signal: "the time axis".to_string(),
                requirement: format!("has {} samples; the segments hold {n}", time.len()),
            });
        }
        Ok(Self {
            names,
            time,
            set_points,
            inputs,
            outputs,
            segment_lengths,
            dropped: Dropped::default(),
            base: None,
            disturbances: Disturbances::default(),
            zones: vec![None; p],
        })
    }

    /// The record with zones: `zones[i]` is CV i's zone when it is zone-controlled (its
    /// set-point, as given, is then replaced by the zone's centre, [`Zone::centre`], and
    /// its name by the zone's), `None` for a CV at its set-point.
    ///
    /// Fails when there is not one entry per CV, a limit's length is not the record's, or
    /// a sample is NaN or a zone not an interval (low > high, low = +∞ or high = −∞;
    /// named by its CV, limit and sample).
    pub fn with_zones(mut self, zones: Vec<Option<Zone>>) -> Result<Self> {
        let (n, p) = (self.n_samples(), self.names.cvs.len());
        if zones.len() != p {
            return Err(Error::Shape {
                place: Place::Data,
                signal: "the zones".to_string(),
                requirement: format!("has {} entries; the loop has {p} CVs", zones.len()),
            });
        }
        for (i, zone) in zones.iter().enumerate() {
            let Some(zone) = zone else { continue };
            let cv = &self.names.cvs[i];
            for (role, name, limit) in [
                ("low", &zone.low_name, &zone.low),
                ("high", &zone.high_name, &zone.high),
            ] {
                let signal = || format!("the {role} limit {name} of {cv}'s zone");
                if limit.len() != n {
                    return Err(Error::Shape {
                        place: Place::Data,
                        signal: signal(),
                        requirement: format!("has {} samples; the segments hold {n}", limit.len()),
                    });
                }
                if let Some(sample) = limit
                    .iter()
                    .position(|v| v.is_nan() || (v.is_finite() && v.abs() > MAX_MAGNITUDE))
                {
                    return Err(Error::NonFinite {
                        signal: signal(),
                        sample,
                        value: limit[sample],
                    });
                }
            }
            if let Some(sample) = (0..n).find(|&k| {
                let (low, high) = (zone.low[k], zone.high[k]);
                low > high || low == f64::INFINITY || high == f64::NEG_INFINITY
            }) {
                return Err(Error::Shape {
                    place: Place::Data,
                    signal: format!("{cv}'s zone"),
                    requirement: format!(
                        "must have low ≤ high; at sample {sample} it is [{}, {}] ({} and {})",
                        nomsens_lti::number_text(zone.low[sample]),
                        nomsens_lti::number_text(zone.high[sample]),
                        zone.low_name,
                        zone.high_name
                    ),
                });
            }
            self.set_points[i] = (0..n).map(|k| zone.centre(k)).collect();
            self.names.set_points[i] = format!("zone [{}, {}]", zone.low_name, zone.high_name);
        }
        self.zones = zones;
        Ok(self)
    }

    /// Per CV, its zone when it is zone-controlled.
    pub fn zones(&self) -> &[Option<Zone>] {
        &self.zones
    }

    /// Whether any CV is zone-controlled.
    pub fn is_zoned(&self) -> bool {
        self.zones.iter().any(Option::is_some)
    }

    /// The record with its measured disturbances (DVs): one signal per DV, as long as the
    /// record, in the order of G0's last columns.
    ///
    /// Fails when the names and the signals differ in number, a signal's length is not the
    /// record's, or a sample is not finite or too large (named by its DV and index).
    pub fn with_disturbances(mut self, disturbances: Disturbances) -> Result<Self> {
        let n = self.n_samples();
        if disturbances.names.len() != disturbances.values.len() {
            return Err(Error::Shape {
                place: Place::Data,
                signal: "d".to_string(),
                requirement: format!(
                    "names {} DVs but holds {} signals",
                    disturbances.names.len(),
                    disturbances.values.len()
                ),
            });
        }
        for (name, channel) in disturbances.names.iter().zip(&disturbances.values) {
            let signal = || format!("d ({name})");
            if channel.len() != n {
                return Err(Error::Shape {
                    place: Place::Data,
                    signal: signal(),
                    requirement: format!("has {} samples; the segments hold {n}", channel.len()),
                });
            }
            if let Some(sample) = channel.iter().position(|v| !v.is_finite()) {
                return Err(Error::NonFinite {
                    signal: signal(),
                    sample,
                    value: channel[sample],
                });
            }
            if let Some(sample) = channel.iter().position(|v| v.abs() > MAX_MAGNITUDE) {
                return Err(Error::TooLarge {
                    signal: signal(),
                    sample,
                    value: channel[sample],
                });
            }
        }
        self.disturbances = disturbances;
        Ok(self)
    }

    /// The measured disturbances (DVs).
    pub fn disturbances(&self) -> &Disturbances {
        &self.disturbances
    }

    /// The record with the segments its front end left out (too short) stated, for the
    /// report's data quality.
    pub fn with_dropped(mut self, dropped: Dropped) -> Self {
        self.dropped = dropped;
        self
    }

    /// The record with a base case for SQR: one output per CV, as long as the record.
    pub fn with_base_case(mut self, base: BaseCase) -> Result<Self> {
        let n = self.n_samples();
        if base.outputs.len() != self.names.cvs.len() {
            return Err(Error::Shape {
                place: Place::BaseCase,
                signal: "the base case".to_string(),
                requirement: format!(
                    "has {} outputs; the loop has {} CVs",
                    base.outputs.len(),
                    self.names.cvs.len()
                ),
            });
        }
        if let Some(channel) = base.outputs.iter().find(|c| c.len() != n) {
            return Err(Error::Shape {
                place: Place::BaseCase,
                signal: "the base case".to_string(),
                requirement: format!("has {} samples; the record assessed has {n}", channel.len()),
            });
        }
        self.base = Some(base);
        Ok(self)
    }

    /// The names of the signals.
    pub fn names(&self) -> &Names {
        &self.names
    }

    /// The number of samples.
    pub fn n_samples(&self) -> usize {
        self.time.len()
    }

    /// The segments' lengths.
    pub fn segment_lengths(&self) -> &[usize] {
        &self.segment_lengths
    }

    /// Each segment's sample range in the concatenated signals.
    pub(crate) fn segment_ranges(&self) -> Vec<std::ops::Range<usize>> {
        ranges(&self.segment_lengths)
    }

    /// Keeps only the segments whose `keep` is true (all signals, the time axis and the
    /// base case); moves nothing when every segment is kept.
    pub(crate) fn retain_segments(&mut self, keep: &[bool]) {
        if keep.iter().all(|&k| k) {
            return;
        }
        let kept: Vec<std::ops::Range<usize>> = self
            .segment_ranges()
            .into_iter()
            .zip(keep)
            .filter_map(|(range, &k)| k.then_some(range))
            .collect();
        let gather = |values: &mut Vec<f64>| {
            let mut out = Vec::with_capacity(kept.iter().map(ExactSizeIterator::len).sum());
            for range in &kept {
                out.extend_from_slice(&values[range.clone()]);
            }
            *values = out;
        };
        for channel in self
            .set_points
            .iter_mut()
            .chain(&mut self.inputs)
            .chain(&mut self.outputs)
            .chain(&mut self.disturbances.values)
        {
            gather(channel);
        }
        for zone in self.zones.iter_mut().flatten() {
            gather(&mut zone.low);
            gather(&mut zone.high);
        }
        gather(&mut self.time);
        if let Some(base) = &mut self.base {
            for channel in &mut base.outputs {
                gather(channel);
            }
        }
        self.segment_lengths = kept.iter().map(ExactSizeIterator::len).collect();
    }
}

/// The ranges of consecutive segments of `lengths`.
pub(crate) fn ranges(lengths: &[usize]) -> Vec<std::ops::Range<usize>> {
    let mut start = 0;
    lengths
        .iter()
        .map(|&length| {
            let range = start..start + length;
            start += length;
            range
        })
        .collect()
}
