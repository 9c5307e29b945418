//! Helpers of the end-to-end tests: run the real `tandem` binary.
#![allow(dead_code, clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn tandem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tandem"));
    c.current_dir(repo());
    c
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

pub fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("e2e")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn ok(out: &Output) -> String {
    let so = String::from_utf8_lossy(&out.stdout).to_string();
    let se = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        out.status.success(),
        "tandem failed ({:?})\nstdout:\n{so}\nstderr:\n{se}",
        out.status
    );
    so
}

/// True if an external checker is available. In CI (`CI=true`, where `.ci/run` installs the
/// checkers) a missing one is a failure, never a silent pass; elsewhere the test says SKIPPED.
pub fn have(what: &str, probe: &mut Command) -> bool {
    let found = probe.output().is_ok_and(|o| o.status.success());
    if !found {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("{what} is not installed but CI=true: .ci/run must install it");
        }
        println!("SKIPPED: {what} is not installed (pip install -r .ci/requirements.txt)");
    }
    found
}

pub fn sim_run(rec: &Path, extra: &[&str]) -> String {
    let mut c = tandem();
    c.args(["run", "--quiet", "--record"]).arg(rec).args(extra);
    ok(&c.output().unwrap())
}

/// Spawns `cmd` (standard output and error piped) and reads its standard error until a word
/// `SCHEME://ADDR` names where it listens (`udp://`, `http://`); returns the child and `ADDR`
/// (without a trailing `/`). The rest of standard error is drained on a thread, so that the
/// child never blocks on a full pipe.
pub fn spawn_listening(cmd: &mut Command, scheme: &str) -> (std::process::Child, String) {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    let mut addr = None;
    while addr.is_none() && err.read_line(&mut line).unwrap() > 0 {
        addr = line
            .split_whitespace()
            .find_map(|w| w.strip_prefix(scheme))
            .map(|a| a.trim_end_matches('/').to_string());
        line.clear();
    }
    std::thread::spawn(move || for _ in err.lines() {});
    let addr = addr.unwrap_or_else(|| panic!("the child never said where it listens ({scheme})"));
    (child, addr)
}

/// The `session_end` metadata of a recording (read to its end).
pub fn session_end(rec: &Path) -> std::collections::BTreeMap<String, String> {
    let mut r = tandem_recording::SessionReader::open(rec).unwrap();
    while r.next_tick().unwrap().is_some() {}
    r.raw()
        .metadata()
        .iter()
        .find(|m| m.name == "session_end")
        .expect("session_end metadata")
        .metadata
        .clone()
}

/// A UDP device (protocol version 2 when it says hello) at `addr`.
pub struct Dev {
    pub sock: std::net::UdpSocket,
    pub addr: String,
    pub seq: u32,
}

impl Dev {
    pub fn new(addr: &str) -> Dev {
        let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(std::time::Duration::from_secs(5)))
            .unwrap();
        Dev {
            sock,
            addr: addr.to_string(),
            seq: 0,
        }
    }

    pub fn recv(&self) -> Vec<u8> {
        let mut buf = vec![0u8; 65536];
        let (n, _) = self.sock.recv_from(&mut buf).unwrap();
        buf.truncate(n);
        buf
    }

    /// Says hello every 50 ms until the trial message comes (20 s at most, as a VR app
    /// would while the experimenter prepares the trial); anything else that arrives (the
    /// repeats of the trial before's end message) is skipped.
    pub fn hello(&self) -> tandem_device::TrialStart {
        use tandem_device::{TRIAL_MAGIC, decode_control, encode_hello};
        let wait = std::time::Duration::from_millis(50);
        self.sock.set_read_timeout(Some(wait)).unwrap();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        let mut buf = vec![0u8; 65536];
        let trial = loop {
            assert!(std::time::Instant::now() < deadline, "no trial message");
            let _ = self.sock.send_to(&encode_hello(2), &self.addr);
            let Ok((n, _)) = self.sock.recv_from(&mut buf) else {
                continue;
            };
            if let Ok(body) = decode_control(&buf[..n], TRIAL_MAGIC) {
                break serde_json::from_slice(body).unwrap();
            }
        };
        self.sock
            .set_read_timeout(Some(std::time::Duration::from_secs(5)))
            .unwrap();
        trial
    }

    /// Sends one pose at `position` with `buttons`; the guidance answering it, or the end
    /// message if the session ended instead.
    pub fn pose(
        &mut self,
        position: [f64; 3],
        pressed: u32,
    ) -> Result<tandem_device::GuidancePacket, tandem_device::TrialEnd> {
        self.seq += 1;
        let p = tandem_device::PosePacket {
            seq: self.seq,
            // A clock far from zero: session time starts at the first pose anyway.
            timestamp_ns: 40_000_000_000 + u64::from(self.seq) * 1_000_000,
            position,
            orientation: [0.0, 0.0, 0.0, 1.0],
            buttons: pressed,
        };
        self.sock.send_to(&p.encode(), &self.addr).unwrap();
        self.answer()
    }

    /// The guidance answering the last pose, or the end message; repeated trial messages
    /// (answers to extra hellos) are skipped.
    pub fn answer(&self) -> Result<tandem_device::GuidancePacket, tandem_device::TrialEnd> {
        loop {
            let msg = self.recv();
            if msg.starts_with(&tandem_device::TRIAL_MAGIC) {
                continue;
            }
            return match tandem_device::GuidancePacket::decode(&msg) {
                Ok(g) => Ok(g),
                Err(_) => Err(self.end_of(&msg)),
            };
        }
    }

    pub fn end_of(&self, msg: &[u8]) -> tandem_device::TrialEnd {
        let body = tandem_device::decode_control(msg, tandem_device::END_MAGIC).unwrap();
        serde_json::from_slice(body).unwrap()
    }
}
