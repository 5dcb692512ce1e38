//! The model is `Send + Sync`, and evaluation from several threads at once (each with its own thread-local
//! buffers) gives the single-threaded values.

use crate::common::*;
use crate::models::interp;
use rcbf::{Bounding, Interval, Model, ParamBoxes};
use rcbf_interp::InterpretedModel;

const SHOULDER: &str = include_str!("../../../models/src/shoulder.rs");

fn rows(m: &InterpretedModel, offset: f64) -> Vec<Interval> {
    let (pb, rb) = (m.default_param_box(), m.default_rate_box());
    let mut out = Vec::new();
    let mut lg = vec![Interval::ZERO; m.n_input()];
    for k in 0..200 {
        let t = offset + k as f64 * 0.01;
        let x = [
            t.sin(),
            (2.0 * t).cos(),
            0.3 * t.sin(),
            4.0 * t.cos(),
            -3.0 * t.sin(),
            t.cos(),
        ];
        let xb: Vec<Interval> = x
            .iter()
            .map(|&v| Interval::new(v - 0.01, v + 0.01))
            .collect();
        for i in 0..m.n_barrier() {
            out.push(m.barrier_row(i, &x, ParamBoxes::new(pb, rb), Bounding::default(), &mut lg));
            out.extend(&lg);
            out.push(m.barrier_row_box(
                i,
                &xb,
                ParamBoxes::new(pb, rb),
                Bounding::default(),
                &mut lg,
            ));
            out.extend(&lg);
        }
    }
    out
}

#[test]
fn shared_between_threads() {
    fn sync<T: Send + Sync>(_: &T) {}
    let m = interp(SHOULDER, "Shoulder");
    sync(&m);
    let expected: Vec<Vec<Interval>> = (0..4).map(|t| rows(&m, t as f64)).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..4)
            .map(|t| {
                let m = &m;
                s.spawn(move || rows(m, t as f64))
            })
            .collect();
        for (h, e) in handles.into_iter().zip(&expected) {
            let got = h.join().expect("no panic");
            assert_same_iv("rows from a thread", &got, e);
        }
    });
}
