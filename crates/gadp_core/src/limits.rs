//! Every numeric limit of the core, named, with its margin (libfranka style).
//!
//! A limit that guards hardware is the physical bound *minus* a margin, so that a value that
//! passes validation is never on the edge of what the hardware accepts.

/// Shortest flange-to-TCP length accepted for a gripper profile, in metres.
pub const TCP_LENGTH_MIN_M: f64 = 0.05;
/// Longest flange-to-TCP length accepted for a gripper profile, in metres (a Panda with a
/// 0.40 m tool cannot reach the table of a tabletop cell any more).
pub const TCP_LENGTH_MAX_M: f64 = 0.40;
/// Narrowest maximum jaw opening accepted, in metres.
pub const JAW_WIDTH_MAX_MIN_M: f64 = 0.01;
/// Widest maximum jaw opening accepted, in metres (two-finger grippers of this class).
pub const JAW_WIDTH_MAX_MAX_M: f64 = 0.25;
/// Deepest fingertip reach below the TCP accepted, in metres.
pub const FINGERTIP_BELOW_TCP_MAX_M: f64 = 0.05;
/// Smallest finger dimension (length, thickness, pad) accepted, in metres.
pub const FINGER_DIMENSION_MIN_M: f64 = 0.001;
/// Largest finger thickness or pad dimension accepted, in metres.
pub const FINGER_DIMENSION_MAX_M: f64 = 0.10;
/// Farthest reach of a hand from its tool axis, seen from above, accepted in a profile, in metres:
/// the widest jaw accepted (`JAW_WIDTH_MAX_MAX_M`) open, with its fingers, stays inside it.
pub const HAND_REACH_MAX_M: f64 = 0.25;
/// Largest clocking of a hand about the flange axis a profile may state, in degrees. The
/// compensation turns the flange back by it with the arm's last joint: the Panda's turns
/// +-2.8973 rad (datasheet) and rests at 0.7853 rad in the cell's home posture, so 115 degrees
/// (2.007 rad) either way keeps it 0.1 rad inside its range (120 would leave 0.002 rad, inside
/// the controller's 0.02 rad joint margin). Another arm's start IK refuses a mount its joints
/// cannot turn back (`MountUnreachableError`, Python).
pub const MOUNT_CLOCK_MAX_DEG: f64 = 115.0;
/// Largest tilt of a hand's axis from the flange axis (an angled adapter), in degrees: the
/// compensation tilts the flange back by it, and at the home posture the Panda's wrist flexion
/// (joint 6 at 1.9 rad, range -0.0175..3.7525 rad, datasheet) keeps over 1.3 rad either way.
pub const MOUNT_TILT_MAX_DEG: f64 = 30.0;
/// Farthest a hand's mounting point may lie off the flange axis (an offset plate), in metres.
pub const MOUNT_OFFSET_MAX_M: f64 = 0.05;
/// Tightest calibration tolerance a profile may ask for, in metres (below MuJoCo's geometry
/// resolution at this scale a check would only measure noise).
pub const CALIBRATION_TOLERANCE_MIN_M: f64 = 1e-5;
/// Loosest calibration tolerance a profile may ask for, in metres.
pub const CALIBRATION_TOLERANCE_MAX_M: f64 = 0.01;
/// Longest gripper name accepted, in bytes.
pub const PROFILE_NAME_MAX_LEN: usize = 64;

/// Default clearance kept between the lowest fingertip point and the table, in metres
/// (the paper's epsilon_safe).
pub const EPS_SAFE_DEFAULT_M: f64 = 0.01;
/// Largest clearance accepted for `eps_safe`, in metres.
pub const EPS_SAFE_MAX_M: f64 = 0.10;
/// Largest tracking margin a constraint set accepts, in metres.
pub const TRACKING_MARGIN_MAX_M: f64 = 0.01;
/// Largest coordinate magnitude accepted for any constraint, in metres: a tabletop cell is
/// a few metres across, and the QP path uses [`QP_UNBOUNDED_M`] as "no bound".
pub const COORDINATE_LIMIT_M: f64 = 10.0;
/// Stand-in bound for an absent constraint row in the clarabel path, in metres: two orders of
/// magnitude beyond [`COORDINATE_LIMIT_M`] so that it can never be active.
pub const QP_UNBOUNDED_M: f64 = 1.0e3;
/// Longest action chunk the projection accepts (the reference horizon is 4, Diffusion Policy's 16).
pub const MAX_HORIZON: usize = 1024;
/// Violation below which a path counts as feasible, in metres: a few hundred ulps of a
/// coordinate near 1 m, far below any physical effect.
pub const FEASIBILITY_TOLERANCE_M: f64 = 1e-12;
/// Violation above which a projected chunk is refused and replaced by the hold fallback, in
/// metres (the clarabel path converges to about 1e-10).
pub const VERIFY_TOLERANCE_M: f64 = 1e-9;

