//! The one error type of the core. Every variant names the offending field.

use core::fmt;

/// A configuration the core refuses to build, with the field that caused it.
///
/// Field names are the scenario-file names (`plant.m`, `controller.k1`, …) so
/// that a front end can point at the line the user has to change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Error {
    /// A number outside its allowed range (or not finite).
    OutOfRange {
        /// Scenario field, e.g. `"plant.m"`.
        field: &'static str,
        /// Component of a vector field (0-based), if the field is a vector.
        index: Option<usize>,
        /// The value given.
        value: f64,
        /// The allowed range, in words, e.g. `"> 0 and finite"`.
        allowed: &'static str,
    },
    /// A list with another number of entries than a count asks for.
    WrongCount {
        /// Scenario field of the list, e.g. `"controller.rbf_centres"`.
        field: &'static str,
        /// Entries given.
        given: usize,
        /// What the entries are, e.g. `"centres"`.
        items: &'static str,
        /// The key of the count, e.g. `"rbf_nodes"`.
        per: &'static str,
        /// Its value.
        expected: usize,
    },
    /// The input matrix B built from the parameters is (numerically) singular.
    SingularInputMatrix {
        /// The parameter group B was built from (`"plant"` or `"model"`).
        field: &'static str,
        /// Its determinant.
        det: f64,
    },
    /// The initial state lies outside the barrier's constraint set
    /// `|e| < b`, where the barrier Lyapunov function is undefined.
    InitialOutsideConstraint {
        /// `"initial.q"` for e1, `"initial.V"` for e2.
        field: &'static str,
        /// Axis (0 = x, 1 = y, 2 = theta).
        axis: usize,
        /// The initial error component.
        error: f64,
        /// Its bound.
        bound: f64,
    },
    /// A batch of closed loops whose runs differ in an option the lanes
    /// must share (a law's variant, the network's layout, the timing).
    MixedBatch {
        /// The option, e.g. `"controller.surface"`.
        field: &'static str,
        /// The first run that differs from run 0.
        run: usize,
    },
    /// An option the batch simulator's lanes do not run (the measurement
    /// front end): such a run goes alone, through [`crate::sim`].
    NotOnLanes {
        /// The option, e.g. `"controller.frontend_gate"`.
        field: &'static str,
        /// The first run that has it.
        run: usize,
    },
    /// A choice this build or this CPU cannot run.
    Unavailable {
        /// The option, e.g. `"isa"`.
        field: &'static str,
        /// The choice made, e.g. `"avx512"`.
        choice: &'static str,
    },
}

impl Error {
    /// The scenario field the error is about.
    pub fn field(&self) -> &'static str {
        match self {
            Error::OutOfRange { field, .. }
            | Error::WrongCount { field, .. }
            | Error::SingularInputMatrix { field, .. }
            | Error::InitialOutsideConstraint { field, .. }
            | Error::MixedBatch { field, .. }
            | Error::NotOnLanes { field, .. }
            | Error::Unavailable { field, .. } => field,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::OutOfRange { field, index: Some(i), value, allowed } => {
                write!(f, "{field}[{i}] = {value}: allowed range: {allowed}")
            }
            Error::OutOfRange { field, index: None, value, allowed } => {
                write!(f, "{field} = {value}: allowed range: {allowed}")
            }
            Error::WrongCount { field, given, items, per, expected } => {
                write!(f, "{field}: {given} {items} given for {per} = {expected}")
            }
            Error::SingularInputMatrix { field, det } => write!(
                f,
                "{field}: the input matrix B is singular (det = {det:e}); \
                 m, Iv, Iw, r, L and n must give an invertible B"
            ),
            Error::InitialOutsideConstraint { field, axis, error, bound } => {
                let which = if field == "initial.q" { "e1" } else { "e2" };
                write!(
                    f,
                    "{field}[{axis}]: initial {which}[{axis}] = {error} lies outside the barrier bound \
                     (allowed range: |{which}| < {bound}); the barrier function is undefined there"
                )
            }
            Error::Unavailable { field, choice } => {
                write!(f, "{field} = \"{choice}\": this build or this CPU does not have it")
            }
            Error::NotOnLanes { field, run } => {
                write!(f, "{field}: run {run} of the batch has it on; the batch's lanes do not run it, run it alone")
            }
            Error::MixedBatch { field, run } => {
                write!(f, "{field}: run {run} of the batch differs from run 0; the runs of one batch share it")
            }
        }
    }
}

/// Checks `x > 0` and finite.
pub(crate) fn positive(field: &'static str, index: Option<usize>, x: f64) -> Result<(), Error> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(Error::OutOfRange { field, index, value: x, allowed: "> 0 and finite" })
    }
}

/// Checks `x >= 0` and finite.
pub(crate) fn non_negative(field: &'static str, index: Option<usize>, x: f64) -> Result<(), Error> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(Error::OutOfRange { field, index, value: x, allowed: ">= 0 and finite" })
    }
}

/// Checks that `x` is finite.
pub(crate) fn finite(field: &'static str, index: Option<usize>, x: f64) -> Result<(), Error> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(Error::OutOfRange { field, index, value: x, allowed: "finite" })
    }
}

/// Checks every component of a 3-vector with `check`.
pub(crate) fn each3<T: crate::real::Real>(
    field: &'static str,
    v: &[T; 3],
    check: fn(&'static str, Option<usize>, f64) -> Result<(), Error>,
) -> Result<(), Error> {
    for (i, &x) in v.iter().enumerate() {
        check(field, Some(i), x.to_f64_lossless())?;
    }
    Ok(())
}
