//! Virtualenvs of real Python packages from the package registry, built once per test run
//! under the target directory and kept there, for the interop tests against the Python stacks
//! users run (python-socketio, donkeycar).

use std::net::{TcpStream, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// Whether the package registry (`PIP_INDEX_URL`'s host, else pypi.org) answers on 443.
pub fn registry_reachable() -> Result<(), String> {
    let host = std::env::var("PIP_INDEX_URL")
        .ok()
        .and_then(|u| {
            u.split("://").nth(1).map(|h| h.split(['/', ':']).next().unwrap_or("").to_owned())
        })
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "pypi.org".to_owned());
    let addr = (host.as_str(), 443)
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve {host}: {e}"))?
        .next()
        .ok_or_else(|| format!("{host} has no address"))?;
    TcpStream::connect_timeout(&addr, Duration::from_secs(5))
        .map(drop)
        .map_err(|e| format!("cannot reach {host}: {e}"))
}

/// The python of a virtualenv named `name` holding exactly `packages`, made on first use; a
/// venv made for another package list is rebuilt. `None` when the registry cannot be reached,
/// after [`super::skip_or_fail`] said so (under `CI=true` that fails the test instead).
pub fn venv(name: &str, packages: &[&str]) -> Option<PathBuf> {
    let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let python = venv.join("bin/python");
    let marker = venv.join(".installed");
    let wanted = packages.join("\n");
    if std::fs::read_to_string(&marker).is_ok_and(|had| had == wanted) {
        return Some(python);
    }
    if let Err(reason) = registry_reachable() {
        super::skip_or_fail(&format!(
            "this interop test needs the package registry to build its venv ({reason})"
        ));
        return None;
    }
    let _ = std::fs::remove_dir_all(&venv);
    let made =
        Command::new("python3").args(["-m", "venv"]).arg(&venv).status().expect("python3 runs");
    assert!(made.success(), "python3 -m venv {} failed", venv.display());
    let out = Command::new(&python)
        .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"])
        .args(packages)
        .output()
        .unwrap();
    assert!(out.status.success(), "pip install failed: {}", String::from_utf8_lossy(&out.stderr));
    std::fs::write(&marker, wanted).unwrap();
    Some(python)
}

/// A script under `tests/python`.
pub fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python").join(name)
}
