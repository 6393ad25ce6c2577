//! Prints the gripper profile JSON schema:
//! `cargo run --example write_schema > configs/schema/gripper-profile.schema.json`.
fn main() {
    print!("{}", gadp_core::profile_json_schema());
}
