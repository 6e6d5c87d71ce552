//! The studies: one module per study (sweeps of scenes with errors against
//! exact references, reports and gates), each built on [`crate::harness`] only.

pub mod bench;
pub mod blast;
pub mod extremes;
pub mod ringleb;
pub mod ringleb_disorder;
pub mod sod;
pub mod vortex;
pub mod work_precision;
