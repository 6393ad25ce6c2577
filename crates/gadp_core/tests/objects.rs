//! Problem class: object profiles. The shipped objects and the valid fixtures load; each invalid
//! fixture is refused naming the field its header names; an object's extent holds every geom.

use std::path::{Path, PathBuf};

use gadp_core::object::{Geom, Split};
use gadp_core::ObjectProfile;
use proptest::prelude::*;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

fn files(dir: &str, prefix: &str) -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(repo(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
        .collect();
    paths.sort();
    paths
}

fn refused_field(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("# refused-field: "))
        .unwrap_or_else(|| panic!("{}: no refused-field header", path.display()));
    line.trim().to_string()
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

fn geom() -> impl Strategy<Value = Geom> {
    prop_oneof![
        (prop::array::uniform3(0.002..0.05f64), point())
            .prop_map(|(half_size_m, pos_m)| Geom::Box { half_size_m, pos_m }),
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
