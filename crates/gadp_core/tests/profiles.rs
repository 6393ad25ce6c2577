//! Gripper profile files: the shipped profiles, the valid-*/invalid-* fixtures and the
//! committed JSON schema.

use std::path::{Path, PathBuf};

use gadp_core::{profile_json_schema, GripperMapping, GripperProfile, ProfileError};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn yaml_files(dir: &Path, prefix: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_str().unwrap();
            name.starts_with(prefix) && name.ends_with(".yaml")
        })
        .collect();
    files.sort();
    files
}

/// The field an invalid fixture must be refused for, from its `# expect-field:` header.
fn expected_field(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let first = text.lines().next().unwrap();
    first
        .strip_prefix("# expect-field: ")
        .unwrap_or_else(|| panic!("{path:?} lacks a header"))
        .to_string()
}

#[test]
fn shipped_profiles_load_and_match_their_file_names() {
    let files = yaml_files(&repo().join("configs/grippers"), "G");
    assert_eq!(files.len(), 6, "G0..G5 are shipped");
    for path in files {
        let profile = GripperProfile::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(profile.name, path.file_stem().unwrap().to_str().unwrap());
    }
}

#[test]
fn shipped_profiles_match_the_paper_table() {
    // (name, TCP length cm, max jaw width cm) from the paper's gripper figure.
    let table = [
        ("G0", 20.0, 8.0),
        ("G1", 23.5, 11.5),
        ("G2", 17.5, 8.5),
        ("G3", 18.0, 10.0),
        ("G4", 16.0, 7.5),
        ("G5", 16.0, 8.5),
    ];
    for (name, tcp_cm, width_cm) in table {
        let p = GripperProfile::load(repo().join(format!("configs/grippers/{name}.yaml"))).unwrap();
        assert!((p.tcp_length_m * 100.0 - tcp_cm).abs() < 1e-9, "{name}");
        assert!((p.max_width_m * 100.0 - width_cm).abs() < 1e-9, "{name}");
    }
}

#[test]
fn mapping_worked_examples() {
    let load =
        |n: &str| GripperProfile::load(repo().join(format!("configs/grippers/{n}.yaml"))).unwrap();
    let g0 = load("G0");
    let g1 = GripperMapping::new(&g0, &load("G1"));
    let g4 = GripperMapping::new(&g0, &load("G4"));
    assert!((g1.height_offset_m - (-0.035)).abs() < 1e-12);
    assert!((g4.height_offset_m - 0.040).abs() < 1e-12);
    assert!((g1.width_scale - 0.08 / 0.115).abs() < 1e-12);
    // Fully open G1 reads as fully open G0.
    assert!((g1.map_width(0.115) - 0.08).abs() < 1e-12);
    assert_eq!(GripperMapping::new(&g0, &g0), GripperMapping::identity());
}

#[test]
fn valid_fixtures_load() {
    let files = yaml_files(&repo().join("tests/fixtures/grippers"), "valid-");
    assert!(files.len() >= 3);
    for path in files {
        GripperProfile::load(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    }
}

#[test]
fn invalid_fixtures_are_refused_naming_file_and_field() {
    let files = yaml_files(&repo().join("tests/fixtures/grippers"), "invalid-");
    assert!(files.len() >= 15, "one fixture per rule");
    for path in files {
        let field = expected_field(&path);
        let err = GripperProfile::load(&path).expect_err(&format!("{path:?} must be refused"));
        let message = err.to_string();
        assert!(
            message.starts_with(&path.display().to_string()),
            "{message}"
        );
        assert!(
            message.contains(&field),
            "{path:?}: `{message}` does not name `{field}`"
        );
    }
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let err = GripperProfile::load("/nonexistent/G9.yaml").unwrap_err();
    assert!(matches!(err, ProfileError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/G9.yaml"));
}

#[test]
fn committed_schema_is_current() {
    let committed = std::fs::read_to_string(
        repo().join("configs/schema/gripper-profile.schema.json"),
    )
    .expect(
        "configs/schema/gripper-profile.schema.json is committed (regenerate: gadp schema --write)",
    );
    assert_eq!(
        committed,
        profile_json_schema(),
        "regenerate with `gadp schema --write`"
    );
}

#[test]
fn profile_id_tracks_content() {
    let path = repo().join("configs/grippers/G3.yaml");
    let a = GripperProfile::load(&path).unwrap();
    let mut b = a.clone();
    assert_eq!(a.id(), b.id());
    assert!(a.id().starts_with("G3@"));
    b.tcp_length_m += 0.001;
    assert_ne!(a.id(), b.id(), "same name, other numbers: another profile");
}

/// The mount ablation's straight bound of a bent hand: deeper and wider than the hand, never less.
#[test]
fn on_axis_bound_covers_the_bent_hand() {
    let dir = repo().join("configs/grippers/mounts");
    for name in ["G3-tilt15", "G3-offset30", "G0-clock90"] {
        let bent = GripperProfile::load(dir.join(format!("{name}.yaml"))).unwrap();
        let bound = bent.on_axis_bound(0.0);
        assert!(bound.mount.is_none(), "{name}: the bound sits straight");
        assert!(
            bound.fingertip_below_tcp_m >= bent.fingertip_below_tcp_m - 1e-12,
            "{name}"
        );
        assert!(
            bound.footprint_radius_m() >= bent.footprint_radius_m(),
            "{name}"
        );
        // The tilted open fingers' deepest corner: the cylinder of the footprint radius tilted.
        let tilt = bent.mount.as_ref().unwrap().tilt_deg.to_radians();
        let deepest = bent.footprint_radius_m() * tilt.sin()
            + (bent.tcp_length_m + bent.fingertip_below_tcp_m) * tilt.cos();
        assert!((bound.fingertip_below_tcp_m - (deepest - bent.tcp_length_m)).abs() < 1e-12);
    }
    let straight = GripperProfile::load(repo().join("configs/grippers/G3.yaml")).unwrap();
    assert_eq!(straight.on_axis_bound(0.0), straight);
    // A straight hand on a flange tilted 15 degrees reaches as deep as the same hand tilted 15.
    let tilted = GripperProfile::load(dir.join("G3-tilt15.yaml")).unwrap();
    let arriving = straight.on_axis_bound(15.0);
    assert_eq!(
        arriving.fingertip_below_tcp_m,
        tilted.on_axis_bound(0.0).fingertip_below_tcp_m
    );
}
