//! The usage and the help texts: the overview and one text per subcommand.

use crate::args::Sub;

/// The usage of every subcommand, printed after each command-line error.
pub(crate) const USAGE: &str = "\
usage: rcbf expand FILE [--model NAME]
       rcbf derive FILE [--model NAME] [--latex]
       rcbf verify FILE --model NAME [--region NAME=LO:HI ...] [--band EPS | --safe-set]
                   [--depth N] [--time-limit S] [--json PATH] [--png DIR] [--svg DIR] [--quiet]
       rcbf check FILE --model NAME [--states NAME=LO:HI ...] [--samples N] [--seed S]
       rcbf help [COMMAND] | rcbf --help | rcbf --version";

const OVERVIEW: &str = "\
Reads the rcbf_model! declarations of a Rust file and shows what the macro makes of them; nothing is
compiled or installed.

commands:
  expand   the Rust that rcbf_model! generates for the file's models, pretty-printed
  derive   what the macro derived, readable or LaTeX: per barrier h, alpha(h), L_f h, L_g h,
           dh/dtheta, q = L_f h + alpha(h) + dh/dtheta.thetadot and its Jacobian, the affine split
  verify   where a declared barrier is a robust CBF under the input bounds, before deployment
  check    the derivatives and every enclosure the macro generates, tested against sampling
  help     this text; `rcbf help COMMAND` for one command

options:
  -h, --help     this text (after a command, that command's: `rcbf verify --help`)
  -V, --version  the version

exit status: 0 done; 1 the command failed (a file that cannot be read, a declaration with errors, no
such model); 64 the command line is wrong (the message and the usage are printed on stderr). verify
and check have their own statuses: `rcbf help verify`, `rcbf help check`.";

const EXPAND: &str = "\
usage: rcbf expand FILE [--model NAME]

The Rust that rcbf_model! generates for each model declared in FILE, pretty-printed (what the compiler
sees; the committed snapshots in models/expanded are this output).

options:
  --model NAME  only the invocation that declares NAME
  -h, --help    this text";

const DERIVE: &str = "\
usage: rcbf derive FILE [--model NAME] [--latex]

What rcbf_model! derived for each model declared in FILE: f and g; the region, if declared; per
barrier h, alpha(h), L_f h, L_g h, dh/dtheta, L_f h + alpha(h), q = L_f h + alpha(h) + dh/dtheta.thetadot
and its Jacobian in (theta, thetadot), and for `method = affine` the affine split; the same for the
Lyapunov function.

options:
  --model NAME  only the model NAME
  --latex       the quantities as the lines of a LaTeX align* environment
  -h, --help    this text";

const VERIFY: &str = "\
usage: rcbf verify FILE --model NAME [--region NAME=LO:HI ...] [--band EPS | --safe-set]
                   [--depth N] [--time-limit S] [--json PATH] [--png DIR] [--svg DIR] [--quiet]

Before deployment, where the barriers of model NAME in FILE are robust CBFs under its input bounds: the
region of the states is split into cells by bisection, and each cell ends proven (for every state in it
and every parameter and rate in their boxes, some admissible input meets the robust row), refuted (a
state where no input does: a counterexample) or undecided at the depth or time limit.

The model is read from FILE and interpreted, with the same operations as the code rcbf_model! generates:
nothing is compiled. The report (per barrier, and jointly where bands meet: the proven, refuted and
undecided shares of the band, the worst counterexamples with their worst parameters) is printed on
stdout. `rcbf::verify::verify` does the same from Rust, for a test that asserts a barrier is valid.

options:
  --model NAME         the model (required)
  --region NAME=LO:HI  the interval of state NAME, in place of the declared region's; several may follow
                       one --region (`--region v=0:35 d=0:100`) or it may be repeated. A model that
                       declares no region needs one for every state. Decimals, LO < HI, rounded outward
  --band EPS           verify the band 0 <= h <= EPS along each barrier's boundary (EPS > 0)
  --safe-set           verify the whole safe set h >= 0 in the region instead of a band
  --depth N            the deepest bisection of a cell
  --time-limit S       stop after S seconds (S > 0); the cells left are undecided
  --json PATH          write the report as JSON to PATH
  --png DIR            write a picture of each 2-D slice into DIR (MODEL_STATE_STATE.png, one per pair
                       of states, the other states at the region's centre)
  --svg DIR            the same pictures as SVG
  --quiet              no progress bar, only the summary
  -h, --help           this text

Options left out take the verifier's defaults. An option given twice is an error.

exit status: 0 every band proven; 1 a counterexample found; 2 cells left undecided (none refuted);
3 the verification could not run (a file that cannot be read, a declaration with errors, no such model,
a bad region); 64 the command line is wrong.";

const CHECK: &str = "\
usage: rcbf check FILE --model NAME [--states NAME=LO:HI ...] [--samples N] [--seed S]

Tests what rcbf_model! derived for model NAME in FILE against sampling, at random states of a box: the
derivatives (L_f h, L_g h, dh/dtheta, and those of V) against central finite differences of h and V
themselves; every enclosure form (natural, remainder, centered, mixed, default, tightest; joint and
separate rates; the row the filter uses) against point values at box vertices, edge points, random
points and a local search for each extreme, with no tolerance; the width of each form against the
sampled width; the affine split of `method = affine` barriers against the quantity it splits.

The model is read from FILE and interpreted, with the same operations as the generated code, so the
report is the one `rcbf::testing::check` gives on the compiled model with the same options and seed.
One line per quantity is printed on stdout, then the failures with their states and points, and what
was skipped (near a kink or pole) and why.

options:
  --model NAME          the model (required)
  --states NAME=LO:HI   the interval state NAME is drawn from, in place of the declared region's; several
                        may follow one --states, or it may be repeated. A model that declares no region
                        needs one for every state. Decimals, LO < HI, rounded outward
  --samples N           the number of random states (N >= 1)
  --seed S              the seed of the sampler (the same seed gives the same report)
  -h, --help            this text

Options left out take the defaults of rcbf::testing::Config. An option given twice is an error.

exit status: 0 every check passed; 1 a check failed; 3 the check could not run (a file that cannot be
read, a declaration with errors, no such model, a bad box); 64 the command line is wrong.";

/// The help of `sub`, or the overview; begins with the name and version.
pub(crate) fn text(sub: Option<Sub>) -> String {
    let head = format!("rcbf {}", env!("CARGO_PKG_VERSION"));
    match sub {
        None => format!(
            "{head}: the command line of rcbf (robust control barrier functions)\n\n{USAGE}\n\n{OVERVIEW}\n"
        ),
        Some(Sub::Expand) => format!("{head}\n\n{EXPAND}\n"),
        Some(Sub::Derive) => format!("{head}\n\n{DERIVE}\n"),
        Some(Sub::Verify) => format!("{head}\n\n{VERIFY}\n"),
        Some(Sub::Check) => format!("{head}\n\n{CHECK}\n"),
    }
}
