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
/// How far below its commanded path the emulated Panda's fingertips pass where the projection
/// holds them at its floor, in metres: 1.1 mm at the deepest measured (the results' "ours w/o
/// G*" section, its lowest clearance 8.9 mm against eps_safe 10 mm: the TCP settles 0.2-0.3 mm
/// under each commanded waypoint and dips 0.7 mm more within an action), plus 0.4 mm of margin.
/// The arm's constraint set keeps the commanded path this much higher; with it that episode's
/// lowest point is 9.5 mm (the arm dips further along the higher floor). A real cell measures its
/// own arm.
pub const ARM_TRACKING_MARGIN_M: f64 = 0.0015;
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

/// The arm's own clamp on one action's TCP displacement per axis, in metres (the emulated
/// Panda cell clamps every larger step; a real cell sets its own).
pub const ARM_STEP_LIMIT_M: f64 = 0.05;
/// The emulated arm's clamp on one action's turn of the tool about its downward axis, in radians
/// (used only where the cell turns the tool at all): 0.1 rad per 0.5 s action is 0.2 rad/s, under
/// a tenth of the Panda's wrist joint speed limit (2.61 rad/s, datasheet).
pub const ARM_YAW_STEP_LIMIT_RAD: f64 = 0.1;
/// How far the emulated arm turns the tool from its home orientation at most, in radians: a
/// quarter turn either way keeps joint 7 (home 0.785 rad) inside its +-2.90 rad range (datasheet).
pub const ARM_YAW_LIMIT_RAD: f64 = std::f64::consts::FRAC_PI_2;
/// Lower corner of the box the arm keeps its commanded TCP target in, in metres (world frame of
/// the emulated cell: the Panda's base at the origin, the table top at z = 0).
pub const ARM_TARGET_MIN_M: [f64; 3] = [0.2, -0.45, 0.0];
/// Upper corner of that box, in metres.
pub const ARM_TARGET_MAX_M: [f64; 3] = [0.8, 0.45, 0.6];
/// Fraction of [`ARM_STEP_LIMIT_M`] the controller's final check allows (10 % margin).
pub const CONTROLLER_STEP_MARGIN: f64 = 0.9;
/// How far inside the arm's target box the controller's final check keeps the target, in metres.
pub const CONTROLLER_WORKSPACE_MARGIN_M: f64 = 0.01;
/// Fraction of [`ARM_YAW_STEP_LIMIT_RAD`] the controller's final check allows on each rotation
/// channel (10 % margin, as for the step). Roll and pitch are held by the emulated arm and yaw
/// is turned only where the cell turns the tool, so only a runaway command comes near it.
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

/// The controller's largest step per axis, in metres.
pub fn controller_step_limit_m() -> f64 {
    ARM_STEP_LIMIT_M * CONTROLLER_STEP_MARGIN
}

/// The controller's largest turn per rotation channel and action, in radians.
pub fn controller_rotation_step_limit_rad() -> f64 {
    ARM_YAW_STEP_LIMIT_RAD * CONTROLLER_ROTATION_STEP_MARGIN
}

/// The range `(min, max)` the controller keeps each gripper channel in.
pub fn controller_gripper_channel_range() -> (f64, f64) {
    let m = CONTROLLER_GRIPPER_CHANNEL_MARGIN;
    (
        GRIPPER_CHANNEL_TRAINED_MIN - m,
        GRIPPER_CHANNEL_TRAINED_MAX + m,
    )
}

/// The controller's target box `(min, max)`, in metres.
pub fn controller_workspace_m() -> ([f64; 3], [f64; 3]) {
    let m = CONTROLLER_WORKSPACE_MARGIN_M;
    (
        ARM_TARGET_MIN_M.map(|v| v + m),
        ARM_TARGET_MAX_M.map(|v| v - m),
    )
}
