//! Many states at once: the robust rows ([`RowBatch`]) and the controller's answer ([`StepBatch`]) for $N$
//! states, into buffers that are reused from call to call, with a status per state, on one thread or on
//! several.
//!
//! ```
//! # use rcbf_runtime::{Model, SafetyFilter};
//! # use rcbf_runtime::batch::{RowBatch, StepBatch};
//! # fn demo<M: Model + Send + Clone>(model: M, states: &[f64]) -> Result<(), Box<dyn std::error::Error>> {
//! let mut filter = SafetyFilter::new(model.clone())?;
//! let mut rows = RowBatch::new();
//! rows.evaluate(&mut filter, states)?;             // states: N states, one after the other
//! for k in 0..rows.len() {
//!     match rows.status(k) {
//!         Ok(()) => { let _row = rows.mm(k, 0); }  // barrier 0's rCBF-MM row at state k
//!         Err(e) => eprintln!("state {k}: {e}"),   // that state only; the others are evaluated
//!     }
//! }
//! // The answers of the QP, on two threads: one controller per thread, built alike.
//! let mut workers = vec![SafetyFilter::new(model.clone())?, SafetyFilter::new(model)?];
//! let mut steps = StepBatch::new();
//! let nominal = vec![0.0; workers[0].model().n_input()];
//! steps.run_parallel(&mut workers, states, &nominal)?;
//! # Ok(()) }
//! ```
//!
//! # What a batch computes
//!
//! **Exactly what single calls compute, bit for bit.** A batch does not evaluate anything itself: state $k$'s
//! rows are those of [`RobustController::assemble`] (or the filter's) at $x_k$, read through
//! [`ControlCore::mm_row`] and [`ControlCore::affine_row`]; state $k$'s answer is that of
//! [`RobustController::control`] (or [`SafetyFilter::filter`]) at $x_k$ with its reference. The rigour and
//! every check are therefore those of the single step, unchanged (outward-rounded enclosures, the finiteness
//! checks with the parameters responsible, the verified QP answer, the fallback), and a change to the single
//! step reaches the batch without a line here. The facade's test `batch` compares both bit for bit on the
//! ACC models and the shoulder, with the dense solver and with Clarabel, and with the rows over a sample
//! period.
//!
//! **History-free, so deterministic.** A controller carries two things from step to step that change an
//! answer: the dense solver's warm start (the rows active at the last optimum are tried first, which can
//! change the last bits of the next answer) and the default CLF weight, scaled at its first step. A batch
//! removes both, so that state $k$'s answer depends on $x_k$ (and its reference) alone, not on which states
//! came before it, on which thread ran it or on how the states were split:
//! * every state is solved after [`ControlCore::forget_warm_start`], as the first step of a new controller
//!   (what it costs on the ACC sweeps: BENCHMARKS.md, "Batches"). It is needed: with the warm start kept,
//!   the test against single calls fails at the third state of its ACC sweep, where the input differs in
//!   its last bits (−2764.4613381893046 against −2764.4613381893005);
//! * a default CLF weight that is still unscaled is scaled at the batch's first state $x_0$, on every
//!   controller of the batch, before any state is solved (what a control loop starting at $x_0$ does).
//!
//! The rows need neither: they are a function of the state and the settings.
//!
//! **A status per state.** A state whose rows or step fail (a NaN state, a state outside the domain of a
//! `sqrt` or `ln`, an unbounded enclosure, an infeasible step with [`Fallback::Fail`], a QP error) gets its
//! own [`FilterError`], exactly the error the single call returns, and every other state is still
//! evaluated. The numbers of a failed state are NaN, never the stale values of another state. Only what
//! concerns the whole batch is an error of the call ([`BatchError`]): a slice of states that is not a whole
//! number of states, a reference of the wrong length, no controller, or controllers that visibly differ.
//!
//! # Layout: structure of arrays
//!
//! The states come as one slice, state after state (`states[k*n..(k+1)*n]` is $x_k$). Each field of the rows
//! is one array over the states, state-major: for the $r$-th MM barrier ([`RowBatch::mm_barriers`]) at state
//! $k$, `g_lo[(k*n_mm + r)*m + j]` for input $j$ and `rhs[k*n_mm + r]`; for the $r$-th affine barrier
//! ([`RowBatch::affine_barriers`]) `phi[(k*n_l + r)*p + i]`, `rho[((k*n_l + r)*p + i)*m + j]`, `psi` like
//! `phi`, `sigma[k*n_l + r]`, `tau[(k*n_l + r)*m + j]`. A consumer that scans one quantity over all states
//! (the smallest `rhs`, say) reads one contiguous array; [`RowBatch::mm`] and [`RowBatch::affine`] give one
//! state's row as slices. The answers are `u[k*m + j]` and `delta[k]` ([`StepBatch`]). The CLF row of a
//! controller is formed (its failure is the state's failure, as in the single step) but not stored: a
//! [`SafetyFilter`] on the same model gives the barrier rows without computing it.
//!
//! # Allocation
//!
//! The buffers grow to the largest batch seen and are reused: after a first call of the same size or larger (the
//! warm-up), a call on one thread allocates nothing (`tests/alloc.rs`), except for the message of a state's error
//! (as in the single step, the error path formats its message). [`RowBatch::evaluate_parallel`] and
//! [`StepBatch::run_parallel`] start their threads with [`std::thread::scope`] at every call: spawning a thread
//! allocates (its stack and handle), a fixed number of allocations per thread and call (four on Linux with two
//! controllers, `tests/alloc.rs` prints them), none per state (also tested); with one controller no thread is
//! started and nothing is allocated. A persistent pool would avoid that at the price of a dependency or of
//! synchronisation code; on 4096 ACC states the two-thread calls execute 3 more instructions per state than the
//! one-thread calls (0.1 %, callgrind), so the spawn is not what decides whether threads pay.
//!
//! # Threads
//!
//! A controller is mutable state (its rows, its QP's work space), so each thread needs its own: the parallel
//! calls take a slice of controllers, one per thread, built alike by the caller (nothing here can clone a
//! model's constants or a cost closure). What can be compared is checked before any state is evaluated (the
//! model's name and dimensions, the barrier methods and boundings, the sets' boxes, the solver, the fallback,
//! the sample period, the CLF weight): a difference is [`BatchError::WorkersDiffer`]. The states are split
//! into as many contiguous chunks as there are controllers, the first on the calling thread; each chunk
//! writes its own part of the buffers, so the output order is the input order, and since every state is
//! history-free the results are identical to the one-thread call whatever the split (tested). No dependency:
//! rayon is not a dependency of the runtime, and a batch needs nothing beyond a scoped spawn.
//!
//! # No structural gain
//!
//! A batch is a loop over the single step plus threads. What a batch could hoist out of the loop is already
//! out of it: the sets, the boxes, the boundings, the QP's layout and work space are built once per controller,
//! and the per-state part is the generated enclosure or split at $x_k$ and the QP at $x_k$, both of which
//! depend on the state. Writing the rows straight into the arrays instead of through the controller's rows
//! would save a copy of $m + 1$ numbers per MM row and duplicate the assembly and its checks. Measured in
//! instructions (callgrind, `benches/batch.rs`, BENCHMARKS.md "Batches"), on the ACC: an rCBF-MM row costs
//! 3 385 instructions per state in a batch against 3 234 for `assemble` in a loop (+4.7 %: the copy into
//! the arrays and the status); a full step 15 345 against 15 265 for `control` after `forget_warm_start` in a
//! loop (+0.5 %), and forgetting the warm start costs 0.3 % (15 222 warm). Writing the status only when it
//! changes was tried and measured worse (3 412; with element-wise copies instead of `copy_from_slice`,
//! 3 431), so the loop stays as simple as it is.

