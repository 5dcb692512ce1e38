//! The programs of one barrier, of the affine splits, of the Lyapunov function and of the `bound` items, and
//! the generated methods they stand for.
//!
//! Each program is a block of `rcbf_codegen::emit` with the same roots in the same order (the roots of
//! `barrier_point` are those of emit's `barrier_roots`: h, α(h), L_f h, L_f h + α(h), the rate term, q, then
//! L_g h and ∂h/∂θ), so the values, and the way `barrier_enclosure`, `barrier_row` and `barrier_row_box` combine
//! them, are those of the generated methods.

use crate::forms::{Call, FormProg};
use crate::program::{kink_flag, sized, Block, IntervalEnv, KinkTest, PointEnv, StateArg, Values};
use crate::workspace::{self, Workspace};
use rcbf_codegen::analyse::{BarrierPlan, FormSet};
use rcbf_interval::Interval;
use rcbf_runtime::bounds::{self, BoundForm, EnclosureError};
use rcbf_runtime::{BarrierEnclosure, BarrierMethod, BarrierPoint, Bounding, ParamBoxes};
use rcbf_symbolic::{AffineSplit, DerivedBarrier, DerivedLyapunov, Graph, Id};

/// The enclosure of q when the rate term is bounded separately: the two tightened parts summed, rounded
/// outward, as generated.
fn separate_sum(a: Interval, b: Interval) -> Interval {
    Interval::new((a.lo + b.lo).next_down(), (a.hi + b.hi).next_up())
}

/// q from the tightened quantities (q, L_f h + α(h), the rate term, L_g h...) by the rate bounding.
fn q_of(tight: &[Interval], joint: bool) -> Interval {
    if joint {
        tight[0]
    } else {
        separate_sum(tight[1], tight[2])
    }
}

/// A barrier's natural-only flags, as generated: the kink flag of each quantity, and q (joint) or its two parts
/// (separate) when the rate bounding does not need them.
fn barrier_only(tests: &[Vec<KinkTest>], v: &Values<'_, Interval>, joint: bool, only: &mut [bool]) {
    for (k, (o, t)) in only.iter_mut().zip(tests).enumerate() {
        let flag = kink_flag(t, v);
        *o = match k {
            0 => !joint || flag,
            1 | 2 => joint || flag,
            _ => flag,
        };
    }
}

/// The programs of one barrier.
#[derive(Clone, Debug)]
pub(crate) struct BarrierProg {
    m: usize,
    p: usize,
    /// h (`barrier`, `barrier_box`).
    h: Block,
    /// The roots of `barrier_point`.
    point: Block,
    /// The roots of `barrier_point` and the quantities of the form set (`barrier_enclosure`'s natural pass).
    enclosure: Block,
    enclosure_kinks: Vec<Vec<KinkTest>>,
    /// The form set over z = (θ, θ̇); its quantities' block is also `barrier_row`'s natural pass.
    forms: FormProg,
    row_kinks: Vec<Vec<KinkTest>>,
    /// `barrier_row` where every quantity is exact: q and L_g h (joint), or q's two parts and L_g h.
    row_joint: Block,
    row_separate: Block,
    /// The split (7), for `method = affine`.
    pub(crate) affine: Option<SplitProg>,
    pub(crate) method: BarrierMethod,
    pub(crate) bounding: Bounding,
}

/// The form named in a declaration (`bound = ...`); the declaration's own default is `default`.
pub(crate) fn form_named(name: &str) -> BoundForm {
    BoundForm::ALL
        .into_iter()
        .find(|f| f.name() == name)
        .unwrap_or(BoundForm::Default)
}