/// Shortest action period the scheduler accepts, in seconds (1 kHz, libfranka's rate).
pub const ACTION_PERIOD_MIN_S: f64 = 1e-3;
/// Longest action period the scheduler accepts, in seconds.
pub const ACTION_PERIOD_MAX_S: f64 = 10.0;
/// Longest chunk the scheduler accepts, in actions.
pub const SCHEDULER_MAX_CHUNK_LEN: usize = 1024;
/// Widest action vector the scheduler accepts.
pub const SCHEDULER_MAX_ACTION_DIM: usize = 64;
/// Default number of consecutive starved ticks before the scheduler stops the arm.
pub const STARVED_TICKS_DEFAULT: u32 = 10;
/// How far a chunk's observation time may lie ahead of the scheduler clock, in seconds (clock
/// jitter between processes on one host; a chunk from further ahead is refused).
pub const OBSERVATION_FUTURE_TOLERANCE_S: f64 = 0.01;
/// Largest latency offset accepted between observation time and execution, in seconds.
pub const EXECUTION_OFFSET_MAX_S: f64 = 5.0;

/// Cell profile format version this core reads.
pub const CELL_FORMAT_VERSION: u32 = 1;

/// The object profile format this core reads (`configs/objects/`).
pub const OBJECT_FORMAT_VERSION: u32 = 1;
/// Lightest object accepted, in kilograms (robosuite's meshes at its densities weigh from 3 g).
pub const OBJECT_MASS_MIN_KG: f64 = 0.001;
/// Heaviest object accepted, in kilograms: the smallest payload of the cells' arms (the Panda's
/// 3 kg, Franka's datasheet).
pub const OBJECT_MASS_MAX_KG: f64 = 3.0;
/// Smallest geom dimension (half size, radius) accepted, in metres: below it MuJoCo's contacts at
/// this scale are unreliable and no camera of the cells resolves it.
pub const OBJECT_DIMENSION_MIN_M: f64 = 0.002;
/// Largest distance of any part of an object from its body origin, in metres: a tabletop object
/// a two-finger jaw picks fits in a 30 cm cube.
pub const OBJECT_EXTENT_MAX_M: f64 = 0.15;
/// Smallest scale accepted for an object's mesh: robosuite's meshes are in metres, and a file in
/// other units is converted once rather than scaled by orders of magnitude here.
pub const OBJECT_MESH_SCALE_MIN: f64 = 0.1;
/// Largest scale accepted for an object's mesh.
pub const OBJECT_MESH_SCALE_MAX: f64 = 10.0;
/// Most geoms one object may have (the banana has 5 capsules).
pub const OBJECT_GEOMS_MAX: usize = 64;
/// Smallest sliding friction coefficient accepted: near-frictionless (PTFE on steel is about
/// 0.04); a jaw holds an object by this friction.
pub const OBJECT_SLIDING_FRICTION_MIN: f64 = 0.01;
/// Largest sliding friction coefficient accepted (rubber on wood is about 1).
pub const OBJECT_SLIDING_FRICTION_MAX: f64 = 5.0;
/// Largest torsional or rolling friction coefficient accepted (MuJoCo's are metres).
pub const OBJECT_SPIN_FRICTION_MAX: f64 = 0.1;
/// Smallest per-action TCP step a cell's arm may clamp to, in metres (a finer clamp could not
/// follow the demonstrations' 2.5 cm steps at all).
pub const ARM_STEP_LIMIT_MIN_M: f64 = 0.005;
/// Largest per-action TCP step a cell's arm may clamp to, in metres: 0.2 m per 0.5 s action is
/// 0.4 m/s, under a quarter of the Panda's Cartesian speed limit (1.7 m/s, datasheet).
pub const ARM_STEP_LIMIT_MAX_M: f64 = 0.2;
/// Smallest per-action turn of the tool a cell's arm may clamp to, in radians.
pub const ARM_YAW_STEP_LIMIT_MIN_RAD: f64 = 0.01;
/// Largest per-action turn of the tool a cell's arm may clamp to, in radians (0.5 rad per 0.5 s
/// action is 1 rad/s, under a wrist joint's speed limit on the arms of this class).
pub const ARM_YAW_STEP_LIMIT_MAX_RAD: f64 = 0.5;
/// Largest joint angle a home posture may state, in radians (one turn either way).
pub const JOINT_ANGLE_MAX_RAD: f64 = 2.0 * std::f64::consts::PI;
/// Slowest joint speed limit a cell's arm may state, in rad/s.
pub const JOINT_SPEED_MIN_RAD_S: f64 = 0.1;
/// Fastest joint speed limit a cell's arm may state, in rad/s (the arms of this class: 1.2 to 3.1).
pub const JOINT_SPEED_MAX_RAD_S: f64 = 10.0;
/// Smallest joint position gain of a cell's servo, in N m / rad.
pub const SERVO_KP_MIN: f64 = 1.0;
/// Largest joint position gain of a cell's servo, in N m / rad.
pub const SERVO_KP_MAX: f64 = 1.0e5;
/// Smallest velocity-to-position gain ratio of a cell's servo, in s.
pub const SERVO_KV_PER_KP_MIN_S: f64 = 1e-3;
/// Largest velocity-to-position gain ratio of a cell's servo, in s.
pub const SERVO_KV_PER_KP_MAX_S: f64 = 1.0;
/// Smallest joint torque limit of a cell's arm, in N m.
pub const JOINT_TORQUE_MIN_NM: f64 = 0.1;
/// Largest joint torque limit of a cell's arm, in N m (the iiwa 14's base joints: 320 N m,
/// datasheet; a tabletop arm of this class stays below this).
pub const JOINT_TORQUE_MAX_NM: f64 = 500.0;
/// Smallest table half extent, in metres.
pub const TABLE_HALF_SIZE_MIN_M: f64 = 0.005;
/// Largest table half extent, in metres.
pub const TABLE_HALF_SIZE_MAX_M: f64 = 3.0;
/// Smallest bin dimension (inner half width, wall height), in metres.
pub const BIN_DIMENSION_MIN_M: f64 = 0.01;
/// Largest bin dimension, in metres.
pub const BIN_DIMENSION_MAX_M: f64 = 0.5;
/// Narrowest vertical field of view of a cell's camera, in degrees.
pub const CAMERA_FOVY_MIN_DEG: f64 = 10.0;
/// Widest vertical field of view of a cell's camera, in degrees (a pinhole model past this is
/// a fisheye the point cloud's rays do not describe).
pub const CAMERA_FOVY_MAX_DEG: f64 = 150.0;
/// Shortest distance between a camera and the point it looks at, in metres.
pub const CAMERA_AXIS_MIN_M: f64 = 0.05;
/// Least horizontal part of the fixed camera's viewing direction (sine of its tilt from the
/// vertical): its image's up is towards +z, which a straight-down view does not define.
pub const CAMERA_AXIS_MIN_TILT: f64 = 0.01;
/// Smallest image side, in pixels.
pub const IMAGE_SIDE_MIN_PX: u32 = 16;
/// Largest image height, in pixels.
pub const IMAGE_HEIGHT_MAX_PX: u32 = 1080;
/// Largest image width, in pixels.
pub const IMAGE_WIDTH_MAX_PX: u32 = 1920;
/// How far a built cell may lie from what its profile states for `gadp sim check --cell` to pass
/// it (the home TCP, the reach of the object region and the bin), in metres: the gripper
/// profiles' default calibration tolerance.
pub const CELL_CHECK_TOLERANCE_M: f64 = 0.001;
/// How far the built flange may be turned from a cell profile's stated home orientation for
/// `gadp sim check --cell` to pass it, in radians (about 0.6 degrees: the wrist camera's view of
/// a point 30 cm below it moves 3 mm).
pub const CELL_CHECK_ANGLE_TOLERANCE_RAD: f64 = 0.01;
/// How far from 1 a stated unit quaternion's norm may be (rounding of written decimals).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-6;
/// Fraction of a cell's per-action step clamp the controller's final check allows (10 % margin).
pub const CONTROLLER_STEP_MARGIN: f64 = 0.9;
/// How far inside a cell's target box the controller's final check keeps the target, in metres.
pub const CONTROLLER_WORKSPACE_MARGIN_M: f64 = 0.01;
/// Fraction of a cell's per-action turn clamp the controller's final check allows on each
/// rotation channel (10 % margin, as for the step). Roll and pitch are held by the emulated arm
/// and yaw is turned only where the cell turns the tool, so only a runaway command comes near it.
pub const CONTROLLER_ROTATION_STEP_MARGIN: f64 = 0.9;
/// Lowest value of a gripper channel (the open and close scores, one-hot in the demonstrations)
/// the policy is trained on.
pub const GRIPPER_CHANNEL_TRAINED_MIN: f64 = 0.0;
/// Highest value of a gripper channel the policy is trained on.
pub const GRIPPER_CHANNEL_TRAINED_MAX: f64 = 1.0;
/// How far beyond the trained range the controller lets a gripper channel go (a denoised score
/// overshoots a little); the arm compares the two scores and bounds neither.
pub const CONTROLLER_GRIPPER_CHANNEL_MARGIN: f64 = 0.5;
/// How far inside the controller's bounds the projection keeps a chunk, in metres: a certified
/// chunk then passes the controller's check unchanged despite solver round-off
/// ([`VERIFY_TOLERANCE_M`] is a thousand times smaller).
pub const PROJECTION_INSIDE_CONTROLLER_M: f64 = 1e-6;

/// The range `(min, max)` the controller keeps each gripper channel in.
pub fn controller_gripper_channel_range() -> (f64, f64) {
    let m = CONTROLLER_GRIPPER_CHANNEL_MARGIN;
    (
        GRIPPER_CHANNEL_TRAINED_MIN - m,
        GRIPPER_CHANNEL_TRAINED_MAX + m,
    )
}
