//! The paper's defaults keep giving the same results, byte for byte: the
//! default `tune` (500 particles, 5 iterations, the full 30 s flight) must
//! write exactly the results.json committed in tests/golden/. A change that
//! moves any bit of it — kernel, training, swarm, reporting — fails here;
//! an intended change replaces the golden file in the same commit, with the
//! reason in its message.

mod common;
use common::{assert_ok, quadtune, read};

#[test]
fn default_tune_writes_the_golden_results_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = quadtune(&[
        "tune",
        "--device",
        "cpu",
        "--quiet",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_ok(&out);
    let got = read(&dir.path().join("results.json"));
    let want = read(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/golden/default_results.json"
    )));
    if got != want {
        let (g, w) = (
            String::from_utf8_lossy(&got),
            String::from_utf8_lossy(&want),
        );
        let line = g
            .lines()
            .zip(w.lines())
            .position(|(a, b)| a != b)
            .map(|i| i + 1)
            .unwrap_or(g.lines().count().min(w.lines().count()) + 1);
        panic!("results.json differs from tests/golden/default_results.json from line {line}");
    }
}