impl BarrierProg {
    pub(crate) fn compile(
        g: &Graph,
        bd: &DerivedBarrier,
        bp: &BarrierPlan,
        dims: (usize, usize),
        bounding: Bounding,
    ) -> BarrierProg {
        let (m, p) = dims;
        let fs: &FormSet = &bp.forms;
        let mut roots: Vec<Id> = vec![
            bd.h,
            bd.alpha_h,
            bd.lf_h,
            bd.lf_h_alpha,
            bd.rate_term,
            bp.q(),
        ];
        roots.extend(&bd.lg_h);
        roots.extend(&bd.dh_dtheta);
        let point = Block::compile(g, &roots);
        roots.extend(&fs.qs);
        let enclosure = Block::compile(g, &roots);
        let enclosure_kinks = enclosure.kink_tests(&fs.kinks);
        let forms = FormProg::compile(g, fs, p);
        let row_kinks = forms.q.kink_tests(&fs.kinks);
        let lg = &fs.qs[3..];
        let joint: Vec<Id> = std::iter::once(fs.qs[0])
            .chain(lg.iter().copied())
            .collect();
        let separate: Vec<Id> = [fs.qs[1], fs.qs[2]]
            .into_iter()
            .chain(lg.iter().copied())
            .collect();
        BarrierProg {
            m,
            p,
            h: Block::compile(g, &[bd.h]),
            point,
            enclosure,
            enclosure_kinks,
            forms,
            row_kinks,
            row_joint: Block::compile(g, &joint),
            row_separate: Block::compile(g, &separate),
            affine: bp.affine.as_ref().map(|sp| SplitProg::compile(g, sp, true)),
            method: if bp.affine.is_some() {
                BarrierMethod::Affine
            } else {
                BarrierMethod::MixedMonotone
            },
            bounding,
        }
    }

    /// h at (x, θ).
    pub(crate) fn value(&self, env: &PointEnv<'_>) -> f64 {
        workspace::with(|w| self.h.run_point(env, &mut w.point).out(0))
    }

    /// The natural enclosure of h (x a point or a box).
    pub(crate) fn value_box(&self, env: &IntervalEnv<'_>) -> Interval {
        workspace::with(|w| self.h.run_interval(env, &mut w.natural).out(0))
    }

    /// `barrier_point`.
    pub(crate) fn point(
        &self,
        env: &PointEnv<'_>,
        lg_h: &mut [f64],
        dh_dtheta: &mut [f64],
    ) -> BarrierPoint {
        let (m, p) = (self.m, self.p);
        workspace::with(|w| {
            let v = self.point.run_point(env, &mut w.point);
            v.write(6, m, lg_h);
            v.write(6 + m, p, dh_dtheta);
            BarrierPoint {
                h: v.out(0),
                alpha_h: v.out(1),
                lf_h: v.out(2),
                lf_h_alpha: v.out(3),
                rate_term: v.out(4),
                q: v.out(5),
            }
        })
    }

    /// `barrier_enclosure` at the measured state `x`.
    pub(crate) fn enclosure(
        &self,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        consts: &[f64],
        out: (&mut [Interval], &mut [Interval]),
    ) -> BarrierEnclosure {
        let (lg_h, dh_dtheta) = out;
        let (m, p, k) = (self.m, self.p, self.forms.k);
        let env = IntervalEnv {
            x: StateArg::Point(x),
            theta: boxes.theta,
            theta_dot: boxes.theta_dot,
            consts,
        };
        workspace::with(|w| {
            let Workspace {
                natural,
                nat,
                tight,
                only,
                forms,
                ..
            } = w;
            let v = self.enclosure.run_interval(&env, natural);
            v.write(6 + m, p, dh_dtheta);
            let (nat, only) = (
                &mut sized(nat, k, Interval::ZERO)[..k],
                &mut sized(only, k, false)[..k],
            );
            v.write(6 + m + p, k, nat);
            barrier_only(&self.enclosure_kinks, &v, bounding.joint, only);
            let fields = [v.out(0), v.out(1), v.out(2), v.out(3), v.out(4)];
            let tight = &mut sized(tight, k, Interval::ZERO)[..k];
            let call = Call {
                form: bounding.form,
                x: env.x,
                theta: env.theta,
                theta_dot: env.theta_dot,
                consts,
                nat,
                only,
            };
            self.forms.tighten(call, forms, tight);
            for (o, t) in lg_h.iter_mut().zip(&tight[3..]).take(m) {
                *o = *t;
            }
            let [h, alpha_h, lf_h, lf_h_alpha, rate_term] = fields;
            BarrierEnclosure {
                h,
                alpha_h,
                lf_h,
                lf_h_alpha,
                rate_term,
                q: q_of(tight, bounding.joint),
            }
        })
    }

