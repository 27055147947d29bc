//! `tests/data/` holds copies of `../shared/data/` and `../shared/API.md` so that a clone of the
//! repository alone passes its tests. Where `../shared/` exists (CI lays it beside the clone),
//! every copy must equal its original byte for byte.

use std::path::Path;

#[test]
fn copies_in_tests_data_equal_the_shared_originals() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shared = root.join("../shared");
    if !shared.is_dir() {
        eprintln!("no ../shared beside this clone: nothing to compare the copies with");
        return;
    }
    let mut compared = 0;
    for entry in std::fs::read_dir(root.join("tests/data")).expect("tests/data") {
        let path = entry.expect("entry").path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let original = match name {
            "README.md" => continue,
            "API.md" => shared.join("API.md"),
            _ => shared.join("data").join(name),
        };
        if !original.exists() {
            continue; // data of the tests' own making
        }
        let copy = std::fs::read(&path).expect("copy");
        let source = std::fs::read(&original).expect("original");
        assert!(
            copy == source,
            "tests/data/{name} differs from {}",
            original.display()
        );
        compared += 1;
    }
    assert!(compared >= 9, "only {compared} copies compared");
}
