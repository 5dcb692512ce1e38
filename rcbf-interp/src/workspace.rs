//! The value buffers of the interpreter, one set per thread.
//!
//! Generated code keeps its temporaries on the stack; the interpreter's programs have sizes known only at run
//! time, so their values live in vectors. A buffer inside the model behind a `RefCell` would make the model
//! `!Sync`, and the verifier evaluates one model from many threads at once (rayon), so the buffers are
//! thread-local instead: each thread grows its own once to the largest program it runs, and a warm call
//! allocates nothing. A call that finds its thread's buffers already borrowed (it cannot happen inside this
//! crate, which never nests them) or the thread-local destroyed (a call from a thread's destructor) runs on
//! fresh buffers instead.

use rcbf_interval::Interval;
use std::cell::RefCell;

/// The buffers of one enclosure call (`forms::FormProg::tighten`).
#[derive(Debug, Default)]
pub(crate) struct FormBuffers {
    /// The box z (d).
    pub(crate) z: Vec<Interval>,
    /// The Jacobian over z (K·d).
    pub(crate) jac: Vec<Interval>,
    /// `bounds::Scratch` (d, d, then K five times).
    pub(crate) corner: Vec<Interval>,
    pub(crate) center: Vec<Interval>,
    pub(crate) vals: Vec<Interval>,
    pub(crate) vals_lo: Vec<Interval>,
    pub(crate) col: Vec<Interval>,
    pub(crate) acc: Vec<Interval>,
    pub(crate) at_center: Vec<Interval>,
    /// The slots of the quantities' program, run by the `eval` evaluator (and for the Jacobian).
    pub(crate) eval_vals: Vec<Interval>,
    /// The slots of a Jacobian column's program, run by the `jcol` evaluator.
    pub(crate) jcol_vals: Vec<Interval>,
}

/// Every buffer a `Model` method of the interpreter uses.
#[derive(Debug, Default)]
pub(crate) struct Workspace {
    /// The slots of a point-mode run.
    pub(crate) point: Vec<f64>,
    /// The slots of the natural pass.
    pub(crate) natural: Vec<Interval>,
    /// The natural enclosures of a form set's quantities (K).
    pub(crate) nat: Vec<Interval>,
    /// The tightened enclosures (K).
    pub(crate) tight: Vec<Interval>,
    /// The natural-only flags (K).
    pub(crate) only: Vec<bool>,
    /// The enclosure call's.
    pub(crate) forms: FormBuffers,
}

thread_local! {
    static WORKSPACE: RefCell<Workspace> = RefCell::new(Workspace::default());
}

/// Run `f` on this thread's workspace (or on a fresh one, see the module docs).
pub(crate) fn with<R>(f: impl FnOnce(&mut Workspace) -> R) -> R {
    let mut f = Some(f);
    let done = WORKSPACE.try_with(|cell| {
        let mut w = cell.try_borrow_mut().ok()?;
        f.take().map(|f| f(&mut w))
    });
    if let Ok(Some(r)) = done {
        return r;
    }
    match f.take() {
        Some(f) => f(&mut Workspace::default()),
        // `f` was taken only on the path that returned above.
        None => unreachable!("the workspace closure ran and returned"),
    }
}
