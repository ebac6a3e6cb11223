//! A private `nats-server` for the distributed tests, and `pgpe worker`s on it.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The server's token.
pub const TOKEN: &str = "s3cret-token";

/// Kills a child process when dropped (a failed assertion leaves nothing running).
pub struct Killed(pub Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A private JetStream server: token auth, 127.0.0.1, a free port, its own store.
pub struct Server {
    process: Option<Killed>,
    pub port: u16,
    store: PathBuf,
}

impl Server {
    /// Starts one, or `None` when `nats-server` is not installed (and not required).
    pub fn start(dir: &Path) -> Option<Server> {
        let found = Command::new("nats-server")
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success());
        if !found {
            assert!(
                std::env::var_os("PGPE_REQUIRE_NATS").is_none(),
                "nats-server is not installed (apt-get install nats-server)"
            );
            eprintln!("skipped: nats-server is not installed (apt-get install nats-server)");
            return None;
        }
        let port = free_port();
        let mut server = Server {
            process: None,
            port,
            store: dir.join("nats-store"),
        };
        server.restart();
        Some(server)
    }

    /// Starts the server (again, on the same port and store) and waits until it listens.
    pub fn restart(&mut self) {
        let child = Command::new("nats-server")
            .args(["-js", "-a", "127.0.0.1", "-p", &self.port.to_string()])
            .args(["--auth", TOKEN, "-sd"])
            .arg(&self.store)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        self.process = Some(Killed(child));
        let start = Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", self.port)).is_err() {
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "nats-server did not start"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Stops the server (SIGKILL; JetStream's files stay).
    pub fn stop(&mut self) {
        self.process = None;
    }

    pub fn url(&self) -> String {
        format!("nats://{TOKEN}@127.0.0.1:{}", self.port)
    }
}

/// A port nothing listens on right now.
pub fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.local_addr().unwrap().port()
}

/// `pgpe worker` in the background, its log in `dir/NAME.log`.
pub fn worker(server: &Server, dir: &Path, name: &str) -> Killed {
    let log = std::fs::File::create(dir.join(format!("{name}.log"))).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_pgpe"))
        .args([
            "worker",
            "--nats",
            &server.url(),
            "--threads",
            "1",
            "--name",
            name,
        ])
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap();
    Killed(child)
}