use std::thread;

use super::{ControlCore, ControlStatus, RobustController, SafetyFilter};
use crate::dimension::DimensionError;
use crate::error::FilterError;
use crate::model::{BarrierMethod, Model};

#[cfg(doc)]
use super::Fallback;

/// An error that concerns a whole batch (each state's own error is in its status).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BatchError {
    /// The states are not a whole number of states, or a reference has the wrong length.
    #[error(transparent)]
    Dimension(#[from] DimensionError),
    /// A parallel call was given no controller.
    #[error("a parallel batch needs at least one controller")]
    NoWorkers,
    /// The controllers of a parallel call differ in a setting that changes the results.
    #[error("controller {worker} of the batch differs from controller 0 in {what}")]
    WorkersDiffer {
        /// The index of the controller that differs.
        worker: usize,
        /// The setting.
        what: &'static str,
    },
    /// Scaling the default CLF weight at the batch's first state failed (the QP could not be rebuilt).
    #[error("scaling the CLF weight at the batch's first state: {0}")]
    Prepare(FilterError),
}

mod sealed {
    use super::*;

    /// What a batch does with a controller: implemented for [`RobustController`] and [`SafetyFilter`] only.
    pub trait Sealed {
        type M: Model;
        fn core_ref(&self) -> &ControlCore<Self::M>;
        fn core_mut(&mut self) -> &mut ControlCore<Self::M>;
        /// The rows at `x`, as the public `assemble`.
        fn assemble_at(&mut self, x: &[f64]) -> Result<(), FilterError>;
        /// The step at `x`, as the public `control` or `filter`.
        fn step_at(
            &mut self,
            x: &[f64],
            r: &[f64],
            u: &mut [f64],
        ) -> Result<ControlStatus, FilterError>;
        /// Scale the default CLF weight at `x0` if it is still unscaled (what the first `control` does).
        fn prepare(&mut self, x0: &[f64]) -> Result<(), FilterError>;
    }

