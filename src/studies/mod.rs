//! The studies: one folder per study (sweeps of scenes with errors against
//! exact references, reports and gates), each built on [`crate::harness`] only
//! and naming no other study. In each, `mod.rs` plans the cases and computes
//! the numbers and the gates; `report.rs` writes them (markdown, CSV/JSON,
//! figures; the blast study's figures in `figures.rs`) and is presentation,
//! left out of the code fingerprint (`build_support/source_hash.rs`).

pub mod bench;
pub mod blast;
pub mod extremes;
pub mod ringleb;
pub mod ringleb_disorder;
pub mod sod;
pub mod vortex;
pub mod work_precision;
