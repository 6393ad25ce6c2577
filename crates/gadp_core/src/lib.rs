//! # gadp_core
//!
//! The real-time core of gadp-stack: gripper profiles ([`profile`]), cell profiles ([`cell`]),
//! object profiles ([`object`]),
//! the gripper mapping of the observation ([`mapping`]), the exact safety projection of action
//! chunks ([`projection`]) and the action-chunk scheduler ([`scheduler`]). With the `python`
//! feature it builds the `gadp_stack.core` extension module.

pub mod cell;
pub mod constraints;
mod document;
pub mod error;
pub mod limits;
pub mod mapping;
pub mod mount;
pub mod object;
pub mod profile;
pub mod projection;
mod rules;

pub use cell::{cell_json_schema, ArmLimits, ArmModel, CellProfile};
pub use constraints::{HalfSpace, KeepOutBox, SafetyConstraints};
pub use error::{CellError, ObjectError, ProfileError, ProjectionError, SchedulerError};
pub use mapping::{GripperMapping, MountPose};
pub use mount::Mount;
pub use object::{object_json_schema, ObjectProfile};
pub use profile::{profile_json_schema, GripperKind, GripperProfile};
pub use projection::{project_chunk, Mode, ProjectionOutcome, Projector, SolverChoice, Status};
pub mod scheduler;

pub use scheduler::{Chunk, Command, Scheduler, SchedulerConfig};

#[cfg(feature = "python")]
mod python;
