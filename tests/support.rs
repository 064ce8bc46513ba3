//! Shared helpers for the verification tests: paths to the repository's data, scratch directories.

use std::path::PathBuf;

pub mod mutation;

/// The repository's top-level directory.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().map(PathBuf::from).unwrap_or_default()
}

/// A file under `data/`.
pub fn data_path(relative: &str) -> PathBuf {
    repo_root().join("data").join(relative)
}

/// A fresh, empty directory under the system's temporary directory, unique to this process and
/// call: `peanut-<suite>-<pid>-<n>-<name>`.
pub fn temp_dir(suite: &str, name: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU32, Ordering};
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    let dir = std::env::temp_dir().join(format!(
        "peanut-{suite}-{}-{}-{name}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a writable temporary directory");
    dir
}
