//! Exact and converged reference solutions for the SPH-MOOD-MLS verification
//! harness (SCHEME.md §5, §6).
//!
//! This crate is the independent check: it shares no code with the `sphmood`
//! solver it is used to verify.
//!
//! - [`riemann`]: exact ideal-gas Riemann solver (Toro, *Riemann Solvers and
//!   Numerical Methods for Fluid Dynamics*, 3rd ed., ch. 4), including vacuum.
//! - [`ringleb`]: Ringleb's hodograph solution of steady subsonic/transonic flow
//!   (γ = 1.4), used for the paper's Table 1.
//! - [`vortex`]: Shu's isentropic vortex, an exact unsteady solution (advected
//!   by a uniform background flow).
//! - [`radial`]: a second-order finite-volume solver of the radially symmetric
//!   Euler equations (planar, cylindrical, spherical), the converged reference
//!   for the blast waves BWP1 and BWP2.
//! - [`published`]: numbers printed in the paper and in Toro's book, parsed from
//!   the CSV files under `reference/data/`.

pub mod published;
pub mod radial;
pub mod riemann;
pub mod ringleb;
pub mod vortex;

use std::fmt;

/// Error returned by every fallible function of this crate.
///
/// Inputs are checked at the door: nothing here panics on bad data.
#[derive(Debug, Clone, PartialEq)]
pub enum ReferenceError {
    /// An input lies outside its allowed range. `argument` names the argument
    /// (or `argument.field`); `message` states what is allowed and what was given.
    InvalidInput {
        /// Name of the offending argument, e.g. `"left"` or `"cells"`.
        argument: String,
        /// What is allowed, and the value received.
        message: String,
    },
    /// An iteration did not reach its tolerance within its iteration budget.
    NotConverged {
        /// Which iteration failed.
        what: String,
        /// How many iterations were spent.
        iterations: usize,
    },
    /// The requested point lies outside the region where the solution exists.
    OutsideDomain {
        /// Why the point is outside.
        message: String,
    },
    /// A time-dependent computation lost admissibility (negative density or
    /// pressure, non-finite value).
    Breakdown {
        /// What failed, where and when.
        message: String,
    },
}

impl ReferenceError {
    /// Shorthand for [`ReferenceError::InvalidInput`].
    pub fn invalid(argument: impl Into<String>, message: impl Into<String>) -> Self {
        Self::InvalidInput {
            argument: argument.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidInput { argument, message } => write!(f, "{argument}: {message}"),
            Self::NotConverged { what, iterations } => {
                write!(f, "{what} did not converge in {iterations} iterations")
            }
            Self::OutsideDomain { message } => write!(f, "{message}"),
            Self::Breakdown { message } => write!(f, "{message}"),
        }
    }
}

impl std::error::Error for ReferenceError {}

/// Result type of this crate.
pub type Result<T> = std::result::Result<T, ReferenceError>;
