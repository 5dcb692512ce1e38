//! No heap allocation per call once a thread's buffers are warm.
//!
//! A counting global allocator (this test binary only) counts every `alloc`, `alloc_zeroed` and `realloc` of
//! the current thread. After one warm-up round, many rounds of every `Model` method of interpreted models (the
//! enclosure forms, the affine splits, the state-box methods, the `bound` items) must allocate nothing: the
//! programs run in the thread-local buffers grown in the warm-up.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use rcbf::{BoundForm, Bounding, Interval, Model, ParamBoxes};
use rcbf_interp::InterpretedModel;

struct Counting;

thread_local! {
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn bump() {
    // `try_with`: the thread-local may already be gone while the thread shuts down.
    let _ = COUNT.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every method forwards to the system allocator unchanged; counting has no effect on the memory.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    COUNT.with(|c| c.get())
}

/// Buffers of the declared sizes, allocated once.
struct Buffers {
    x: Vec<f64>,
    xb: Vec<Interval>,
    th: Vec<f64>,
    thd: Vec<f64>,
    out: Vec<f64>,
    out_iv: Vec<Interval>,
    lg: Vec<f64>,
    dh: Vec<f64>,
    lg_iv: Vec<Interval>,
    dh_iv: Vec<Interval>,
    split: [Vec<f64>; 4],
    split_iv: [Vec<Interval>; 4],
}

impl Buffers {
    fn of(m: &dyn Model) -> Buffers {
        let (n, k, p) = (m.n_state(), m.n_input(), m.n_param());
        Buffers {
            x: vec![0.0; n],
            xb: vec![Interval::ZERO; n],
            th: m.default_param_box().iter().map(|b| b.mid()).collect(),
            thd: m.default_rate_box().iter().map(|b| b.mid()).collect(),
            out: vec![0.0; n * k.max(1) + k * k],
            out_iv: vec![Interval::ZERO; n * k.max(1)],
            lg: vec![0.0; k],
            dh: vec![0.0; p],
            lg_iv: vec![Interval::ZERO; k],
            dh_iv: vec![Interval::ZERO; p],
            split: [vec![0.0; p], vec![0.0; p * k], vec![0.0; p], vec![0.0; k]],
            split_iv: [
                vec![Interval::ZERO; p],
                vec![Interval::ZERO; p * k],
                vec![Interval::ZERO; p],
                vec![Interval::ZERO; k],
            ],
        }
    }
}

/// One round of every method at a state derived from `t`.
fn round(m: &InterpretedModel, b: &mut Buffers, t: f64) {
    for (j, (x, xb)) in b.x.iter_mut().zip(&mut b.xb).enumerate() {
        *x = (t + j as f64).sin() * 2.0 + 5.0;
        *xb = Interval::new(*x - 0.05, *x + 0.05);
    }
    let boxes = ParamBoxes::new(m.default_param_box(), m.default_rate_box());
    m.f(&b.x, &b.th, &mut b.out);
    m.g(&b.x, &b.th, &mut b.out);
    m.cost(&b.x, &mut b.out);
    m.f_box(&b.xb, boxes.theta, &mut b.out_iv);
    m.g_box(&b.xb, boxes.theta, &mut b.out_iv);
    for i in 0..m.n_barrier() {
        m.barrier(i, &b.x, &b.th);
        m.barrier_point(i, &b.x, &b.th, &b.thd, &mut b.lg, &mut b.dh);
        m.barrier_box(i, &b.xb, boxes.theta);
        for form in BoundForm::ALL {
            for joint in [true, false] {
                let bounding = Bounding { form, joint };
                m.barrier_enclosure(i, &b.x, boxes, bounding, &mut b.lg_iv, &mut b.dh_iv);
                m.barrier_row(i, &b.x, boxes, bounding, &mut b.lg_iv);
                m.barrier_row_box(i, &b.xb, boxes, bounding, &mut b.lg_iv);
            }
        }
        let [phi, rho, psi, tau] = &mut b.split;
        m.barrier_affine(i, &b.x, phi, rho, psi, tau);
        let [phi, rho, psi, tau] = &mut b.split_iv;
        m.barrier_affine_box(i, &b.xb, phi, rho, psi, tau);
    }
    let [phi, rho, _, tau] = &mut b.split;
    m.lyapunov_affine(&b.x, phi, rho, tau);
    m.lyapunov(&b.x, &b.th);
    m.lyapunov_point(&b.x, &b.th, &mut b.lg);
    m.lyapunov_enclosure(&b.x, boxes.theta, &mut b.lg_iv);
    for i in 0..m.bound_names().len() {
        m.bound(i, &b.x, &b.th);
        for form in BoundForm::ALL {
            let _ = m.bound_enclosure(i, &b.x, boxes.theta, form);
        }
    }
}

#[test]
fn warm_calls_allocate_nothing() {
    let sources = [
        (include_str!("../../models/src/shoulder.rs"), "Shoulder"),
        (
            include_str!("../../models/src/shoulder.rs"),
            "ShoulderAffine",
        ),
        (
            include_str!("../../models/src/acc_unknown.rs"),
            "AccUnknownMass",
        ),
        (
            include_str!("../../models/src/acc.rs"),
            "AccKnownMassAffine",
        ),
    ];
    let zoo = InterpretedModel::from_source(include_str!("../../models/src/zoo.rs"), "BoundZoo")
        .expect("the zoo");
    let mut models: Vec<InterpretedModel> = sources
        .iter()
        .map(|(src, name)| InterpretedModel::from_source(src, name).expect("a model"))
        .collect();
    models.push(zoo);
    for m in &models {
        let mut b = Buffers::of(m);
        round(m, &mut b, 0.0);
        let before = allocations();
        for k in 0..200 {
            round(m, &mut b, k as f64 * 0.1);
        }
        assert_eq!(allocations() - before, 0, "{}", m.name());
    }
}
