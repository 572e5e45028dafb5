//! A closed stdout pipe ends the short commands of both binaries quietly, as it does other
//! Unix tools: killed by SIGPIPE (exit status 141 in a shell), no panic message. The pipe's
//! reader (`true`) has exited before the command starts writing, so the write always meets
//! a closed pipe.

use std::process::Command;

use chimney_tests::{binary, workspace, Scratch};

fn check_into_closed_pipe(bin: &str, dir: &Scratch) {
    let scene = workspace().join("scenarios/fluidization/demo.toml");
    let err = dir.0.join(format!("{bin}.stderr"));
    let script = format!(
        "(sleep 0.5; exec '{}' check '{}') 2>'{}' | true; echo ${{PIPESTATUS[0]}}",
        binary(bin).display(),
        scene.display(),
        err.display()
    );
    let out = Command::new("bash")
        .arg("-c")
        .arg(&script)
        .output()
        .expect("bash runs");
    let status = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let stderr = std::fs::read_to_string(&err).unwrap_or_default();
    assert!(
        !stderr.contains("panicked"),
        "{bin} check panicked on a closed pipe: {stderr}"
    );
    assert_eq!(
        status, "141",
        "{bin} check into a closed pipe: exit status {status}, expected 141 (SIGPIPE); {stderr}"
    );
}

#[test]
fn check_into_a_closed_pipe_ends_quietly() {
    let dir = Scratch::new("closed-pipe");
    check_into_closed_pipe("lbm-service", &dir);
    check_into_closed_pipe("dem-adapter", &dir);
}
