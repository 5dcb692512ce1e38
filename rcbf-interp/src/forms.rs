//! The enclosure forms of a `FormSet`, interpreted: the counterpart of the helper methods
//! `__rcbf_{b,q}{i}_{q,jac,jcol}` and of the `bounds::enclose` call that `rcbf_codegen::emit` writes.
//!
//! For K quantities over the box z (d coordinates: (θ, θ̇) for a barrier, θ for a `bound` item) a [`FormProg`]
//! holds three programs: the quantities, their Jacobian and each of its columns, all with z read from the box
//! that `bounds::enclose` passes. [`FormProg::tighten`] is the generated call: the natural values and the
//! natural-only flags come from the caller's natural pass, then, unless the form is natural (or nothing can be
//! tightened), the Jacobian over z and `bounds::enclose` with evaluators that run the programs. The state is
//! the measured point or a state box, as for the natural pass ([`StateArg`]).

use crate::program::{sized, Block, IntervalEnv, StateArg};
use crate::workspace::FormBuffers;
use rcbf_codegen::analyse::FormSet;
use rcbf_interval::Interval;
use rcbf_runtime::bounds::{self, BoundForm, Evaluators, NaturalPass, Scratch};
use rcbf_symbolic::{Graph, VarKind};

/// The programs of one form set.
#[derive(Clone, Debug)]
pub(crate) struct FormProg {
    /// Number of quantities K.
    pub(crate) k: usize,
    /// Number of coordinates d of z.
    d: usize,
    /// Number of parameters p.
    p: usize,
    /// z = (θ, θ̇) (a barrier's) rather than z = θ (a `bound` item's).
    with_rates: bool,
    /// Per quantity: its natural extension is exact (single-use form), so it keeps it.
    exact: Vec<bool>,
    /// The quantities (the generated `_q` helper; also the natural pass of `barrier_row`).
    pub(crate) q: Block,
    /// The Jacobian ∂q_k/∂z_j, row-major by quantity (`_jac`; empty when every quantity is exact).
    jac: Block,
    /// Column j of the Jacobian (`_jcol`).
    jcols: Vec<Block>,
}

impl FormProg {
    pub(crate) fn compile(g: &Graph, fs: &FormSet, p: usize) -> FormProg {
        let (k, d) = (fs.qs.len(), fs.zvars.len());
        let jcols = if fs.jac.is_empty() {
            Vec::new()
        } else {
            (0..d)
                .map(|j| {
                    let col: Vec<_> = (0..k).map(|q| fs.jac[q * d + j]).collect();
                    Block::compile(g, &col)
                })
                .collect()
        };
        FormProg {
            k,
            d,
            p,
            with_rates: fs.zvars.iter().any(|v| v.kind == VarKind::Rate),
            exact: fs.exact.clone(),
            q: Block::compile(g, &fs.qs),
            jac: Block::compile(g, &fs.jac),
            jcols,
        }
    }

    /// No quantity can be tightened.
    pub(crate) fn all_exact(&self) -> bool {
        self.exact.iter().all(|&e| e)
    }

    /// Whether the generated code calls `bounds::enclose` at all: some quantity can be tightened and z has a
    /// coordinate.
    pub(crate) fn tightens(&self) -> bool {
        self.d > 0 && !self.all_exact()
    }