    impl<M: Model> Sealed for RobustController<M> {
        type M = M;
        fn core_ref(&self) -> &ControlCore<M> {
            &self.core
        }
        fn core_mut(&mut self) -> &mut ControlCore<M> {
            &mut self.core
        }
        fn assemble_at(&mut self, x: &[f64]) -> Result<(), FilterError> {
            self.core.assemble(x)
        }
        fn step_at(
            &mut self,
            x: &[f64],
            r: &[f64],
            u: &mut [f64],
        ) -> Result<ControlStatus, FilterError> {
            self.control(x, r, u)
        }
        fn prepare(&mut self, x0: &[f64]) -> Result<(), FilterError> {
            self.scale_clf_weight(x0)
        }
    }

    impl<M: Model> Sealed for SafetyFilter<M> {
        type M = M;
        fn core_ref(&self) -> &ControlCore<M> {
            self
        }
        fn core_mut(&mut self) -> &mut ControlCore<M> {
            self
        }
        fn assemble_at(&mut self, x: &[f64]) -> Result<(), FilterError> {
            let core: &mut ControlCore<M> = self;
            core.assemble(x)
        }
        fn step_at(
            &mut self,
            x: &[f64],
            r: &[f64],
            u: &mut [f64],
        ) -> Result<ControlStatus, FilterError> {
            self.filter(x, r, u)
        }
        fn prepare(&mut self, _x0: &[f64]) -> Result<(), FilterError> {
            Ok(())
        }
    }
}

/// A controller a batch can run: [`RobustController`] or [`SafetyFilter`] (sealed). A batch takes its
/// settings as they are (sets, solver, fallback, bounding, cost, sample period).
pub trait BatchController: sealed::Sealed {}
impl<M: Model> BatchController for RobustController<M> {}
impl<M: Model> BatchController for SafetyFilter<M> {}

impl<M: Model> ControlCore<M> {
    /// Forget the dense solver's warm start: the next step solves its QP as the first step of a newly built
    /// controller would (the rows active at the last answer are no longer tried first). Every state of a
    /// batch is solved after this ([`StepBatch`]), so that its answer does not depend on the states before it.
    /// A control loop has no reason to call it: the warm start is what makes consecutive steps cheap.
    pub fn forget_warm_start(&mut self) {
        self.qp.forget_warm_start();
    }
}

/// The number of states in `states` for `n` states per state vector.
fn count_states(n: usize, states: &[f64]) -> Result<usize, BatchError> {
    if n == 0 || states.len() % n != 0 {
        return Err(DimensionError {
            what: "states (a whole number of states of the model's length)",
            expected: n * (states.len() / n.max(1) + 1),
            found: states.len(),
        }
        .into());
    }
    Ok(states.len() / n)
}

/// Checks the controllers of a parallel call against the first one (what can be compared).
fn check_workers<C: BatchController>(workers: &[C]) -> Result<(), BatchError> {
    let Some(first) = workers.first() else {
        return Err(BatchError::NoWorkers);
    };
    let a = first.core_ref();
    for (w, c) in workers.iter().enumerate().skip(1) {
        let b = c.core_ref();
        let differs = |what| Err(BatchError::WorkersDiffer { worker: w, what });
        let (ma, mb) = (a.model(), b.model());
        if ma.name() != mb.name()
            || (ma.n_state(), ma.n_input(), ma.n_param(), ma.n_barrier())
                != (mb.n_state(), mb.n_input(), mb.n_param(), mb.n_barrier())
        {
            return differs("the model");
        }
        if a.methods != b.methods || a.bounding != b.bounding {
            return differs("the barriers' methods or boundings");
        }
        if a.param_box() != b.param_box()
            || a.rate_box() != b.rate_box()
            || a.input_box() != b.input_box()
        {
            return differs("the parameter, rate or input box");
        }
        if a.solver() != b.solver() || a.fallback() != b.fallback() {
            return differs("the solver or the fallback");
        }
        if a.sample_period() != b.sample_period() {
            return differs("the sample period");
        }
        let clf = |c: &ControlCore<C::M>| c.clf.map(|k| (k.method, k.weight.to_bits(), k.unscaled));
        if clf(a) != clf(b) {
            return differs("the CLF row or its weight");
        }
    }
    Ok(())
}

