//! Error types of the core. Each names the file, field and value it is about, so that a user
//! can fix the input without reading code; the Python bindings map each enum to its own
//! exception class.

use thiserror::Error;

use crate::document::Fault;

/// Every kind of validated document (gripper, cell, object profile) is refused for the same
/// faults ([`Fault`]); each has its own error type, so that the message and the Python exception
/// say which kind of file it was.
macro_rules! document_error {
    ($error:ident, $kind:literal) => {
        #[doc = concat!("Why a ", $kind, " was refused. A refused one is never partly applied.")]
        #[derive(Debug, Clone, PartialEq, Error)]
        pub enum $error {
            /// The file could not be read.
            #[error("{file}: cannot read {}: {reason}", $kind)]
            Io {
                /// Path of the file.
                file: String,
                /// The operating system's reason.
                reason: String,
            },
            /// The YAML did not match the format (unknown, missing or mistyped field).
            #[error("{file}: field `{field}`: {reason}")]
            Format {
                /// Path of the file (or `<string>` for in-memory YAML).
                file: String,
                /// Dotted path of the offending field (`.` for the document itself).
                field: String,
                /// What the parser reported.
                reason: String,
            },
            /// A field parsed but its value breaks a rule.
            #[error("{file}: field `{field}` = {value}: {reason}")]
            Invalid {
                /// Path of the file (or `<string>` for in-memory YAML).
                file: String,
                /// Dotted path of the offending field.
                field: String,
                /// The refused value, as written.
                value: String,
                /// The rule it breaks.
                reason: String,
            },
        }

        impl $error {
            /// The refused file, and the dotted field and value where the error is about one.
            pub fn location(&self) -> (&str, Option<&str>, Option<&str>) {
                match self {
                    $error::Io { file, .. } => (file, None, None),
                    $error::Format { file, field, .. } => (file, Some(field), None),
                    $error::Invalid {
                        file, field, value, ..
                    } => (file, Some(field), Some(value)),
                }
            }

            /// Dotted path of the field the error is about, if it is about one.
            pub fn field(&self) -> Option<&str> {
                self.location().1
            }
        }

        impl From<Fault> for $error {
            fn from(fault: Fault) -> Self {
                match fault {
                    Fault::Io { file, reason } => $error::Io { file, reason },
                    Fault::Format {
                        file,
                        field,
                        reason,
                    } => $error::Format {
                        file,
                        field,
                        reason,
                    },
                    Fault::Invalid {
                        file,
                        field,
                        value,
                        reason,
                    } => $error::Invalid {
                        file,
                        field,
                        value,
                        reason,
                    },
                }
            }
        }
    };
}
document_error!(ProfileError, "gripper profile");
document_error!(CellError, "cell profile");
document_error!(ObjectError, "object profile");

/// Why a projection request was refused (as opposed to solved or found infeasible, which are
/// statuses of a [`crate::projection::ProjectionOutcome`]).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProjectionError {
    /// An input array is malformed: NaN/Inf, wrong shape, or too long.
    #[error("invalid projection input `{what}`: {reason}")]
    InvalidInput {
        /// Which input (`start_tcp`, `deltas[3][2]`, ...).
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A constraint set field breaks a rule.
    #[error("invalid safety constraint `{field}` = {value}: {reason}")]
    InvalidConstraints {
        /// Dotted path of the offending field.
        field: String,
        /// The refused value.
        value: String,
        /// The rule it breaks.
        reason: String,
    },
    /// The requested mode or solver name is unknown.
    #[error("unknown {kind} `{name}`; expected one of: {expected}")]
    UnknownName {
        /// `mode` or `solver`.
        kind: String,
        /// The name given.
        name: String,
        /// The accepted names.
        expected: String,
    },
    /// The mode cannot handle one of the constraint families in the set.
    #[error("mode `{mode}` does not support {reason}")]
    Unsupported {
        /// The mode or solver name.
        mode: String,
        /// What it cannot handle.
        reason: String,
    },
    /// Clarabel refused to set up the problem (a bug in the problem builder if it happens).
    #[error("clarabel setup failed: {0}")]
    Solver(String),
}

/// Why the action-chunk scheduler refused a configuration or a chunk.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SchedulerError {
    /// A configuration field breaks a rule.
    #[error("invalid scheduler config `{field}` = {value}: {reason}")]
    InvalidConfig {
        /// Name of the offending field.
        field: String,
        /// The refused value.
        value: String,
        /// The rule it breaks.
        reason: String,
    },
    /// The aggregation policy name is not in the registry.
    #[error("unknown chunk aggregation `{name}`; registered: {registered}")]
    UnknownAggregation {
        /// The name given.
        name: String,
        /// The registered names.
        registered: String,
    },
    /// The chunk was computed for another gripper profile than the mounted one.
    #[error(
        "chunk {seq} was computed for gripper profile `{chunk_profile}` but `{mounted}` is mounted"
    )]
    ForeignProfile {
        /// Sequence id of the refused chunk.
        seq: u64,
        /// Profile id the chunk carries.
        chunk_profile: String,
        /// Profile id currently mounted.
        mounted: String,
    },
    /// The chunk is malformed (NaN/Inf, wrong width, bad period, out of order, too long).
    #[error("chunk {seq} refused: {reason}")]
    InvalidChunk {
        /// Sequence id of the refused chunk.
        seq: u64,
        /// What is wrong with it.
        reason: String,
    },
    /// The clock went backwards or is not finite.
    #[error("invalid clock reading {now}: {reason}")]
    InvalidClock {
        /// The refused reading, in seconds.
        now: f64,
        /// What is wrong with it.
        reason: String,
    },
}
