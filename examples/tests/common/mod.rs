//! What the binaries' integration tests share.

use std::process::Command;

/// Run the `derivative` binary with `args`: whether it succeeded, and stdout then stderr.
pub fn derivative(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_derivative")).args(args).output().expect("derivative runs");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    (out.status.success(), text)
}
