//! One module per subcommand.

pub mod bench;
pub mod calibrate;
pub mod design;
pub mod linear;
pub mod regress;
pub mod report;
pub mod road;
pub mod scenario;
pub mod simulate;
pub mod slurm;
pub mod study;

/// The name a value has in study files and on flags (its serde name, e.g. `left`,
/// `adams4`), for the summaries: printing Rust's `Left` would show a word the flags
/// refuse.
pub fn input_name<T: serde::Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(e) => format!("({e})"),
    }
}
