//! Robustness sweeps: thousands of perturbed variants of a scenario, run on every core or on
//! a cluster's own engine (Slurm, HyperQueue), which only ever launches `run-one`.
//!
//! - [`spec`]: the sweep file (base scenario, perturbations, count, seed, pass criterion).
//! - [`plan`]: expanding it into variants, each a scenario file of its own, with the
//!   manifest, the Slurm script and the HyperQueue job file.
//! - [`outcome`]: running one variant idempotently into `results/<index>.json`, and where a
//!   sweep stands (done, failed, missing, in array syntax).
//! - [`report`]: pass rate, percentiles, sensitivities, the worst variants, figures.

pub mod outcome;
pub mod plan;
pub mod report;
pub mod spec;

pub use outcome::{OutcomeError, Status, SweepDir, VariantMetrics, VariantResult, array_syntax};
pub use plan::{PlanError, Variant, plan};
pub use report::SweepReport;
pub use spec::{Distribution, PassCriterion, Perturbation, SweepSpec};
