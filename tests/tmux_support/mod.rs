//! A tmux session running pitwall as a user would: keys sent as typed, the pane captured and
//! read, waits that poll the pane with a deadline.

#![allow(dead_code, reason = "each test binary uses its own subset")]

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

pub struct Tmux {
    name: String,
}

impl Tmux {
    pub fn start(dir: &Path, command: &str, tag: &str) -> Self {
        let name = format!("pitwall-e2e-{tag}-{}", std::process::id());
        let status = Command::new("tmux")
            .args(["new-session", "-d", "-s", &name, "-x", "80", "-y", "24", "-c"])
            .arg(dir)
            .arg(command)
            .env_remove("TMUX")
            .status()
            .expect("tmux must be installed (bash scripts/test.sh installs it)");
        assert!(status.success(), "tmux new-session failed");
        Self { name }
    }

    pub fn keys(&self, keys: &[&str]) {
        let status =
            Command::new("tmux").args(["send-keys", "-t", &self.name]).args(keys).status().unwrap();
        assert!(status.success());
    }

    pub fn pane(&self) -> String {
        let out =
            Command::new("tmux").args(["capture-pane", "-p", "-t", &self.name]).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    pub fn display(&self, format: &str) -> String {
        let out = Command::new("tmux")
            .args(["display-message", "-p", "-t", &self.name, format])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).trim().to_owned()
    }

    /// Polls the pane until `ready` holds; panics with the pane after `limit`.
    pub fn wait_for(&self, what: &str, limit: Duration, ready: impl Fn(&str) -> bool) -> String {
        let deadline = Instant::now() + limit;
        loop {
            let pane = self.pane();
            if ready(&pane) {
                return pane;
            }
            assert!(
                Instant::now() < deadline,
                "timed out waiting for {what}; the pane shows:\n{pane}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Holds a key the way a terminal does: a press, then auto-repeats every 30 ms.
    pub fn hold(&self, key: &str, presses: u32) {
        for _ in 0..presses {
            self.keys(&[key]);
            std::thread::sleep(Duration::from_millis(30));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux").args(["kill-session", "-t", &self.name]).status();
    }
}