/// Splits `0..len` into `parts` contiguous chunks (the first ones one longer), as chunk lengths.
fn chunk_len(len: usize, parts: usize, i: usize) -> usize {
    len / parts + usize::from(i < len % parts)
}

/// The robust barrier rows of a controller at $N$ states, structure of arrays (module documentation, "Layout"),
/// with a status per state. Build it once and call [`RowBatch::evaluate`] (or
/// [`RowBatch::evaluate_parallel`]) for each batch: the buffers are reused.
#[derive(Clone, Debug, Default)]
pub struct RowBatch {
    n: usize,
    m: usize,
    p: usize,
    len: usize,
    mm_index: Vec<usize>,
    l_index: Vec<usize>,
    /// Per barrier: its method and its index among the rows of that kind.
    slot: Vec<(BarrierMethod, usize)>,
    g_lo: Vec<f64>,
    g_hi: Vec<f64>,
    rhs: Vec<f64>,
    phi: Vec<f64>,
    rho: Vec<f64>,
    psi: Vec<f64>,
    sigma: Vec<f64>,
    tau: Vec<f64>,
    status: Vec<Result<(), FilterError>>,
}

/// One state's rCBF-MM row in a [`RowBatch`]: $\min_{G \in [g_{lo}, g_{hi}]} G u \ge \mathrm{rhs}$, the fields
/// of [`RobustRow`](crate::qp::RobustRow).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MmRowView<'a> {
    /// Lower bounds of $L_g h$ (length $m$).
    pub g_lo: &'a [f64],
    /// Upper bounds of $L_g h$ (length $m$).
    pub g_hi: &'a [f64],
    /// The right-hand side, $-\underline q$.
    pub rhs: f64,
}

/// One state's rCBF-L row in a [`RowBatch`]: the fields of [`AffineRow`](crate::qp::AffineRow).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AffineRowView<'a> {
    /// φ (length $p$).
    pub phi: &'a [f64],
    /// ρ ($p \times m$, row-major).
    pub rho: &'a [f64],
    /// ψ (length $p$).
    pub psi: &'a [f64],
    /// σ.
    pub sigma: f64,
    /// τ (length $m$).
    pub tau: &'a [f64],
}

/// The part of a [`RowBatch`]'s buffers that one chunk of states writes.
struct RowsMut<'a> {
    g_lo: &'a mut [f64],
    g_hi: &'a mut [f64],
    rhs: &'a mut [f64],
    phi: &'a mut [f64],
    rho: &'a mut [f64],
    psi: &'a mut [f64],
    sigma: &'a mut [f64],
    tau: &'a mut [f64],
    status: &'a mut [Result<(), FilterError>],
}

/// The lengths per state of each field: `(g, rhs, phi, rho, sigma, tau)` (`g` for `g_lo` and `g_hi`, `phi`
/// also for `psi`).
#[derive(Clone, Copy)]
struct RowStrides {
    g: usize,
    rhs: usize,
    phi: usize,
    rho: usize,
    sigma: usize,
    tau: usize,
}

impl<'a> RowsMut<'a> {
    /// The first `k` states and the rest.
    fn split_at(self, k: usize, s: RowStrides) -> (RowsMut<'a>, RowsMut<'a>) {
        let (g_lo, g_lo2) = self.g_lo.split_at_mut(k * s.g);
        let (g_hi, g_hi2) = self.g_hi.split_at_mut(k * s.g);
        let (rhs, rhs2) = self.rhs.split_at_mut(k * s.rhs);
        let (phi, phi2) = self.phi.split_at_mut(k * s.phi);
        let (rho, rho2) = self.rho.split_at_mut(k * s.rho);
        let (psi, psi2) = self.psi.split_at_mut(k * s.phi);
        let (sigma, sigma2) = self.sigma.split_at_mut(k * s.sigma);
        let (tau, tau2) = self.tau.split_at_mut(k * s.tau);
        let (status, status2) = self.status.split_at_mut(k);
        (
            RowsMut {
                g_lo,
                g_hi,
                rhs,
                phi,
                rho,
                psi,
                sigma,
                tau,
                status,
            },
            RowsMut {
                g_lo: g_lo2,
                g_hi: g_hi2,
                rhs: rhs2,
                phi: phi2,
                rho: rho2,
                psi: psi2,
                sigma: sigma2,
                tau: tau2,
                status: status2,
            },
        )
    }
}

