//! A minimal HTTP/1.1 client over a real socket, for the tests that talk to a running
//! `amend studio`: one request per connection, JSON in and out.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serde_json::Value;

/// One HTTP/1.1 request on a fresh connection: the status and the JSON body (Null if none).
pub fn request(
    port: u16,
    method: &str,
    path: &str,
    body: Option<&Value>,
) -> std::io::Result<(u16, Value)> {
    let body = body.map(Value::to_string).unwrap_or_default();
    let (status, text) = request_raw(port, method, path, &body)?;
    Ok((status, serde_json::from_str(&text).unwrap_or(Value::Null)))
}

/// One HTTP/1.1 request with `body` as given (any text): the status and the body's text.
pub fn request_raw(
    port: u16,
    method: &str,
    path: &str,
    body: &str,
) -> std::io::Result<(u16, String)> {
    let mut stream = TcpStream::connect(("127.0.0.1", port))?;
    stream.set_read_timeout(Some(Duration::from_secs(30)))?;
    write!(
        stream,
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(body.as_bytes())?;
    let mut bytes = Vec::new();
    stream.read_to_end(&mut bytes)?;
    let text = String::from_utf8_lossy(&bytes);
    let status: u16 = text
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| std::io::Error::other(format!("no status line in {text:?}")))?;
    let body = text
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    Ok((status, body))
}

/// Creates a session (`{"mode": "explore"}`, or a study participant's) and returns its token.
pub fn create_session(port: u16, body: &Value) -> String {
    let (status, created) =
        request(port, "POST", "/api/sessions", Some(body)).expect("the studio answers");
    assert_eq!(
        status, 201,
        "creating a session answered {status}: {}",
        created["error"]
    );
    created["token"].as_str().expect("a token").to_string()
}

/// `amend studio` on an ephemeral loopback port, killed when dropped.
pub struct RunningStudio {
    /// The server process.
    pub child: Child,
    /// Its port.
    pub port: u16,
}

impl RunningStudio {
    /// Starts the studio on `db`, and waits until it listens.
    pub fn start(db: &Path) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_amend"))
            .args(["studio", "--port", "0", "--db"])
            .arg(db)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("amend studio starts");
        let mut out = BufReader::new(child.stdout.take().expect("piped"));
        let mut first = String::new();
        out.read_line(&mut first)
            .expect("the studio prints its address");
        // Keep reading: a closed pipe would fail the server's next line.
        std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));
        let port = first
            .trim()
            .trim_end_matches('/')
            .rsplit(':')
            .next()
            .and_then(|p| p.parse().ok())
            .unwrap_or_else(|| panic!("no address in {first:?}"));
        Self { child, port }
    }

    /// SIGKILL, and wait for the process to end.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for RunningStudio {
    fn drop(&mut self) {
        self.kill();
    }
}
