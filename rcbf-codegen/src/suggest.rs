//! "Did you mean ...?" for an unknown name or function: the nearest declared name by edit distance.
//!
//! The distance is the optimal-string-alignment distance (insertions, deletions, substitutions and swaps of
//! two adjacent characters, each costing 1), so that `vv` is one edit from `v` and `zv` one from `vz`. A
//! candidate is near when it is at most `max(1, len / 3)` edits away, `len` being the length of the unknown
//! name (about one typo per three characters, as rustc's own suggestions). A one-character name is one edit
//! from every other one-character name, so for it only a candidate that differs in case counts (`V` for `v`):
//! `w` in a model with a state `v` gets no suggestion. The nearest candidate wins; among equally near ones,
//! one as long as the unknown name (`zv` suggests `vz`, not `z`), then the first in declaration order
//! (states, inputs, parameters, constants, then the functions). Names that differ only in case are the
//! nearest of all.

/// What a candidate name is, for the message ("did you mean the state `v`?").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A `state`.
    State,
    /// An `input`.
    Input,
    /// A `param`.
    Param,
    /// A `const`.
    Const,
    /// The argument of α in its own expression.
    AlphaArg,
    /// A function of the language.
    Function,
}

impl Kind {
    /// The phrase before the name.
    fn phrase(self) -> &'static str {
        match self {
            Kind::State => "the state",
            Kind::Input => "the input",
            Kind::Param => "the parameter",
            Kind::Const => "the constant",
            Kind::AlphaArg => "the argument of alpha,",
            Kind::Function => "the function",
        }
    }
}

/// The functions of the declaration language, in the order the messages list them.
pub const FUNCTIONS: [&str; 13] = [
    "sin", "cos", "tan", "atan", "exp", "ln", "sqrt", "abs", "sign", "tanh", "min", "max", "pow",
];

/// Optimal-string-alignment distance between `a` and `b` (in characters).
pub fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let (n, m) = (a.len(), b.len());
    // d[i][j]: distance between a[..i] and b[..j], kept as three rows.
    let mut two_back = vec![0usize; m + 1];
    let mut prev: Vec<usize> = (0..=m).collect();
    let mut cur = vec![0usize; m + 1];
    for i in 1..=n {
        cur[0] = i;
        for j in 1..=m {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut d = (prev[j] + 1).min(cur[j - 1] + 1).min(prev[j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d = d.min(two_back[j - 2] + 1);
            }
            cur[j] = d;
        }
        std::mem::swap(&mut two_back, &mut prev);
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[m]
}

/// The candidate nearest `unknown` that is near enough (see the [module documentation](self)), if any.
pub fn nearest<'a>(
    unknown: &str,
    candidates: impl IntoIterator<Item = (&'a str, Kind)>,
) -> Option<(&'a str, Kind)> {
    let len = unknown.chars().count();
    let limit = (len / 3).max(1);
    let lower = unknown.to_lowercase();
    let mut best: Option<((usize, usize), &'a str, Kind)> = None;
    for (name, kind) in candidates {
        if name == unknown {
            continue;
        }
        // Case alone: the nearest possible (rank 0).
        let rank = if name.to_lowercase() == lower {
            0
        } else if len < 2 {
            continue;
        } else {
            match distance(unknown, name) {
                d if d <= limit => d,
                _ => continue,
            }
        };
        // Among equally near candidates, one of the same length first (`zv` is `vz` swapped rather than `z`
        // with a letter added).
        let rank = (rank, name.chars().count().abs_diff(len));
        if best.is_none_or(|(r, _, _)| rank < r) {
            best = Some((rank, name, kind));
        }
    }
    best.map(|(_, name, kind)| (name, kind))
}

/// The hint for a near candidate: "did you mean the state `v`?" (a function is named with its parentheses).
pub fn hint(found: (&str, Kind)) -> String {
    let (name, kind) = found;
    match kind {
        Kind::Function => format!("did you mean the function `{name}`, called as `{name}(...)`?"),
        _ => format!("did you mean {} `{name}`?", kind.phrase()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        assert_eq!(distance("vz", "vz"), 0);
        assert_eq!(distance("vv", "v"), 1);
        assert_eq!(distance("vz", "zv"), 1);
        assert_eq!(distance("thta", "theta"), 1);
        assert_eq!(distance("sqr", "sqrt"), 1);
        assert_eq!(distance("abc", "xyz"), 3);
        assert_eq!(distance("", "ab"), 2);
    }

    #[test]
    fn only_near_names_are_suggested() {
        let names = [
            ("z", Kind::State),
            ("vz", Kind::State),
            ("theta", Kind::Param),
        ];
        assert_eq!(nearest("zv", names), Some(("vz", Kind::State)));
        assert_eq!(nearest("zz", names), Some(("vz", Kind::State)));
        assert_eq!(
            nearest("zz", [("z", Kind::State)]),
            Some(("z", Kind::State))
        );
        assert_eq!(nearest("thetaa", names), Some(("theta", Kind::Param)));
        assert_eq!(nearest("Theta", names), Some(("theta", Kind::Param)));
        // One character: only a case difference counts.
        assert_eq!(nearest("w", names), None);
        assert_eq!(nearest("Z", names), Some(("z", Kind::State)));
        // Nothing near.
        assert_eq!(nearest("gamma", names), None);
        assert_eq!(nearest("xyz", names), None);
    }

    #[test]
    fn the_nearest_then_the_same_length_then_the_first_declared_wins() {
        let names = [
            ("ab", Kind::State),
            ("ac", Kind::Input),
            ("abc", Kind::Param),
        ];
        // `abd` is one edit from `ab` and from `abc`: the one of its length.
        assert_eq!(nearest("abd", names), Some(("abc", Kind::Param)));
        // `ad` is one edit from `ab` and from `ac`: the first declared.
        assert_eq!(nearest("ad", names), Some(("ab", Kind::State)));
        assert_eq!(nearest("abcd", names), Some(("abc", Kind::Param)));
    }
}
