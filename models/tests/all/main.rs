//! The models crate's tests, in one binary (one link instead of four): the baselines against the robust
//! filters (`baselines`), the derivation reports (`derivation`), the declared regions (`region`), the
//! sampled-data campaigns (`sampled`) and the snapshots of the generated code (`snapshots`).

mod baselines;
mod derivation;
mod joint_eval;
mod region;
mod sampled;
mod snapshots;