    /// `barrier_row` (x the measured state) and `barrier_row_box` (x a state box): the same natural pass, kink
    /// tests and enclosure call.
    pub(crate) fn row(
        &self,
        x: StateArg<'_>,
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        consts: &[f64],
        lg_h: &mut [Interval],
    ) -> Interval {
        let (m, k) = (self.m, self.forms.k);
        let env = IntervalEnv {
            x,
            theta: boxes.theta,
            theta_dot: boxes.theta_dot,
            consts,
        };
        workspace::with(|w| {
            if self.forms.all_exact() {
                // Only the joint or only the separate quantities, as generated.
                return if bounding.joint {
                    let v = self.row_joint.run_interval(&env, &mut w.natural);
                    v.write(1, m, lg_h);
                    v.out(0)
                } else {
                    let v = self.row_separate.run_interval(&env, &mut w.natural);
                    v.write(2, m, lg_h);
                    separate_sum(v.out(0), v.out(1))
                };
            }
            let Workspace {
                natural,
                nat,
                tight,
                only,
                forms,
                ..
            } = w;
            let v = self.forms.q.run_interval(&env, natural);
            let (nat, only) = (
                &mut sized(nat, k, Interval::ZERO)[..k],
                &mut sized(only, k, false)[..k],
            );
            v.write(0, k, nat);
            barrier_only(&self.row_kinks, &v, bounding.joint, only);
            let tight = &mut sized(tight, k, Interval::ZERO)[..k];
            let call = Call {
                form: bounding.form,
                x,
                theta: env.theta,
                theta_dot: env.theta_dot,
                consts,
                nat,
                only,
            };
            self.forms.tighten(call, forms, tight);
            for (o, t) in lg_h.iter_mut().zip(&tight[3..]).take(m) {
                *o = *t;
            }
            q_of(tight, bounding.joint)
        })
    }
}

/// The program of an affine split (7) or (15): σ, φ (p), ρ (p·m), τ (m), and ψ (p) for a barrier.
#[derive(Clone, Debug)]
pub(crate) struct SplitProg {
    block: Block,
    p: usize,
    m: usize,
}

/// The slices an affine split is written to: φ, ρ, ψ (a barrier's only), τ.
pub(crate) struct SplitOut<'a, T> {
    pub(crate) phi: &'a mut [T],
    pub(crate) rho: &'a mut [T],
    pub(crate) psi: Option<&'a mut [T]>,
    pub(crate) tau: &'a mut [T],
}

impl SplitProg {
    pub(crate) fn compile(g: &Graph, sp: &AffineSplit, with_psi: bool) -> SplitProg {
        let mut roots = vec![sp.sigma];
        roots.extend(&sp.phi);
        roots.extend(&sp.rho);
        roots.extend(&sp.tau);
        if with_psi {
            roots.extend(&sp.psi);
        }
        SplitProg {
            block: Block::compile(g, &roots),
            p: sp.phi.len(),
            m: sp.tau.len(),
        }
    }

    fn write<T: Copy>(&self, v: &Values<'_, T>, out: SplitOut<'_, T>) -> T {
        let (p, m) = (self.p, self.m);
        v.write(1, p, out.phi);
        v.write(1 + p, p * m, out.rho);
        v.write(1 + p + p * m, m, out.tau);
        if let Some(psi) = out.psi {
            v.write(1 + p + p * m + m, p, psi);
        }
        v.out(0)
    }

