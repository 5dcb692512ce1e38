//! The evaluation of issue 17: for the paper's models and the five non-affine models of
//! `rcbf_models::nonaffine`, how much of the true robust input set today's rCBF-MM row admits, at how many of
//! the states with a true robust margin of at least 0.05 it admits a robust input, whether everything it admits
//! is robust (by the oracle of `rcbf_models::oracle`), and what the closed loop under adversarial θ*(t) does
//! (fallback steps, violations of the true safe set). The method and the reading of every column:
//! `rcbf_models::joint_eval` and docs/joint.md.
//!
//! ```text
//! cargo run --release --example joint_eval                      # 1000 states, 20 runs per model
//! cargo run --release --example joint_eval -- --states 200 --runs 5
//! ```
//!
//! Each model gets two lines: today's rCBF-MM row and the joint row (`JointRow::ON` on every barrier).

use std::time::Instant;

use rcbf::Model;
use rcbf_models::joint_eval::{
    closed_loop, evaluate, for_each_case, joint, not_contained, oracle_states, today, Case,
    CaseVisitor, JointRowUnderTest, TodayRow,
};

struct Table {
    states: usize,
    runs: usize,
    seed: u64,
}

impl CaseVisitor for Table {
    fn visit<M: Model + Clone>(&mut self, case: Case<M>) {
        let t = Instant::now();
        let (grid, oracle) = oracle_states(&case, self.states, self.seed);
        let t_oracle = t.elapsed().as_secs_f64();
        let mut row = TodayRow::new(case.model.clone()).expect("today's filter");
        let r = evaluate(&mut row, &grid, &oracle);
        let lp = closed_loop(&case, today, self.runs, self.seed).expect("closed loop");
        println!(
            "| {} | today | {} | {} | {:.3} ({}/{}) | {:.3} ({}/{}) | {} | {} | – | {}/{} ({} runs) | {} ({} clean) | {:.3e} | {:.1} s |",
            case.name,
            r.states,
            grid.len(),
            r.fraction_admitted(),
            r.admitted_robust,
            r.robust_pairs,
            r.fraction_robust_states(),
            r.robust_states_admitting,
            r.robust_states,
            r.unsound,
            r.missed_states,
            lp.fallback_steps,
            lp.steps,
            lp.runs_with_fallback,
            lp.violations,
            lp.clean_violations,
            lp.clean_min_h,
            t_oracle,
        );
        if lp.errors.0 > 0 {
            println!("|   {} runs with errors: {} |", lp.errors.0, lp.errors.1);
        }
        let mut joint_row = JointRowUnderTest::new(case.model.clone()).expect("joint filter");
        let j = evaluate(&mut joint_row, &grid, &oracle);
        let mut today_row = TodayRow::new(case.model.clone()).expect("today's filter");
        let lost = not_contained(&mut today_row, &mut joint_row, &grid, &oracle);
        let jl = closed_loop(&case, joint, self.runs, self.seed).expect("closed loop");
        println!(
            "| {} | joint | {} | {} | {:.3} ({}/{}) | {:.3} ({}/{}) | {} | {} | {lost} | {}/{} ({} runs) | {} ({} clean) | {:.3e} | |",
            case.name,
            j.states,
            grid.len(),
            j.fraction_admitted(),
            j.admitted_robust,
            j.robust_pairs,
            j.fraction_robust_states(),
            j.robust_states_admitting,
            j.robust_states,
            j.unsound,
            j.missed_states,
            jl.fallback_steps,
            jl.steps,
            jl.runs_with_fallback,
            jl.violations,
            jl.clean_violations,
            jl.clean_min_h,
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str, default: usize| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .map_or(default, |v| v.parse().expect("a number"))
    };
    let mut table = Table {
        states: arg("--states", 1000),
        runs: arg("--runs", 20),
        seed: arg("--seed", 17) as u64,
    };
    println!(
        "{} states per model (seed {}), {} closed-loop runs per model",
        table.states, table.seed, table.runs
    );
    println!("| model | row | states | inputs per state | true robust set admitted | robust states (margin >= 0.05) admitting | unsound pairs | missed states | pairs of today's set not admitted | fallback steps | violations | clean min h | oracle time |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for_each_case(&mut table);
}
