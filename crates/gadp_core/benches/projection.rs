//! Projection cost per chunk: exact joint (chain), greedy clamp and clarabel, T = 4, 16, 64.
//! The chain-vs-greedy ratio at T = 16 with every constraint family is the figure the issue
//! asks for (target: within 20x).

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use gadp_core::{GripperProfile, KeepOutBox, Mode, Projector, SafetyConstraints, SolverChoice};
use nalgebra::Vector3;

const CHUNKS: usize = 64;

/// Deterministic descending chunks (xorshift; no RNG dependency needed for a benchmark).
fn chunks(t: usize) -> Vec<Vec<Vector3<f64>>> {
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    let mut uniform = move |lo: f64, hi: f64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + (hi - lo) * (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..CHUNKS)
        .map(|_| {
            (0..t)
                .map(|_| {
                    Vector3::new(
                        uniform(-0.02, 0.02),
                        uniform(-0.02, 0.02),
                        uniform(-0.04, 0.0),
                    )
                })
                .collect()
        })
        .collect()
}

fn every_family() -> SafetyConstraints {
    SafetyConstraints {
        workspace_min: Some([-0.4, -0.4, 0.0]),
        workspace_max: Some([0.4, 0.4, 0.5]),
        max_step_m: Some([0.03; 3]),
        keepout_boxes: vec![KeepOutBox {
            min: [0.05, -0.05, 0.0],
            max: [0.15, 0.05, 0.04],
        }],
        ..SafetyConstraints::default()
    }
}

fn bench(c: &mut Criterion) {
    let profile = GripperProfile::load(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/grippers/G0.yaml"),
    )
    .unwrap();
    let floor = 0.01 + profile.fingertip_below_tcp_m;
    let start = Vector3::new(0.0, 0.0, floor + 0.03);
    let cases: [(&str, SafetyConstraints, Mode, SolverChoice); 5] = [
        (
            "joint/table",
            SafetyConstraints::default(),
            Mode::Joint,
            SolverChoice::Auto,
        ),
        (
            "greedy/table",
            SafetyConstraints::default(),
            Mode::Greedy,
            SolverChoice::Auto,
        ),
        ("joint/all", every_family(), Mode::Joint, SolverChoice::Auto),
        (
            "greedy/all",
            every_family(),
            Mode::Greedy,
            SolverChoice::Auto,
        ),
        (
            "clarabel/all",
            every_family(),
            Mode::Joint,
            SolverChoice::Clarabel,
        ),
    ];
    for t in [4, 16, 64] {
        let data = chunks(t);
        let mut group = c.benchmark_group(format!("projection/T{t}"));
        for (name, constraints, mode, solver) in &cases {
            if *solver == SolverChoice::Clarabel && t > 16 {
                continue; // milliseconds per call: not the hot path
            }
            let mut projector =
                Projector::new(&profile, constraints.clone(), *mode, *solver).unwrap();
            let mut i = 0;
            group.bench_function(BenchmarkId::from_parameter(name), |b| {
                b.iter(|| {
                    i = (i + 1) % CHUNKS;
                    black_box(projector.project(&start, black_box(&data[i])).unwrap())
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
