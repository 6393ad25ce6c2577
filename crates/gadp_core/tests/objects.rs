//! Problem class: object profiles. The shipped objects and the valid fixtures load; each invalid
//! fixture is refused naming the field its header names; an object's extent holds every geom.

mod common;

use std::path::{Path, PathBuf};

use common::{files, refused_field};

use gadp_core::object::{Geom, Split};
use gadp_core::ObjectProfile;
use proptest::prelude::*;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

#[test]
fn the_shipped_objects_and_the_valid_fixtures_load() {
    let shipped = files("configs/objects", "");
    assert!(shipped.len() >= 2);
    for path in shipped
        .iter()
        .chain(&files("tests/fixtures/objects", "valid-"))
    {
        ObjectProfile::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
    let block = ObjectProfile::load(repo("configs/objects/block.yaml")).unwrap();
    let banana = ObjectProfile::load(repo("configs/objects/banana.yaml")).unwrap();
    assert_eq!(
        (block.split, banana.split),
        (Split::Training, Split::Evaluation)
    );
}

#[test]
fn each_invalid_fixture_is_refused_naming_its_field() {
    let invalid = files("tests/fixtures/objects", "invalid-");
    assert!(invalid.len() >= 20, "{} fixtures", invalid.len());
    for path in invalid {
        let err = ObjectProfile::load(&path).expect_err(&path.display().to_string());
        assert_eq!(
            err.field(),
            Some(refused_field(&path).as_str()),
            "{}: {err}",
            path.display()
        );
        assert!(err.to_string().starts_with(&path.display().to_string()));
    }
}

#[test]
fn the_banana_lies_across_the_jaws_and_is_4_cm_thick() {
    let banana = ObjectProfile::load(repo("configs/objects/banana.yaml")).unwrap();
    let (lo, hi) = banana.extent_m();
    assert!((hi[2] - lo[2] - 0.04).abs() < 1e-12, "{lo:?} {hi:?}");
    assert!(
        hi[1] - lo[1] > 0.1,
        "the arc runs along body y: {lo:?} {hi:?}"
    );
    assert!((banana.placement_yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-0.05..0.05f64)
}

fn unit_quaternion() -> impl Strategy<Value = [f64; 4]> {
    prop::array::uniform4(-1.0..1.0f64)
        .prop_filter("a turn", |q| q.iter().map(|v| v * v).sum::<f64>() > 0.01)
        .prop_map(|q| {
            let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            q.map(|v| v / n)
        })
}

fn geom() -> impl Strategy<Value = Geom> {
    prop_oneof![
        (
            prop::array::uniform3(0.002..0.05f64),
            point(),
            unit_quaternion()
        )
            .prop_map(|(half_size_m, pos_m, quat_wxyz)| Geom::Box {
                half_size_m,
                pos_m,
                quat_wxyz
            }),
        (0.002..0.05f64, 0.002..0.05f64, point()).prop_map(|(radius_m, half_height_m, pos_m)| {
            Geom::Cylinder {
                radius_m,
                half_height_m,
                pos_m,
            }
        }),
        (point(), point(), 0.002..0.05f64).prop_map(|(from_m, to_m, radius_m)| Geom::Capsule {
            from_m,
            to_m,
            radius_m
        }),
        (0.002..0.05f64, point()).prop_map(|(radius_m, pos_m)| Geom::Sphere { radius_m, pos_m }),
    ]
}

proptest! {
    /// The object's extent is the union of its geoms' extents: it holds each, and each of its
    /// six faces is some geom's face.
    #[test]
    fn the_extent_holds_every_geom_and_no_more(geoms in prop::collection::vec(geom(), 1..6)) {
        let mut object = ObjectProfile::load(repo("configs/objects/block.yaml")).unwrap();
        object.geoms = geoms;
        let (lo, hi) = object.extent_m();
        for axis in 0..3 {
            let ext: Vec<_> = object.geoms.iter().map(Geom::extent_m).collect();
            prop_assert!(ext.iter().all(|(a, b)| lo[axis] <= a[axis] && b[axis] <= hi[axis]));
            prop_assert!(ext.iter().any(|(a, _)| a[axis] == lo[axis]));
            prop_assert!(ext.iter().any(|(_, b)| b[axis] == hi[axis]));
        }
    }
}

proptest! {
    /// A turned box's extent holds its eight corners, and touches one on every face.
    #[test]
    fn a_turned_boxs_extent_is_the_box_around_its_corners(
        h in prop::array::uniform3(0.002..0.05f64),
        q in unit_quaternion(),
    ) {
        let [w, x, y, z] = q;
        let turn = |v: [f64; 3]| {
            // v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
            let u = [x, y, z];
            let cross = |a: [f64; 3], b: [f64; 3]| {
                [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
            };
            let t = cross(u, v);
            let tt = cross(u, t);
            [0, 1, 2].map(|a| v[a] + 2.0 * w * t[a] + 2.0 * tt[a])
        };
        let corners: Vec<[f64; 3]> = (0..8)
            .map(|i| turn([0, 1, 2].map(|a| if i >> a & 1 == 1 { h[a] } else { -h[a] })))
            .collect();
        let geom = Geom::Box { half_size_m: h, pos_m: [0.0; 3], quat_wxyz: q };
        let (lo, hi) = geom.extent_m();
        for axis in 0..3 {
            let (cmin, cmax) = corners.iter().fold((f64::MAX, f64::MIN), |(a, b), c| {
                (a.min(c[axis]), b.max(c[axis]))
            });
            prop_assert!((lo[axis] - cmin).abs() < 1e-12 && (hi[axis] - cmax).abs() < 1e-12);
        }
    }
}
