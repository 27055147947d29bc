//! The Python of the tests that check aerorom's files against other tools: pyNastran writes
//! OP4 files, scipy and numpy read .mat and .npz files back (tests/python-requirements.txt).
//!
//! `AEROROM_TEST_PYTHON` names it (`.ci/run` sets it, and a missing package there fails the
//! tests); without it the tests create a virtual environment at target/test-venv once, under
//! a file lock because test binaries and their threads run at the same time, so that a plain
//! `cargo test` in a fresh clone passes (PyPI must be reachable the first time).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

use fs4::FileExt;

/// The interpreter, with numpy, scipy and pyNastran importable.
pub fn python() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(find_or_create).clone()
}

/// Runs `script` with `args`; its standard output, or a panic with its standard error.
pub fn run_python(script: &str, args: &[&str]) -> String {
    let output = Command::new(python())
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("the test Python runs");
    assert!(
        output.status.success(),
        "the Python script failed:\n{}\n{}",
        script,
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

const CHECK: &str = "import numpy, scipy.io, pyNastran.op4.op4";

fn find_or_create() -> PathBuf {
    if let Some(path) = std::env::var_os("AEROROM_TEST_PYTHON") {
        let path = PathBuf::from(path);
        assert!(
            imports(&path),
            "AEROROM_TEST_PYTHON={} cannot `{CHECK}`: install tests/python-requirements.txt",
            path.display()
        );
        return path;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target = root.join("target");
    std::fs::create_dir_all(&target).expect("target directory");
    let lock = File::create(target.join("test-venv.lock")).expect("lock file");
    // through the trait: std's own File::lock is newer than the crate's rust-version
    FileExt::lock(&lock).expect("lock the test venv");
    let venv = target.join("test-venv");
    let requirements = std::fs::read_to_string(root.join("tests/python-requirements.txt"))
        .expect("tests/python-requirements.txt");
    let stamp = venv.join("requirements.installed");
    let python = venv.join("bin/python");
    let current = std::fs::read_to_string(&stamp).is_ok_and(|s| s == requirements);
    if !current || !imports(&python) {
        create(&venv, root);
        std::fs::write(&stamp, &requirements).expect("venv stamp");
    }
    assert!(imports(&python), "target/test-venv cannot `{CHECK}`");
    python
}

fn imports(python: &Path) -> bool {
    Command::new(python)
        .args(["-c", CHECK])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// A fresh venv with the requirements (python3 -m venv, then pip install -r).
fn create(venv: &Path, root: &Path) {
    let _ = std::fs::remove_dir_all(venv);
    let status = Command::new("python3")
        .args(["-m", "venv"])
        .arg(venv)
        .status()
        .expect("python3 runs (the tests need Python 3 with venv)");
    assert!(
        status.success(),
        "python3 -m venv {} failed",
        venv.display()
    );
    let status = Command::new(venv.join("bin/python"))
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "-r",
        ])
        .arg(root.join("tests/python-requirements.txt"))
        .status()
        .expect("pip runs");
    assert!(
        status.success(),
        "pip install -r tests/python-requirements.txt failed"
    );
}
