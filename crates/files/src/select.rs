//! Which samples of a record are assessed: the rows inside the `start`/`end` window, in
//! automatic mode and with finite r, u and y. Every continuous run of such rows is a
//! segment, assessed from its own start; runs too short for the indices are dropped and
//! counted.
//!
//! This is plumbing only (which rows), no numerics: the pooled indices are
//! `nomsens_assess::diagnose_segmented`'s.

use std::ops::Range;

/// The segments of a record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Segments {
    /// The rows of each kept segment, in file order.
    pub kept: Vec<Range<usize>>,
    /// The number of runs dropped as shorter than the minimum.
    pub dropped: usize,
    /// The longest run found, kept or not (for messages).
    pub longest: usize,
    /// The number of rows that passed the selection, in any run.
    pub n_selected: usize,
}

impl Segments {
    /// The runs of rows `0..n_rows` for which `keep` holds, those shorter than
    /// `min_length` dropped.
    pub fn find(n_rows: usize, keep: impl Fn(usize) -> bool, min_length: usize) -> Self {
        let mut segments = Self {
            kept: Vec::new(),
            dropped: 0,
            longest: 0,
            n_selected: 0,
        };
        let mut start = None;
        for row in 0..=n_rows {
            let selected = row < n_rows && keep(row);
            match (selected, start) {
                (true, None) => start = Some(row),
                (false, Some(first)) => {
                    let length = row - first;
                    segments.longest = segments.longest.max(length);
                    segments.n_selected += length;
                    if length >= min_length {
                        segments.kept.push(first..row);
                    } else {
                        segments.dropped += 1;
                    }
                    start = None;
                }
                _ => {}
            }
        }
        segments
    }

    /// The lengths of the kept segments.
    pub fn lengths(&self) -> Vec<usize> {
        self.kept.iter().map(ExactSizeIterator::len).collect()
    }

    /// Whether the one kept segment is the whole record of `n_rows`.
    pub fn is_whole(&self, n_rows: usize) -> bool {
        matches!(self.kept.as_slice(), [only] if *only == (0..n_rows))
    }

    /// `values` at the kept rows, concatenated; moved out unchanged when the one
    /// segment is the whole record.
    pub fn gather(&self, values: Vec<f64>) -> Vec<f64> {
        if self.is_whole(values.len()) {
            return values;
        }
        let mut pooled = Vec::with_capacity(self.kept.iter().map(ExactSizeIterator::len).sum());
        for range in &self.kept {
            pooled.extend_from_slice(&values[range.clone()]);
        }
        pooled
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_found_and_short_ones_dropped() {
        let keep = [1, 1, 1, 0, 1, 0, 0, 1, 1, 1, 1];
        let segments = Segments::find(keep.len(), |row| keep[row] == 1, 3);
        assert_eq!(segments.kept, vec![0..3, 7..11]);
        assert_eq!(segments.dropped, 1);
        assert_eq!(segments.longest, 4);
        assert_eq!(segments.n_selected, 8);
        assert_eq!(
            segments.gather((0..11).map(f64::from).collect()),
            vec![0.0, 1.0, 2.0, 7.0, 8.0, 9.0, 10.0]
        );
        let whole = Segments::find(5, |_| true, 3);
        assert!(whole.is_whole(5));
    }
}
