//! A crate that depends on `xdem` for the solvers builds none of the application: the normal
//! dependency tree of `xdem` holds no command-line parser, progress bar, plotting stack or the
//! old VTK crate (they live in `xdem-app`, a dev-dependency of `xdem` only).

use std::process::Command;

/// Crates that belong to the application, not the library.
const APPLICATION_CRATES: [&str; 8] = [
    "clap",
    "clap_builder",
    "clap_derive",
    "indicatif",
    "plotters",
    "lexopt",
    "vtkio",
    "xdem-app",
];

#[test]
fn xdem_normal_dependencies_hold_no_application_crate() {
    let Some(cargo) = std::env::var_os("CARGO") else {
        println!("skipped: the environment variable CARGO (the cargo binary) is not set");
        return;
    };
    let output = match Command::new(&cargo)
        .args([
            "tree",
            "-p",
            "xdem",
            "-e",
            "normal",
            "--offline",
            "--prefix",
            "none",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
    {
        Ok(output) => output,
        Err(e) => {
            println!("skipped: cannot run {}: {e}", cargo.to_string_lossy());
            return;
        }
    };
    let tree = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "cargo tree failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        tree.lines().any(|l| l.starts_with("xdem-core ")),
        "the tree lists the solver crates:\n{tree}"
    );
    let offending: Vec<&str> = tree
        .lines()
        .filter(|line| {
            let name = line.split_whitespace().next().unwrap_or("");
            APPLICATION_CRATES.contains(&name)
        })
        .collect();
    assert!(
        offending.is_empty(),
        "xdem's normal dependencies include application crates:\n{}",
        offending.join("\n")
    );
}
