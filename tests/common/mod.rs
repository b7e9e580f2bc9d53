//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The crate root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = root().join("target").join("test-out").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

/// `../shared/data/<rel>`, or a panic that says where the data was looked for.
pub fn shared_data(rel: &str) -> PathBuf {
    let p = root().join("..").join("shared").join("data").join(rel);
    assert!(
        p.exists(),
        "reference data missing: {} not found (tests read ../shared/data beside the checkout; see README)",
        p.display()
    );
    p
}
