//! Helpers for tests that mutate the text of an input file to check that its reader
//! never panics (the proptest targets of the scenario, board and calibration readers):
//! where the number literals are, and where a cut may fall.

/// Byte ranges of the number literals in RON `text`, outside `//` comments and strings,
/// a leading minus sign included.
pub fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += 1;
            }
            i += 1;
            continue;
        }
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if starts {
            let s = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut j = i;
            while j < b.len()
                && (b[j].is_ascii_alphanumeric()
                    || b[j] == b'.'
                    || ((b[j] == b'-' || b[j] == b'+') && matches!(b[j - 1], b'e' | b'E')))
            {
                j += 1;
            }
            out.push((s, j));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// The largest character boundary of `s` at or below byte `k` (a cut that keeps the
/// text valid UTF-8).
pub fn floor_char_boundary(s: &str, mut k: usize) -> usize {
    k = k.min(s.len());
    while !s.is_char_boundary(k) {
        k -= 1;
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_outside_comments_and_strings_with_their_signs() {
        let t = "// 12 in a comment\n(a: -1.5e-3, b: \"7 in a string\", c2: 40, d: 2E+5)";
        let found: Vec<&str> = number_spans(t).iter().map(|&(s, e)| &t[s..e]).collect();
        assert_eq!(found, ["-1.5e-3", "40", "2E+5"]);
    }

    #[test]
    fn a_cut_never_splits_a_character() {
        let s = "aé";
        assert_eq!(floor_char_boundary(s, 2), 1);
        assert_eq!(floor_char_boundary(s, 3), 3);
        assert_eq!(floor_char_boundary(s, 99), 3);
    }
}