    /// The split at a point x: writes φ, ρ, ψ, τ and returns σ.
    pub(crate) fn point(&self, x: &[f64], consts: &[f64], out: SplitOut<'_, f64>) -> f64 {
        let env = PointEnv {
            x,
            theta: &[],
            theta_dot: &[],
            consts,
        };
        workspace::with(|w| self.write(&self.block.run_point(&env, &mut w.point), out))
    }

    /// The split's natural enclosures over a state box.
    pub(crate) fn over_box(
        &self,
        x: &[Interval],
        consts: &[f64],
        out: SplitOut<'_, Interval>,
    ) -> Interval {
        let env = IntervalEnv {
            x: StateArg::Box(x),
            theta: &[],
            theta_dot: &[],
            consts,
        };
        workspace::with(|w| self.write(&self.block.run_interval(&env, &mut w.natural), out))
    }
}

/// The programs of the Lyapunov function: V alone, and V, α_V(V), L_f V, L_f V + α_V(V), L_g V.
#[derive(Clone, Debug)]
pub(crate) struct LyapunovProg {
    pub(crate) v: Block,
    pub(crate) all: Block,
    pub(crate) m: usize,
}

impl LyapunovProg {
    pub(crate) fn compile(g: &Graph, ld: &DerivedLyapunov) -> LyapunovProg {
        let mut roots = vec![ld.v, ld.alpha_v, ld.lf_v, ld.lf_v_alpha];
        roots.extend(&ld.lg_v);
        LyapunovProg {
            v: Block::compile(g, &[ld.v]),
            all: Block::compile(g, &roots),
            m: ld.lg_v.len(),
        }
    }
}

/// The programs of one `bound` item: its quantity over z = θ.
#[derive(Clone, Debug)]
pub(crate) struct BoundProg {
    pub(crate) name: &'static str,
    pub(crate) form: BoundForm,
    forms: FormProg,
    kinks: Vec<Vec<KinkTest>>,
}

impl BoundProg {
    pub(crate) fn compile(
        g: &Graph,
        name: &'static str,
        form: BoundForm,
        fs: &FormSet,
        p: usize,
    ) -> BoundProg {
        let forms = FormProg::compile(g, fs, p);
        let kinks = forms.q.kink_tests(&fs.kinks);
        BoundProg {
            name,
            form,
            forms,
            kinks,
        }
    }

    /// The generated `NAME(x, θ)`.
    pub(crate) fn value(&self, x: &[f64], theta: &[f64], consts: &[f64]) -> f64 {
        let env = PointEnv {
            x,
            theta,
            theta_dot: &[],
            consts,
        };
        workspace::with(|w| self.forms.q.run_point(&env, &mut w.point).out(0))
    }

    /// The generated `NAME_enclosure(x, Θ, form)`.
    pub(crate) fn enclosure(
        &self,
        x: &[f64],
        theta: &[Interval],
        form: BoundForm,
        consts: &[f64],
    ) -> Result<Interval, EnclosureError> {
        let env = IntervalEnv {
            x: StateArg::Point(x),
            theta,
            theta_dot: &[],
            consts,
        };
        workspace::with(|w| {
            let Workspace {
                natural,
                nat,
                tight,
                only,
                forms,
                ..
            } = w;
            let v = self.forms.q.run_interval(&env, natural);
            let (nat, only) = (
                &mut sized(nat, 1, Interval::ZERO)[..1],
                &mut sized(only, 1, false)[..1],
            );
            v.write(0, 1, nat);
            only[0] = kink_flag(&self.kinks[0], &v);
            let nat0 = nat[0];
            let tight = &mut sized(tight, 1, Interval::ZERO)[..1];
            let call = Call {
                form,
                x: env.x,
                theta,
                theta_dot: &[],
                consts,
                nat,
                only,
            };
            self.forms.tighten(call, forms, tight);
            bounds::checked(self.name, nat0, tight[0])
        })
    }
}