    /// The generated enclosure call. `nat` holds the natural enclosures of the K quantities and `only` their
    /// natural-only flags (the kink flags, and for a barrier the quantities that its rate bounding does not
    /// need); `theta`, `theta_dot` are the boxes z is built from. Leaves the result in `tight` (K).
    ///
    /// As generated: exact quantities are natural-only; with no quantity to tighten, or the natural form, the
    /// result is the natural pass; and an empty intersection (a bug, which `bounds::enclose` reports by
    /// returning `false`) leaves the quantities concerned undefined, which every caller reports.
    pub(crate) fn tighten(&self, call: Call<'_>, buf: &mut FormBuffers, tight: &mut [Interval]) {
        let Call {
            form,
            x,
            theta,
            theta_dot,
            consts,
            nat,
            only,
        } = call;
        let (k, d, p) = (self.k, self.d, self.p);
        tight[..k].copy_from_slice(&nat[..k]);
        if !self.tightens() || form == BoundForm::Natural {
            return;
        }
        for (o, &e) in only.iter_mut().zip(&self.exact) {
            *o |= e;
        }
        let FormBuffers {
            z,
            jac,
            corner,
            center,
            vals,
            vals_lo,
            col,
            acc,
            at_center,
            eval_vals,
            jcol_vals,
        } = buf;
        // z = (θ, θ̇) as the generated `[θ_0, ..., θ_{p-1}, θ̇_0, ...]`, or θ.
        let zb = sized(z, d, Interval::ZERO);
        for (j, zj) in zb[..d].iter_mut().enumerate() {
            *zj = if j < p {
                crate::program::at(theta, j, Interval::NAN)
            } else {
                crate::program::at(theta_dot, j - p, Interval::NAN)
            };
        }
        let zb = &zb[..d];
        let with_rates = self.with_rates;
        {
            let (th, thd) = split_z(zb, p, with_rates);
            let e = IntervalEnv {
                x,
                theta: th,
                theta_dot: thd,
                consts,
            };
            let v = self.jac.run_interval(&e, eval_vals);
            v.write(0, k * d, sized(jac, k * d, Interval::ZERO));
        }
        let jacv = &jac[..k * d];
        let q = &self.q;
        let jcols = &self.jcols;
        let eval = |b: &[Interval], o: &mut [Interval]| {
            let (th, thd) = split_z(b, p, with_rates);
            let e = IntervalEnv {
                x,
                theta: th,
                theta_dot: thd,
                consts,
            };
            q.run_interval(&e, eval_vals).write(0, k, o);
        };
        let jcol = |b: &[Interval], j: usize, o: &mut [Interval]| {
            if let Some(c) = jcols.get(j) {
                let (th, thd) = split_z(b, p, with_rates);
                let e = IntervalEnv {
                    x,
                    theta: th,
                    theta_dot: thd,
                    consts,
                };
                c.run_interval(&e, jcol_vals).write(0, k, o);
            }
        };
        let scratch = Scratch {
            corner: &mut sized(corner, d, Interval::ZERO)[..d],
            center: &mut sized(center, d, Interval::ZERO)[..d],
            vals: &mut sized(vals, k, Interval::ZERO)[..k],
            vals_lo: &mut sized(vals_lo, k, Interval::ZERO)[..k],
            col: &mut sized(col, k, Interval::ZERO)[..k],
            acc: &mut sized(acc, k, Interval::ZERO)[..k],
            at_center: &mut sized(at_center, k, Interval::ZERO)[..k],
        };
        let pass = NaturalPass {
            natural: &nat[..k],
            natural_only: &only[..k],
            jac: jacv,
        };
        // `false` (forms that disagree, a bug) leaves the quantities concerned undefined (NaN), which every
        // caller reports as an error; nothing else to do here.
        let _ = bounds::enclose(
            form,
            zb,
            pass,
            Evaluators { eval, jcol },
            scratch,
            &mut tight[..k],
        );
    }
}

/// The helpers' prelude: θ = z[..p], θ̇ = z[p..] for a barrier's z, θ = z and no θ̇ for a `bound` item's.
fn split_z(z: &[Interval], p: usize, with_rates: bool) -> (&[Interval], &[Interval]) {
    if with_rates {
        z.split_at(p.min(z.len()))
    } else {
        (z, &[])
    }
}

/// What one enclosure call reads.
pub(crate) struct Call<'a> {
    pub(crate) form: BoundForm,
    pub(crate) x: StateArg<'a>,
    pub(crate) theta: &'a [Interval],
    pub(crate) theta_dot: &'a [Interval],
    pub(crate) consts: &'a [f64],
    /// The natural enclosures of the quantities (K).
    pub(crate) nat: &'a [Interval],
    /// The natural-only flags (K); exact quantities are added here.
    pub(crate) only: &'a mut [bool],
}
