//! A reader that stops early (`cargo xtask run S.ron --check | head -1`) ends the task quietly:
//! no panic, no error message, the status of a process ended by SIGPIPE (141) or success.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

const SCENARIO: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../data/scenarios/funnel-spheres-small.ron");

/// The tasks tried, each printing more than one line on stdout.
fn tasks() -> Vec<Vec<&'static str>> {
    vec![
        vec!["run", SCENARIO, "--check"],
        vec!["ccd", "--factors", "3"],
        vec!["ccd", "--factors", "3", "--csv"],
    ]
}

fn assert_quiet(args: &[&str], status: std::process::ExitStatus, stderr: &[u8]) {
    let stderr = String::from_utf8_lossy(stderr);
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    assert!(!stderr.contains("Broken pipe"), "{args:?}: {stderr}");
    assert!(status.success() || status.code() == Some(141), "{args:?}: {status:?}: {stderr}");
}

/// Stdout's reader is gone before the task starts, so its first line already meets a closed
/// pipe (what `| head -1` does to every line after the first, deterministically).
#[test]
fn a_closed_stdout_ends_every_task_quietly() {
    for args in tasks() {
        let (reader, writer) = std::io::pipe().expect("a pipe");
        drop(reader);
        let output = Command::new(env!("CARGO_BIN_EXE_xtask"))
            .args(&args)
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .expect("start xtask");
        // Writing into a pipe without a reader must have happened: the task printed lines.
        assert_eq!(output.status.code(), Some(141), "{args:?}: {output:?}");
        assert_quiet(&args, output.status, &output.stderr);
    }
}

/// As `| head -1`: the first line is read, then the reader closes.
#[test]
fn a_reader_that_closes_after_the_first_line_ends_every_task_quietly() {
    for args in tasks() {
        let mut child = Command::new(env!("CARGO_BIN_EXE_xtask"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start xtask");
        let mut first = String::new();
        BufReader::new(child.stdout.take().expect("stdout")).read_line(&mut first).expect("a line");
        assert!(!first.is_empty(), "{args:?}: no first line");
        let output = child.wait_with_output().expect("xtask ends");
        assert_quiet(&args, output.status, &output.stderr);
    }
}