impl RowBatch {
    /// An empty batch; the first evaluation sizes it.
    pub fn new() -> RowBatch {
        RowBatch::default()
    }

    /// Number of states of the last evaluation.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the last evaluation had no state.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The rows of every barrier of `ctrl` at every state of `states` (state after state, `n_state` numbers
    /// each), on the calling thread. Errors: only a `states` that is not a whole number of states; each
    /// state's own error is its [`RowBatch::status`].
    pub fn evaluate<C: BatchController>(
        &mut self,
        ctrl: &mut C,
        states: &[f64],
    ) -> Result<(), BatchError> {
        let len = count_states(ctrl.core_ref().model().n_state(), states)?;
        self.shape(ctrl.core_ref(), len);
        let (out, s) = self.parts();
        rows_chunk(ctrl, states, out, s);
        Ok(())
    }

    /// [`RowBatch::evaluate`] on `workers.len()` threads, one controller each (built alike: module
    /// documentation, "Threads"); the results are those of [`RowBatch::evaluate`] on any one of them, bit for
    /// bit.
    pub fn evaluate_parallel<C: BatchController + Send>(
        &mut self,
        workers: &mut [C],
        states: &[f64],
    ) -> Result<(), BatchError> {
        check_workers(workers)?;
        let n = workers[0].core_ref().model().n_state();
        let len = count_states(n, states)?;
        self.shape(workers[0].core_ref(), len);
        let parts = workers.len();
        let (mut out, s) = self.parts();
        if let [one] = workers {
            // One controller: no scope (even an empty one allocates).
            rows_chunk(one, states, out, s);
            return Ok(());
        }
        let mut states = states;
        thread::scope(|scope| {
            let mut local = None;
            for (i, c) in workers.iter_mut().enumerate() {
                let k = chunk_len(len, parts, i);
                let (mine, rest) = out.split_at(k, s.s);
                out = rest;
                let (xs, more) = states.split_at(k * n);
                states = more;
                if i == 0 {
                    local = Some((c, xs, mine));
                } else if k > 0 {
                    scope.spawn(move || rows_chunk(c, xs, mine, s));
                }
            }
            if let Some((c, xs, mine)) = local {
                rows_chunk(c, xs, mine, s);
            }
        });
        Ok(())
    }

    /// Sizes the buffers for `len` states of `core`'s shape (allocates only to grow).
    fn shape<M: Model>(&mut self, core: &ControlCore<M>, len: usize) {
        let model = core.model();
        (self.n, self.m, self.p, self.len) =
            (model.n_state(), model.n_input(), model.n_param(), len);
        if self.slot.len() != core.methods.len()
            || self.slot.iter().zip(&core.methods).any(|(s, m)| s.0 != *m)
        {
            self.mm_index.clear();
            self.l_index.clear();
            self.slot.clear();
            for (i, &method) in core.methods.iter().enumerate() {
                let index = match method {
                    BarrierMethod::MixedMonotone => &mut self.mm_index,
                    BarrierMethod::Affine => &mut self.l_index,
                };
                self.slot.push((method, index.len()));
                index.push(i);
            }
        }
        let s = self.strides();
        self.g_lo.resize(len * s.g, f64::NAN);
        self.g_hi.resize(len * s.g, f64::NAN);
        self.rhs.resize(len * s.rhs, f64::NAN);
        self.phi.resize(len * s.phi, f64::NAN);
        self.rho.resize(len * s.rho, f64::NAN);
        self.psi.resize(len * s.phi, f64::NAN);
        self.sigma.resize(len * s.sigma, f64::NAN);
        self.tau.resize(len * s.tau, f64::NAN);
        self.status.resize(len, Ok(()));
    }

    fn strides(&self) -> RowStrides {
        let (n_mm, n_l) = (self.mm_index.len(), self.l_index.len());
        RowStrides {
            g: n_mm * self.m,
            rhs: n_mm,
            phi: n_l * self.p,
            rho: n_l * self.p * self.m,
            sigma: n_l,
            tau: n_l * self.m,
        }
    }

