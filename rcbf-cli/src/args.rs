//! The command line, read into plain values: which subcommand, with which arguments, each validated.
//!
//! Hand-written, by design (no argument-parsing dependency): the grammar is small. The rules, for every
//! subcommand:
//!
//! - `-h` or `--help` anywhere after the subcommand asks for its help, whatever else is written;
//! - an option that takes a value takes the next argument (`--model NAME`) or the text after `=`
//!   (`--model=NAME`); a value may not start with `--`, so that `--model --latex` is a missing name and not a
//!   model called `--latex`;
//! - the one positional argument, FILE, may stand anywhere after the subcommand; a second one is an error;
//! - an option given twice is an error (except `--region`, which collects one interval per state), so that a
//!   script never silently loses one of its values.
//!
//! `--region` reads one `NAME=LO:HI` after it and then every following argument of that form, so both
//! `--region v=0:35 --region d=0:100` and `--region v=0:35 d=0:100` work.

use std::path::PathBuf;
use std::time::Duration;

/// A subcommand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Sub {
    /// `rcbf expand`: the generated Rust.
    Expand,
    /// `rcbf derive`: what was derived.
    Derive,
    /// `rcbf verify`: where a barrier is a robust CBF.
    Verify,
    /// `rcbf check`: the generated derivatives and enclosures against sampling.
    Check,
}

impl Sub {
    /// The subcommand called `name`.
    pub(crate) fn from_name(name: &str) -> Option<Sub> {
        match name {
            "expand" => Some(Sub::Expand),
            "derive" => Some(Sub::Derive),
            "verify" => Some(Sub::Verify),
            "check" => Some(Sub::Check),
            _ => None,
        }
    }

    /// Its name on the command line.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Sub::Expand => "expand",
            Sub::Derive => "derive",
            Sub::Verify => "verify",
            Sub::Check => "check",
        }
    }
}

/// What the command line asks for.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Command {
    /// Print the help: of one subcommand, or the overview (`None`).
    Help(Option<Sub>),
    /// Print the version.
    Version,
    /// `rcbf expand`.
    Expand(ShowArgs),
    /// `rcbf derive`.
    Derive(ShowArgs),
    /// `rcbf verify`.
    Verify(VerifyArgs),
    /// `rcbf check`.
    Check(CheckArgs),
}

/// The arguments of `expand` and `derive`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ShowArgs {
    /// The Rust file holding `rcbf_model!` invocations.
    pub(crate) file: PathBuf,
    /// Only this model (all models of the file without it).
    pub(crate) model: Option<String>,
    /// `derive --latex`: LaTeX instead of readable text (always false for `expand`).
    pub(crate) latex: bool,
}

/// One interval of `--region NAME=LO:HI`, rounded outward from the decimals as written (as the declaration's
/// `region` is), so that the box contains every state the user named.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RegionBound {
    /// The state's name (checked against the model by the verifier, not here).
    pub(crate) name: String,
    /// The largest `f64` at or below LO.
    pub(crate) lo: f64,
    /// The smallest `f64` at or above HI.
    pub(crate) hi: f64,
}

/// The arguments of `rcbf verify FILE --model NAME [...]`, validated: every number parsed and finite, every
/// interval with LO < HI, every state named once. What the verifier does with a value left unset (`None`) is
/// its own documented default, not decided here.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct VerifyArgs {
    /// The Rust file holding the model's `rcbf_model!` invocation.
    pub(crate) file: PathBuf,
    /// The model to verify (required: a file may declare several).
    pub(crate) model: String,
    /// `--region NAME=LO:HI ...`: intervals that replace those of the declared region, state by state (a model
    /// without a declared region needs all of its states here).
    pub(crate) region: Vec<RegionBound>,
    /// `--band EPS`: the width ε > 0 of the band 0 ≤ h ≤ ε to verify.
    pub(crate) band: Option<f64>,
    /// `--safe-set`: verify the whole safe set h ≥ 0 in the region instead of a band (excludes `--band`).
    pub(crate) safe_set: bool,
    /// `--depth N`: the deepest bisection of a cell.
    pub(crate) depth: Option<u32>,
    /// `--time-limit S`: stop after this long (S > 0 seconds, fractions allowed); the cells left are undecided.
    pub(crate) time_limit: Option<Duration>,
    /// `--json PATH`: write the report as JSON there.
    pub(crate) json: Option<PathBuf>,
    /// `--png DIR`: write a picture per 2-D slice into this directory.
    pub(crate) png: Option<PathBuf>,
    /// `--svg DIR`: the same pictures as SVG.
    pub(crate) svg: Option<PathBuf>,
    /// `--quiet`: no progress bar, only the summary.
    pub(crate) quiet: bool,
}

