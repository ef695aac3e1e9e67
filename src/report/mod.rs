//! Reports of a run: metrics against the exact geometry of the part.

mod metrics;

pub use metrics::{
    ContactLoss, FeatureStats, FirstContact, ForceStats, Metrics, PathStats, compute,
};