    /// The buffers of the current `len` states, with the strides and the row indices.
    fn parts(&mut self) -> (RowsMut<'_>, Strided<'_>) {
        let s = self.strides();
        let len = self.len;
        (
            RowsMut {
                g_lo: &mut self.g_lo[..len * s.g],
                g_hi: &mut self.g_hi[..len * s.g],
                rhs: &mut self.rhs[..len * s.rhs],
                phi: &mut self.phi[..len * s.phi],
                rho: &mut self.rho[..len * s.rho],
                psi: &mut self.psi[..len * s.phi],
                sigma: &mut self.sigma[..len * s.sigma],
                tau: &mut self.tau[..len * s.tau],
                status: &mut self.status[..len],
            },
            Strided {
                s,
                n: self.n,
                m: self.m,
                p: self.p,
                mm_index: &self.mm_index,
                l_index: &self.l_index,
            },
        )
    }

    /// The status of state `k`: its rows, or the error the single call returns there. Panics for `k` out of
    /// range (`k < len()`).
    pub fn status(&self, k: usize) -> Result<(), &FilterError> {
        self.status[..self.len][k].as_ref().map(|_| ())
    }

    /// The statuses of every state, in order.
    pub fn statuses(&self) -> &[Result<(), FilterError>] {
        &self.status[..self.len]
    }

    /// The barrier indices of the MM rows, in the order of their arrays.
    pub fn mm_barriers(&self) -> &[usize] {
        &self.mm_index
    }

    /// The barrier indices of the affine rows, in the order of their arrays.
    pub fn affine_barriers(&self) -> &[usize] {
        &self.l_index
    }

    /// Barrier `i`'s rCBF-MM row at state `k`: `None` for a state that failed, a barrier declared
    /// `method = affine` or an index out of range.
    pub fn mm(&self, k: usize, i: usize) -> Option<MmRowView<'_>> {
        if k >= self.len || self.status[k].is_err() {
            return None;
        }
        let (BarrierMethod::MixedMonotone, r) = *self.slot.get(i)? else {
            return None;
        };
        let (s, m) = (self.strides(), self.m);
        let at = (k * s.rhs + r) * m;
        Some(MmRowView {
            g_lo: &self.g_lo[at..at + m],
            g_hi: &self.g_hi[at..at + m],
            rhs: self.rhs[k * s.rhs + r],
        })
    }

    /// Barrier `i`'s rCBF-L row (the split (7) at the state) at state `k`: `None` for a state that failed, a
    /// barrier not declared `method = affine` or an index out of range.
    pub fn affine(&self, k: usize, i: usize) -> Option<AffineRowView<'_>> {
        if k >= self.len || self.status[k].is_err() {
            return None;
        }
        let (BarrierMethod::Affine, r) = *self.slot.get(i)? else {
            return None;
        };
        let (s, m, p) = (self.strides(), self.m, self.p);
        let row = k * s.sigma + r;
        Some(AffineRowView {
            phi: &self.phi[row * p..(row + 1) * p],
            rho: &self.rho[row * p * m..(row + 1) * p * m],
            psi: &self.psi[row * p..(row + 1) * p],
            sigma: self.sigma[row],
            tau: &self.tau[row * m..(row + 1) * m],
        })
    }

    /// $L_g h$'s lower bounds of every MM row at every state (layout: module documentation; NaN at a state
    /// that failed).
    pub fn g_lo(&self) -> &[f64] {
        &self.g_lo[..self.len * self.strides().g]
    }

    /// $L_g h$'s upper bounds of every MM row at every state.
    pub fn g_hi(&self) -> &[f64] {
        &self.g_hi[..self.len * self.strides().g]
    }

    /// The right-hand side of every MM row at every state.
    pub fn rhs(&self) -> &[f64] {
        &self.rhs[..self.len * self.strides().rhs]
    }

    /// φ of every affine row at every state.
    pub fn phi(&self) -> &[f64] {
        &self.phi[..self.len * self.strides().phi]
    }

    /// ρ of every affine row at every state.
    pub fn rho(&self) -> &[f64] {
        &self.rho[..self.len * self.strides().rho]
    }

    /// ψ of every affine row at every state.
    pub fn psi(&self) -> &[f64] {
        &self.psi[..self.len * self.strides().phi]
    }

    /// σ of every affine row at every state.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma[..self.len * self.strides().sigma]
    }

    /// τ of every affine row at every state.
    pub fn tau(&self) -> &[f64] {
        &self.tau[..self.len * self.strides().tau]
    }
}

/// What a chunk needs to know besides its buffers.
#[derive(Clone, Copy)]
struct Strided<'a> {
    s: RowStrides,
    n: usize,
    m: usize,
    p: usize,
    mm_index: &'a [usize],
    l_index: &'a [usize],
}