/// The arguments of `rcbf check FILE --model NAME [...]`, validated like [`VerifyArgs`]. Values left unset
/// (`None`) take the test kit's documented defaults.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct CheckArgs {
    /// The Rust file holding the model's `rcbf_model!` invocation.
    pub(crate) file: PathBuf,
    /// The model to check (required: a file may declare several).
    pub(crate) model: String,
    /// `--states NAME=LO:HI ...`: the box the states are drawn from, in place of the declared region's
    /// intervals, state by state (a model without a region needs all of its states here).
    pub(crate) states: Vec<RegionBound>,
    /// `--samples N`: the number of random states (N ≥ 1).
    pub(crate) samples: Option<usize>,
    /// `--seed S`: the seed of the sampler, for a reproducible report.
    pub(crate) seed: Option<u64>,
}

/// A command line that cannot be run: the message, then the usage, on stderr, and exit status 64.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(crate) enum ArgError {
    /// Nothing after `rcbf`.
    #[error("expected a command")]
    NoCommand,
    /// The first argument is not a subcommand.
    #[error("unknown command `{0}`")]
    UnknownCommand(String),
    /// `rcbf help X` for an X that is not a subcommand.
    #[error("no help for `{0}`: it is not a command")]
    UnknownTopic(String),
    /// A subcommand without its FILE.
    #[error("`{0}` expects a file")]
    NoFile(&'static str),
    /// An option this subcommand does not have, or a second positional argument.
    #[error("unexpected argument `{arg}` for `{sub}`")]
    Unexpected {
        /// The subcommand.
        sub: &'static str,
        /// The argument.
        arg: String,
    },
    /// An option without its value.
    #[error("`{flag}` needs {what}")]
    NoValue {
        /// The option.
        flag: &'static str,
        /// What the value is.
        what: &'static str,
    },
    /// An option whose value cannot be given.
    #[error("`{flag}` takes no value")]
    ValueGiven {
        /// The option.
        flag: &'static str,
    },
    /// An option given twice.
    #[error("`{0}` is given twice")]
    Twice(&'static str),
    /// `verify` or `check` without `--model`.
    #[error("`{0}` needs `--model NAME`")]
    NoModel(&'static str),
    /// `--band` and `--safe-set` together.
    #[error("`--band` and `--safe-set` exclude each other: a band is part of the safe set")]
    BandAndSafeSet,
    /// A value that is not a valid number for its option.
    #[error("`{flag} {value}`: {why}")]
    BadNumber {
        /// The option.
        flag: &'static str,
        /// The value as written.
        value: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// A `--region` (or `--states`) value that is not `NAME=LO:HI` with finite decimals and LO < HI.
    #[error("`{flag} {spec}`: {why}")]
    BadRegion {
        /// The option.
        flag: &'static str,
        /// The value as written.
        spec: String,
        /// What is wrong with it.
        why: String,
    },
    /// A state given twice in `--region` (or `--states`).
    #[error("`{flag}`: the state `{name}` is given twice")]
    RegionTwice {
        /// The option.
        flag: &'static str,
        /// The state.
        name: String,
    },
}

/// Read the arguments after the program's name.
pub(crate) fn parse(args: &[String]) -> Result<Command, ArgError> {
    let Some((first, rest)) = args.split_first() else {
        return Err(ArgError::NoCommand);
    };
    match first.as_str() {
        "-h" | "--help" => return Ok(Command::Help(None)),
        "-V" | "--version" => return Ok(Command::Version),
        "help" => {
            return match rest {
                [] => Ok(Command::Help(None)),
                [topic] if topic == "help" => Ok(Command::Help(None)),
                [topic] => Sub::from_name(topic)
                    .map(|s| Command::Help(Some(s)))
                    .ok_or_else(|| ArgError::UnknownTopic(topic.clone())),
                [_, extra, ..] => Err(ArgError::Unexpected {
                    sub: "help",
                    arg: extra.clone(),
                }),
            }
        }
        _ => {}
    }
    let sub = Sub::from_name(first).ok_or_else(|| ArgError::UnknownCommand(first.clone()))?;
    if rest.iter().any(|a| a == "-h" || a == "--help") {
        return Ok(Command::Help(Some(sub)));
    }
    match sub {
        Sub::Expand => parse_show(sub, rest).map(Command::Expand),
        Sub::Derive => parse_show(sub, rest).map(Command::Derive),
        Sub::Verify => parse_verify(rest).map(Command::Verify),
        Sub::Check => parse_check(rest).map(Command::Check),
    }
}

/// The arguments of one subcommand, one at a time.
struct Tokens<'a> {
    sub: Sub,
    args: std::iter::Peekable<std::slice::Iter<'a, String>>,
    file: Option<PathBuf>,
}

/// One argument: an option (with the value written after `=`, if any) or the positional FILE.
enum Token<'a> {
    Flag(&'a str, Option<&'a str>),
    Positional(&'a str),
}

impl<'a> Tokens<'a> {
    fn new(sub: Sub, args: &'a [String]) -> Self {
        Tokens {
            sub,
            args: args.iter().peekable(),
            file: None,
        }
    }

    /// The next option; positional arguments are taken as the FILE on the way (a second one is an error).
    fn next_flag(&mut self) -> Result<Option<(&'a str, Option<&'a str>)>, ArgError> {
        while let Some(a) = self.args.next() {
            let token = match a.strip_prefix("--") {
                Some(body) if !body.is_empty() => match body.split_once('=') {
                    Some((name, value)) => Token::Flag(&a[..name.len() + 2], Some(value)),
                    None => Token::Flag(a.as_str(), None),
                },
                _ if a.starts_with('-') && a.len() > 1 && !is_number_like(a) => {
                    Token::Flag(a.as_str(), None)
                }
                _ => Token::Positional(a.as_str()),
            };
            match token {
                Token::Flag(f, v) => return Ok(Some((f, v))),
                Token::Positional(p) if self.file.is_none() => self.file = Some(PathBuf::from(p)),
                Token::Positional(p) => return Err(self.unexpected(p)),
            }
        }
        Ok(None)
    }

    /// The value of `flag`: written after `=`, or the next argument (which may not start with `--`).
    fn value(
        &mut self,
        flag: &'static str,
        inline: Option<&'a str>,
        what: &'static str,
    ) -> Result<&'a str, ArgError> {
        if let Some(v) = inline {
            return if v.is_empty() {
                Err(ArgError::NoValue { flag, what })
            } else {
                Ok(v)
            };
        }
        match self.args.peek().copied() {
            Some(v) if !v.starts_with("--") => {
                self.args.next();
                Ok(v.as_str())
            }
            _ => Err(ArgError::NoValue { flag, what }),
        }
    }

    /// `--region` or `--states`: one `NAME=LO:HI` (after `=` or as the next argument), then every following
    /// argument of that form, without repeating the option.
    fn intervals(
        &mut self,
        flag: &'static str,
        inline: Option<&'a str>,
        into: &mut Vec<RegionBound>,
    ) -> Result<(), ArgError> {
        let first = self.value(flag, inline, "an interval NAME=LO:HI")?;
        push_region(flag, into, first)?;
        while let Some(&next) = self.args.peek() {
            if !looks_like_region(next) {
                break;
            }
            push_region(flag, into, next)?;
            self.args.next();
        }
        Ok(())
    }

    fn unexpected(&self, arg: &str) -> ArgError {
        ArgError::Unexpected {
            sub: self.sub.name(),
            arg: arg.to_string(),
        }
    }

    fn file(&mut self) -> Result<PathBuf, ArgError> {
        self.file.take().ok_or(ArgError::NoFile(self.sub.name()))
    }
}

/// `-1.5`, `-3`: a negative number, read as a value or a positional argument, not as an option.
fn is_number_like(a: &str) -> bool {
    a[1..].starts_with(|c: char| c.is_ascii_digit() || c == '.')
}

/// Set `slot` once: a second time is [`ArgError::Twice`].
fn once<T>(slot: &mut Option<T>, flag: &'static str, value: T) -> Result<(), ArgError> {
    if slot.is_some() {
        return Err(ArgError::Twice(flag));
    }
    *slot = Some(value);
    Ok(())
}

/// A switch (an option without a value): set once, no `=value`.
fn switch(slot: &mut bool, flag: &'static str, inline: Option<&str>) -> Result<(), ArgError> {
    if inline.is_some() {
        return Err(ArgError::ValueGiven { flag });
    }
    if *slot {
        return Err(ArgError::Twice(flag));
    }
    *slot = true;
    Ok(())
}

fn parse_show(sub: Sub, args: &[String]) -> Result<ShowArgs, ArgError> {
    let mut t = Tokens::new(sub, args);
    let (mut model, mut latex) = (None, false);
    while let Some((flag, inline)) = t.next_flag()? {
        match flag {
            "--model" => {
                let v = t.value("--model", inline, "a name")?;
                once(&mut model, "--model", v.to_string())?;
            }
            "--latex" if sub == Sub::Derive => switch(&mut latex, "--latex", inline)?,
            other => return Err(t.unexpected(other)),
        }
    }
    Ok(ShowArgs {
        file: t.file()?,
        model,
        latex,
    })
}

fn parse_verify(args: &[String]) -> Result<VerifyArgs, ArgError> {
    let mut t = Tokens::new(Sub::Verify, args);
    let mut model = None;
    let mut region: Vec<RegionBound> = Vec::new();
    let (mut band, mut depth, mut time_limit) = (None, None, None);
    let (mut json, mut png, mut svg) = (None, None, None);
    let (mut safe_set, mut quiet) = (false, false);
    while let Some((flag, inline)) = t.next_flag()? {
        match flag {
            "--model" => {
                let v = t.value("--model", inline, "a name")?;
                once(&mut model, "--model", v.to_string())?;
            }
            "--region" => t.intervals("--region", inline, &mut region)?,
            "--band" => {
                let v = t.value("--band", inline, "a width EPS > 0")?;
                once(&mut band, "--band", positive("--band", v)?)?;
            }
            "--depth" => {
                let v = t.value("--depth", inline, "a whole number N")?;
                let n = v.parse::<u32>().map_err(|_| ArgError::BadNumber {
                    flag: "--depth",
                    value: v.to_string(),
                    why: "expected a whole number",
                })?;
                once(&mut depth, "--depth", n)?;
            }
            "--time-limit" => {
                let v = t.value("--time-limit", inline, "a number of seconds S > 0")?;
                let s = positive("--time-limit", v)?;
                let d = Duration::try_from_secs_f64(s).map_err(|_| ArgError::BadNumber {
                    flag: "--time-limit",
                    value: v.to_string(),
                    why: "too long",
                })?;
                once(&mut time_limit, "--time-limit", d)?;
            }
            "--json" => {
                let v = t.value("--json", inline, "a file path")?;
                once(&mut json, "--json", PathBuf::from(v))?;
            }
            "--png" => {
                let v = t.value("--png", inline, "a directory")?;
                once(&mut png, "--png", PathBuf::from(v))?;
            }
            "--svg" => {
                let v = t.value("--svg", inline, "a directory")?;
                once(&mut svg, "--svg", PathBuf::from(v))?;
            }
            "--safe-set" => switch(&mut safe_set, "--safe-set", inline)?,
            "--quiet" => switch(&mut quiet, "--quiet", inline)?,
            other => return Err(t.unexpected(other)),
        }
    }
    let file = t.file()?;
    let model = model.ok_or(ArgError::NoModel("verify"))?;
    if band.is_some() && safe_set {
        return Err(ArgError::BandAndSafeSet);
    }
    Ok(VerifyArgs {
        file,
        model,
        region,
        band,
        safe_set,
        depth,
        time_limit,
        json,
        png,
        svg,
        quiet,
    })
}

fn parse_check(args: &[String]) -> Result<CheckArgs, ArgError> {
    let mut t = Tokens::new(Sub::Check, args);
    let (mut model, mut samples, mut seed) = (None, None, None);
    let mut states: Vec<RegionBound> = Vec::new();
    while let Some((flag, inline)) = t.next_flag()? {
        match flag {
            "--model" => {
                let v = t.value("--model", inline, "a name")?;
                once(&mut model, "--model", v.to_string())?;
            }
            "--states" => t.intervals("--states", inline, &mut states)?,
            "--samples" => {
                let v = t.value("--samples", inline, "a whole number N >= 1")?;
                let n = v.parse::<usize>().ok().filter(|&n| n >= 1).ok_or_else(|| {
                    ArgError::BadNumber {
                        flag: "--samples",
                        value: v.to_string(),
                        why: "expected a whole number >= 1",
                    }
                })?;
                once(&mut samples, "--samples", n)?;
            }
            "--seed" => {
                let v = t.value("--seed", inline, "a whole number")?;
                let n = v.parse::<u64>().map_err(|_| ArgError::BadNumber {
                    flag: "--seed",
                    value: v.to_string(),
                    why: "expected a whole number from 0 to 2^64 - 1",
                })?;
                once(&mut seed, "--seed", n)?;
            }
            other => return Err(t.unexpected(other)),
        }
    }
    let file = t.file()?;
    let model = model.ok_or(ArgError::NoModel("check"))?;
    Ok(CheckArgs {
        file,
        model,
        states,
        samples,
        seed,
    })
}

/// A finite number > 0.
fn positive(flag: &'static str, v: &str) -> Result<f64, ArgError> {
    let bad = |why| ArgError::BadNumber {
        flag,
        value: v.to_string(),
        why,
    };
    let x: f64 = v.trim().parse().map_err(|_| bad("expected a number"))?;
    if !x.is_finite() {
        return Err(bad("expected a finite number"));
    }
    if x <= 0.0 {
        return Err(bad("expected a number above 0"));
    }
    Ok(x)
}

/// Whether an argument after a `--region` interval is another interval (`NAME=...`) rather than the FILE or
/// an option.
fn looks_like_region(a: &str) -> bool {
    !a.starts_with('-')
        && a.split_once('=')
            .is_some_and(|(name, _)| is_identifier(name))
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Read `NAME=LO:HI` and add it (a state named twice is an error).
fn push_region(
    flag: &'static str,
    region: &mut Vec<RegionBound>,
    spec: &str,
) -> Result<(), ArgError> {
    let b = parse_region(flag, spec)?;
    if region.iter().any(|r| r.name == b.name) {
        return Err(ArgError::RegionTwice { flag, name: b.name });
    }
    region.push(b);
    Ok(())
}

/// `NAME=LO:HI`, with LO and HI decimals (`0`, `-1.5`, `2e-3`) rounded outward, LO < HI as decimals.
pub(crate) fn parse_region(flag: &'static str, spec: &str) -> Result<RegionBound, ArgError> {
    let bad = |why: String| ArgError::BadRegion {
        flag,
        spec: spec.to_string(),
        why,
    };
    let form = || "expected NAME=LO:HI, e.g. `v=0:35`".to_string();
    let (name, interval) = spec.split_once('=').ok_or_else(|| bad(form()))?;
    if !is_identifier(name) {
        return Err(bad(format!("`{name}` is not a state name; {}", form())));
    }
    let (lo, hi) = interval.split_once(':').ok_or_else(|| bad(form()))?;
    let read = |text: &str| {
        let r = rcbf_interval::decimal::round_decimal(text)
            .map_err(|_| bad(format!("`{text}` is not a decimal number")))?;
        if r.nearest.is_finite() {
            Ok(r)
        } else {
            Err(bad(format!("`{text}` is too large for an f64")))
        }
    };
    let (l, h) = (read(lo)?, read(hi)?);
    match rcbf_interval::decimal::compare(lo, hi) {
        Ok(std::cmp::Ordering::Less) => Ok(RegionBound {
            name: name.to_string(),
            lo: l.down,
            hi: h.up,
        }),
        _ => Err(bad(format!(
            "expected LO < HI, found {lo} >= {hi}: a region needs volume"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(line: &str) -> Vec<String> {
        line.split_whitespace().map(String::from).collect()
    }

    fn verify(line: &str) -> Result<VerifyArgs, ArgError> {
        match parse(&args(&format!("verify {line}")))? {
            Command::Verify(v) => Ok(v),
            other => panic!("not a verify command: {other:?}"),
        }
    }

    #[test]
    fn help_and_version_in_every_spelling() {
        for line in ["-h", "--help", "help", "help help"] {
            assert_eq!(parse(&args(line)), Ok(Command::Help(None)), "{line}");
        }
        for line in [
            "help verify",
            "verify --help",
            "verify -h",
            "verify m.rs --bogus -h",
        ] {
            assert_eq!(
                parse(&args(line)),
                Ok(Command::Help(Some(Sub::Verify))),
                "{line}"
            );
        }
        assert_eq!(
            parse(&args("derive -h")),
            Ok(Command::Help(Some(Sub::Derive)))
        );
        assert_eq!(parse(&args("-V")), Ok(Command::Version));
        assert_eq!(parse(&args("--version")), Ok(Command::Version));
        assert_eq!(
            parse(&args("help nope")),
            Err(ArgError::UnknownTopic("nope".into()))
        );
        assert_eq!(parse(&[]), Err(ArgError::NoCommand));
        assert_eq!(
            parse(&args("explain m.rs")),
            Err(ArgError::UnknownCommand("explain".into()))
        );
    }

    #[test]
    fn expand_and_derive_read_as_before() {
        assert_eq!(
            parse(&args("derive m.rs --model Acc --latex")),
            Ok(Command::Derive(ShowArgs {
                file: "m.rs".into(),
                model: Some("Acc".into()),
                latex: true,
            }))
        );
        assert_eq!(
            parse(&args("expand --model=Acc m.rs")),
            Ok(Command::Expand(ShowArgs {
                file: "m.rs".into(),
                model: Some("Acc".into()),
                latex: false,
            }))
        );
        let unexpected = |arg: &str| ArgError::Unexpected {
            sub: "expand",
            arg: arg.into(),
        };
        assert_eq!(
            parse(&args("expand m.rs --latex")),
            Err(unexpected("--latex"))
        );
        assert_eq!(parse(&args("expand m.rs n.rs")), Err(unexpected("n.rs")));
        assert_eq!(parse(&args("derive")), Err(ArgError::NoFile("derive")));
        assert_eq!(
            parse(&args("derive m.rs --model")),
            Err(ArgError::NoValue {
                flag: "--model",
                what: "a name"
            })
        );
        assert!(matches!(
            parse(&args("derive m.rs --model --latex")),
            Err(ArgError::NoValue { .. })
        ));
        assert_eq!(
            parse(&args("derive m.rs --latex --latex")),
            Err(ArgError::Twice("--latex"))
        );
        assert_eq!(
            parse(&args("derive m.rs --latex=yes")),
            Err(ArgError::ValueGiven { flag: "--latex" })
        );
    }

    #[test]
    fn verify_reads_every_option() {
        let v = verify(
            "m.rs --model Acc --region v=0:35 d=-1.5:100 --band 0.5 --depth 12 --time-limit 2.5 \
             --json out.json --png pics --quiet",
        )
        .unwrap();
        assert_eq!(v.file, PathBuf::from("m.rs"));
        assert_eq!(v.model, "Acc");
        assert_eq!(
            v.region,
            [
                RegionBound {
                    name: "v".into(),
                    lo: 0.0,
                    hi: 35.0
                },
                RegionBound {
                    name: "d".into(),
                    lo: -1.5,
                    hi: 100.0
                }
            ]
        );
        assert_eq!(v.band, Some(0.5));
        assert!(!v.safe_set);
        assert_eq!(v.depth, Some(12));
        assert_eq!(v.time_limit, Some(Duration::from_millis(2500)));
        assert_eq!(v.json, Some(PathBuf::from("out.json")));
        assert_eq!(v.png, Some(PathBuf::from("pics")));
        assert!(v.quiet);
        // Defaults: nothing decided here.
        let v = verify("--model Acc m.rs").unwrap();
        assert_eq!(
            (v.region.len(), v.band, v.depth, v.time_limit, v.safe_set),
            (0, None, None, None, false)
        );
        // The FILE after a region list, repeated --region, the safe set.
        let v = verify("--model Acc --region v=0:1 --region=d=2:3 m.rs --safe-set").unwrap();
        assert_eq!(v.file, PathBuf::from("m.rs"));
        assert_eq!(v.region.len(), 2);
        assert!(v.safe_set);
    }

    #[test]
    fn region_bounds_are_rounded_outward() {
        let r = parse_region("--region", "x=0.1:0.3").unwrap();
        assert_eq!(r.lo, 0.1f64.next_down(), "0.1f64 lies above one tenth");
        assert_eq!(r.hi, 0.3f64.next_up(), "0.3f64 lies below three tenths");
        let r = parse_region("--region", "x=-0.3:-0.1").unwrap();
        assert_eq!((r.lo, r.hi), (-(0.3f64.next_up()), -(0.1f64.next_down())));
        // Distinct decimals with the same nearest f64: a (tiny) box with volume.
        let r = parse_region("--region", "x=0.1:0.10000000000000001").unwrap();
        assert!(r.lo < r.hi);
    }

    #[test]
    fn verify_rejects_bad_values() {
        let bad_region = |line: &str| match verify(&format!("m.rs --model A --region {line}")) {
            Err(ArgError::BadRegion { why, .. }) => why,
            other => panic!("{line}: {other:?}"),
        };
        assert!(bad_region("v=35:0").contains("LO < HI"));
        assert!(bad_region("v=1:1.0").contains("LO < HI"));
        assert!(bad_region("v=0.10000000000000001:0.1").contains("LO < HI"));
        assert!(bad_region("v=0:x").contains("`x` is not a decimal number"));
        assert!(bad_region("v=0:inf").contains("not a decimal number"));
        assert!(bad_region("v=0:1e400").contains("too large"));
        assert!(bad_region("v=0").contains("expected NAME=LO:HI"));
        assert!(bad_region("1v=0:1").contains("not a state name"));
        assert_eq!(
            verify("m.rs --model A --region v=0:1 d=0:1 v=2:3"),
            Err(ArgError::RegionTwice {
                flag: "--region",
                name: "v".into()
            })
        );
        let bad_number = |line: &str| match verify(&format!("m.rs --model A {line}")) {
            Err(ArgError::BadNumber { why, .. }) => why,
            other => panic!("{line}: {other:?}"),
        };
        assert_eq!(bad_number("--band 0"), "expected a number above 0");
        assert_eq!(bad_number("--band -1"), "expected a number above 0");
        assert_eq!(bad_number("--band nan"), "expected a finite number");
        assert_eq!(bad_number("--band wide"), "expected a number");
        assert_eq!(bad_number("--depth 1.5"), "expected a whole number");
        assert_eq!(bad_number("--depth -3"), "expected a whole number");
        assert_eq!(bad_number("--time-limit inf"), "expected a finite number");
        assert_eq!(bad_number("--time-limit 1e300"), "too long");
        assert_eq!(verify("m.rs"), Err(ArgError::NoModel("verify")));
        assert_eq!(verify("--model A"), Err(ArgError::NoFile("verify")));
        assert_eq!(
            verify("m.rs --model A --band 1 --safe-set"),
            Err(ArgError::BandAndSafeSet)
        );
        assert_eq!(
            verify("m.rs --model A --band 1 --band 2"),
            Err(ArgError::Twice("--band"))
        );
        assert!(matches!(
            verify("m.rs --model A --png"),
            Err(ArgError::NoValue { flag: "--png", .. })
        ));
        assert!(matches!(
            verify("m.rs --model A --latex"),
            Err(ArgError::Unexpected { .. })
        ));
    }

    fn check(line: &str) -> Result<CheckArgs, ArgError> {
        match parse(&args(&format!("check {line}")))? {
            Command::Check(c) => Ok(c),
            other => panic!("not a check command: {other:?}"),
        }
    }

    #[test]
    fn check_reads_every_option() {
        let c = check("m.rs --model Acc --states v=0:35 d=0:100 --samples 500 --seed 7").unwrap();
        assert_eq!(c.file, PathBuf::from("m.rs"));
        assert_eq!(c.model, "Acc");
        let names: Vec<&str> = c.states.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["v", "d"]);
        assert_eq!((c.states[0].lo, c.states[0].hi), (0.0, 35.0));
        assert_eq!((c.samples, c.seed), (Some(500), Some(7)));
        let c = check("--model=Acc --samples=3 m.rs").unwrap();
        assert_eq!((c.samples, c.seed, c.states.len()), (Some(3), None, 0));
        assert_eq!(
            parse(&args("check m.rs --model A --help")),
            Ok(Command::Help(Some(Sub::Check)))
        );
    }

    #[test]
    fn check_rejects_bad_values() {
        assert_eq!(check("m.rs"), Err(ArgError::NoModel("check")));
        assert_eq!(check("--model A"), Err(ArgError::NoFile("check")));
        for bad in ["0", "-3", "1.5", "many"] {
            assert!(
                matches!(
                    check(&format!("m.rs --model A --samples {bad}")),
                    Err(ArgError::BadNumber {
                        flag: "--samples",
                        ..
                    }) | Err(ArgError::Unexpected { .. })
                ),
                "--samples {bad}"
            );
        }
        assert!(matches!(
            check("m.rs --model A --seed -1"),
            Err(ArgError::BadNumber { flag: "--seed", .. })
        ));
        assert_eq!(
            check("m.rs --model A --states v=0:1 v=2:3"),
            Err(ArgError::RegionTwice {
                flag: "--states",
                name: "v".into()
            })
        );
        assert!(matches!(
            check("m.rs --model A --states v=1:0"),
            Err(ArgError::BadRegion {
                flag: "--states",
                ..
            })
        ));
        assert_eq!(
            check("m.rs --model A --seed 1 --seed 2"),
            Err(ArgError::Twice("--seed"))
        );
        assert!(matches!(
            check("m.rs --model A --band 1"),
            Err(ArgError::Unexpected { .. })
        ));
    }
}
