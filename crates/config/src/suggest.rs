//! "Did you mean …?": the closest valid name by edit distance.

/// The Levenshtein distance between `a` and `b`, case-insensitively, counted in chars.
///
/// Case is ignored because a header `Y` for a column `y` is the commonest near-miss.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.to_lowercase().chars().collect();
    let b: Vec<char> = b.to_lowercase().chars().collect();
    let mut previous: Vec<usize> = (0..=b.len()).collect();
    let mut current = vec![0; b.len() + 1];
    for (i, ca) in a.iter().enumerate() {
        current[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = previous[j] + usize::from(ca != cb);
            current[j + 1] = substitution.min(previous[j + 1] + 1).min(current[j] + 1);
        }
        std::mem::swap(&mut previous, &mut current);
    }
    previous[b.len()]
}

/// The candidate closest to `name`, if it is close enough to be a plausible typo.
///
/// "Close enough" is at most a third of the longer name's length (and at least one edit),
/// so `pth` suggests `path` but `colour` does not suggest `r`.
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    // Ties go to the candidate sharing the longest prefix: `y` suggests `yy`, not `yz`.
    let (best, distance) = candidates
        .into_iter()
        .map(|candidate| (candidate, edit_distance(name, candidate)))
        .min_by_key(|&(candidate, distance)| {
            (distance, usize::MAX - common_prefix(name, candidate))
        })?;
    let length = name.chars().count().max(best.chars().count());
    (distance <= (length / 3).max(1)).then_some(best)
}

/// The number of leading chars two names share, case-insensitively.
fn common_prefix(a: &str, b: &str) -> usize {
    a.to_lowercase()
        .chars()
        .zip(b.to_lowercase().chars())
        .take_while(|(x, y)| x == y)
        .count()
}

/// `"; did you mean `x`?"` or nothing, for appending to a message.
pub fn did_you_mean(suggestion: Option<&str>) -> String {
    match suggestion {
        Some(name) => format!("; did you mean `{name}`?"),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_match_hand_counts() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("Y", "y"), 0);
        assert_eq!(edit_distance("pth", "path"), 1);
    }

    #[test]
    fn suggests_only_plausible_typos() {
        let keys = ["path", "r", "u", "y", "time"];
        assert_eq!(closest("pth", keys), Some("path"));
        assert_eq!(closest("tim", keys), Some("time"));
        assert_eq!(closest("colour", keys), None);
        assert_eq!(closest("CVV", ["SP", "MV", "CV"]), Some("CV"));
        assert_eq!(closest("y", ["yz", "yy"]), Some("yz"));
        assert_eq!(closest("y", ["x", "yy"]), Some("yy"));
    }
}