/// The rows of `c` at each state of `states` into `out`.
fn rows_chunk<C: BatchController>(c: &mut C, states: &[f64], out: RowsMut<'_>, d: Strided<'_>) {
    let (s, m, p) = (d.s, d.m, d.p);
    for (k, x) in states.chunks_exact(d.n).enumerate() {
        let res = c.assemble_at(x);
        let core = c.core_ref();
        let ok = res.is_ok();
        for (r, &i) in d.mm_index.iter().enumerate() {
            let at = (k * s.rhs + r) * m;
            let (lo, hi) = (&mut out.g_lo[at..at + m], &mut out.g_hi[at..at + m]);
            if ok {
                let row = core.mm_row(i);
                lo.copy_from_slice(&row.g_lo);
                hi.copy_from_slice(&row.g_hi);
                out.rhs[k * s.rhs + r] = row.rhs;
            } else {
                lo.fill(f64::NAN);
                hi.fill(f64::NAN);
                out.rhs[k * s.rhs + r] = f64::NAN;
            }
        }
        for (r, &i) in d.l_index.iter().enumerate() {
            let row = k * s.sigma + r;
            let phi = &mut out.phi[row * p..(row + 1) * p];
            let rho = &mut out.rho[row * p * m..(row + 1) * p * m];
            let psi = &mut out.psi[row * p..(row + 1) * p];
            let tau = &mut out.tau[row * m..(row + 1) * m];
            if ok {
                let a = core.affine_row(i);
                phi.copy_from_slice(&a.phi);
                rho.copy_from_slice(&a.rho);
                psi.copy_from_slice(&a.psi);
                tau.copy_from_slice(&a.tau);
                out.sigma[row] = a.sigma;
            } else {
                for v in [phi, rho, psi, tau] {
                    v.fill(f64::NAN);
                }
                out.sigma[row] = f64::NAN;
            }
        }
        // Assigning over an old error drops it (no allocation); a new error is the single call's.
        out.status[k] = res;
    }
}

/// The controller's answers at $N$ states: $u$ and $\delta$ per state and the [`ControlStatus`] or the error
/// of each, as [`RobustController::control`] (or [`SafetyFilter::filter`]) returns them, each state solved
/// without the warm start of the ones before it (module documentation). Build it once and call
/// [`StepBatch::run`] (or [`StepBatch::run_parallel`]) for each batch: the buffers are reused.
#[derive(Clone, Debug, Default)]
pub struct StepBatch {
    m: usize,
    len: usize,
    u: Vec<f64>,
    delta: Vec<f64>,
    status: Vec<Result<ControlStatus, FilterError>>,
}

/// The part of a [`StepBatch`]'s buffers that one chunk of states writes.
struct StepsMut<'a> {
    u: &'a mut [f64],
    delta: &'a mut [f64],
    status: &'a mut [Result<ControlStatus, FilterError>],
}

impl StepBatch {
    /// An empty batch; the first run sizes it.
    pub fn new() -> StepBatch {
        StepBatch::default()
    }

    /// Number of states of the last run.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the last run had no state.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The answer of `ctrl` at every state of `states` (state after state), on the calling thread.
    /// `references` is the reference (the nominal input, for a filter) of every state, state after state
    /// ($N m$ numbers), or one reference for all ($m$ numbers). Errors: only lengths, and a failure to scale
    /// the default CLF weight at the first state; each state's own error is its [`StepBatch::status`].
    pub fn run<C: BatchController>(
        &mut self,
        ctrl: &mut C,
        states: &[f64],
        references: &[f64],
    ) -> Result<(), BatchError> {
        let (n, len) = self.shape(ctrl.core_ref(), states, references)?;
        if let Some(x0) = states.get(..n).filter(|_| len > 0) {
            ctrl.prepare(x0).map_err(BatchError::Prepare)?;
        }
        let m = self.m;
        let out = self.parts();
        steps_chunk(ctrl, states, references, out, (n, m));
        Ok(())
    }

