//! Shared helpers of the projection tests.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::{Path, PathBuf};

use gadp_core::{
    ArmLimits, CellProfile, GripperProfile, Mode, ProjectionOutcome, Projector, SafetyConstraints,
    SolverChoice,
};
use nalgebra::Vector3;
use proptest::prelude::*;

/// Tolerance the issue asks every output to meet.
pub const TOL: f64 = 1e-9;

pub fn profile(name: &str) -> GripperProfile {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../configs/grippers/{name}.yaml"));
    GripperProfile::load(path).unwrap()
}

/// A shipped cell profile (`configs/cells/{name}.yaml`).
pub fn cell(name: &str) -> CellProfile {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../configs/cells/{name}.yaml"));
    CellProfile::load(path).unwrap()
}

/// The emulated Panda cell's arm clamps.
pub fn panda_arm() -> ArmLimits {
    cell("panda").arm.limits
}

pub fn project(
    profile: &GripperProfile,
    c: &SafetyConstraints,
    mode: Mode,
    solver: SolverChoice,
    start: &Vector3<f64>,
    deltas: &[Vector3<f64>],
) -> ProjectionOutcome {
    Projector::new(profile, c.clone(), mode, solver)
        .unwrap()
        .project(start, deltas)
        .unwrap()
}

/// Path waypoints `start + cumsum(steps)`.
pub fn path(start: &Vector3<f64>, steps: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    steps
        .iter()
        .scan(*start, |p, s| {
            *p += s;
            Some(*p)
        })
        .collect()
}

/// Largest violation of table, workspace and step constraints, computed independently of the
/// crate's own check.
pub fn violation(
    profile: &GripperProfile,
    c: &SafetyConstraints,
    start: &Vector3<f64>,
    steps: &[Vector3<f64>],
) -> f64 {
    let mut worst: f64 = 0.0;
    for (p, s) in path(start, steps).iter().zip(steps) {
        worst = worst.max(c.table_z + c.eps_safe - (p.z - profile.fingertip_below_tcp_m));
        for a in 0..3 {
            if let Some(min) = c.workspace_min {
                worst = worst.max(min[a] - p[a]);
            }
            if let Some(max) = c.workspace_max {
                worst = worst.max(p[a] - max[a]);
            }
            if let Some(step) = c.max_step_m {
                worst = worst.max(s[a].abs() - step[a]);
            }
        }
        for b in &c.keepout_boxes {
            let q = Vector3::new(p.x, p.y, p.z - profile.fingertip_below_tcp_m);
            let depth = (0..3)
                .map(|a| (q[a] - (b.min[a] - c.eps_safe)).min(b.max[a] + c.eps_safe - q[a]))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(depth);
        }
    }
    worst
}

/// Deepest reach (metres) of the fingertip point's straight path into any eps-inflated keep-out
/// box of the projector's constraint set (the boxes grown by the hand), sampled at 200 points a
/// segment: independent of the crate's exact check. The segment from a start inside a box is
/// left out, as the crate leaves it out. Negative or 0 when every segment stays out.
pub fn segment_violation(
    profile: &GripperProfile,
    grown: &SafetyConstraints,
    start: &Vector3<f64>,
    steps: &[Vector3<f64>],
) -> f64 {
    let tip = |p: &Vector3<f64>| Vector3::new(p.x, p.y, p.z - profile.fingertip_below_tcp_m);
    let eps = grown.eps_safe + grown.tracking_margin_m;
    let depth = |b: &gadp_core::KeepOutBox, q: &Vector3<f64>| {
        (0..3)
            .map(|a| (q[a] - (b.min[a] - eps)).min(b.max[a] + eps - q[a]))
            .fold(f64::INFINITY, f64::min)
    };
    let mut worst = f64::NEG_INFINITY;
    let mut from = tip(start);
    for (j, p) in path(start, steps).iter().enumerate() {
        let to = tip(p);
        for b in &grown.keepout_boxes {
            if j == 0 && depth(b, &from) > 0.0 {
                continue;
            }
            for i in 0..=200 {
                let t = i as f64 / 200.0;
                worst = worst.max(depth(b, &(from + (to - from) * t)));
            }
        }
        from = to;
    }
    worst
}

pub fn vec3(
    range: std::ops::Range<f64>,
    z: std::ops::Range<f64>,
) -> impl Strategy<Value = Vector3<f64>> {
    (range.clone(), range, z).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A start above the table and a chunk that tends downwards, as a policy near a grasp emits.
pub fn start_and_chunk(max_len: usize) -> impl Strategy<Value = (Vector3<f64>, Vec<Vector3<f64>>)> {
    (
        vec3(-0.3..0.3, 0.02..0.35),
        prop::collection::vec(vec3(-0.04..0.04, -0.08..0.03), 1..=max_len),
    )
}

/// The files under `dir` (relative to the repository) whose names start with `prefix`, sorted.
pub fn files(dir: &str, prefix: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(dir);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
        .collect();
    paths.sort();
    paths
}

/// The field an invalid fixture's `# refused-field:` header says the core refuses.
pub fn refused_field(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("# refused-field: "))
        .unwrap_or_else(|| panic!("{}: no refused-field header", path.display()));
    line.trim().to_string()
}