    /// [`StepBatch::run`] on `workers.len()` threads, one controller each (built alike: module documentation,
    /// "Threads"); the results are those of [`StepBatch::run`] on any one of them, bit for bit.
    pub fn run_parallel<C: BatchController + Send>(
        &mut self,
        workers: &mut [C],
        states: &[f64],
        references: &[f64],
    ) -> Result<(), BatchError> {
        let Some(first) = workers.first() else {
            return Err(BatchError::NoWorkers);
        };
        let (n, len) = self.shape(first.core_ref(), states, references)?;
        if let Some(x0) = states.get(..n).filter(|_| len > 0) {
            for c in workers.iter_mut() {
                c.prepare(x0).map_err(BatchError::Prepare)?;
            }
        }
        check_workers(workers)?;
        let (m, parts) = (self.m, workers.len());
        let shared = references.len() == m;
        let mut out = self.parts();
        if let [one] = workers {
            steps_chunk(one, states, references, out, (n, m));
            return Ok(());
        }
        let (mut states, mut references) = (states, references);
        thread::scope(|scope| {
            let mut local = None;
            for (i, c) in workers.iter_mut().enumerate() {
                let k = chunk_len(len, parts, i);
                let (u, u2) = std::mem::take(&mut out.u).split_at_mut(k * m);
                let (delta, delta2) = std::mem::take(&mut out.delta).split_at_mut(k);
                let (status, status2) = std::mem::take(&mut out.status).split_at_mut(k);
                out = StepsMut {
                    u: u2,
                    delta: delta2,
                    status: status2,
                };
                let mine = StepsMut { u, delta, status };
                let (xs, more) = states.split_at(k * n);
                states = more;
                let rs = if shared {
                    references
                } else {
                    let (rs, more) = references.split_at(k * m);
                    references = more;
                    rs
                };
                if i == 0 {
                    local = Some((c, xs, rs, mine));
                } else if k > 0 {
                    scope.spawn(move || steps_chunk(c, xs, rs, mine, (n, m)));
                }
            }
            if let Some((c, xs, rs, mine)) = local {
                steps_chunk(c, xs, rs, mine, (n, m));
            }
        });
        Ok(())
    }

    /// Checks the lengths and sizes the buffers (allocates only to grow); `(n, len)`.
    fn shape<M: Model>(
        &mut self,
        core: &ControlCore<M>,
        states: &[f64],
        references: &[f64],
    ) -> Result<(usize, usize), BatchError> {
        let (n, m) = (core.model().n_state(), core.model().n_input());
        let len = count_states(n, states)?;
        if references.len() != m && references.len() != len * m {
            return Err(DimensionError {
                what: "references (one of n_input numbers, or n_input per state)",
                expected: len * m,
                found: references.len(),
            }
            .into());
        }
        (self.m, self.len) = (m, len);
        self.u.resize(len * m, f64::NAN);
        self.delta.resize(len, f64::NAN);
        self.status.resize(len, Ok(ControlStatus::Solved));
        Ok((n, len))
    }

    fn parts(&mut self) -> StepsMut<'_> {
        let (len, m) = (self.len, self.m);
        StepsMut {
            u: &mut self.u[..len * m],
            delta: &mut self.delta[..len],
            status: &mut self.status[..len],
        }
    }

    /// The status of state `k`: how its step ended, or the error the single call returns there. Panics for
    /// `k` out of range.
    pub fn status(&self, k: usize) -> Result<ControlStatus, &FilterError> {
        self.status[..self.len][k].as_ref().copied()
    }

    /// The statuses of every state, in order.
    pub fn statuses(&self) -> &[Result<ControlStatus, FilterError>] {
        &self.status[..self.len]
    }

    /// The input at state `k` (length $m$; NaN for a state that failed). Panics for `k` out of range.
    pub fn u(&self, k: usize) -> &[f64] {
        assert!(k < self.len, "state {k} of a batch of {}", self.len);
        &self.u[k * self.m..(k + 1) * self.m]
    }

    /// The inputs of every state, state after state ($N m$ numbers).
    pub fn inputs(&self) -> &[f64] {
        &self.u[..self.len * self.m]
    }

    /// The relaxation $\delta$ of every state (0 without a CLF row or after a fallback; NaN for a state that
    /// failed).
    pub fn deltas(&self) -> &[f64] {
        &self.delta[..self.len]
    }
}

/// The steps of `c` at each state of `states` into `out`; `(n, m)`.
fn steps_chunk<C: BatchController>(
    c: &mut C,
    states: &[f64],
    references: &[f64],
    out: StepsMut<'_>,
    (n, m): (usize, usize),
) {
    let shared = references.len() == m;
    for (k, x) in states.chunks_exact(n).enumerate() {
        let r = if shared {
            references
        } else {
            &references[k * m..(k + 1) * m]
        };
        let u = &mut out.u[k * m..(k + 1) * m];
        c.core_mut().forget_warm_start();
        let res = c.step_at(x, r, u);
        if res.is_ok() {
            out.delta[k] = c.core_ref().delta();
        } else {
            u.fill(f64::NAN);
            out.delta[k] = f64::NAN;
        }
        out.status[k] = res;
    }
}
