//! What the studio's HTTP tests share.

// Every test file includes this module and uses a part of it.
#![allow(dead_code)]

/// Every row of every table of `conn` but those in `except`, as text, tables in name order:
/// what a refused request must leave as it was, and what a migration must keep.
pub fn table_rows(conn: &rusqlite::Connection, except: &[&str]) -> Vec<String> {
    let tables: Vec<String> = conn
        .prepare("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .map(Result::unwrap)
        .filter(|name: &String| !except.contains(&name.as_str()))
        .collect();
    let mut out = Vec::new();
    for table in tables {
        let mut statement = conn.prepare(&format!("SELECT * FROM \"{table}\"")).unwrap();
        let columns = statement.column_count();
        let mut rows = statement.query([]).unwrap();
        while let Some(row) = rows.next().unwrap() {
            let cells: Vec<String> = (0..columns)
                .map(|c| format!("{:?}", row.get::<_, rusqlite::types::Value>(c).unwrap()))
                .collect();
            out.push(format!("{table}|{}", cells.join("|")));
        }
    }
    out
}

/// What the migration to version 5 added (the practice round's block columns, the presented
/// frame's timing columns), removed again: for the tests that take a database back to an
/// older version.
pub const UNDO_VERSION_5: &str = "
    ALTER TABLE blocks DROP COLUMN practice;
    ALTER TABLE blocks DROP COLUMN scene;
    ALTER TABLE blocks DROP COLUMN scene_toml;
    ALTER TABLE timings DROP COLUMN preview_id;
    ALTER TABLE timings DROP COLUMN presented_ms;";

/// `rows` (from [`table_rows`] of a database older than version 5) as the migration to
/// version 5 leaves them: every block not the practice round and on the session's scene,
/// every timing without a preview or a presented frame.
pub fn with_version_5_columns(rows: Vec<String>) -> Vec<String> {
    rows.into_iter()
        .map(|r| {
            if r.starts_with("blocks|") {
                format!("{r}|Integer(0)|Null|Null")
            } else if r.starts_with("timings|") {
                format!("{r}|Null|Null")
            } else {
                r
            }
        })
        .collect()
}

/// A studio in this process, serving on a real socket until dropped; requests go over the
/// socket, one connection each.
pub struct Server {
    pub address: std::net::SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    task: Option<tokio::task::JoinHandle<Result<(), amend_studio::StudioError>>>,
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(task) = self.task.take() {
            task.abort();
        }
    }
}

/// Serves `app` on `listener` under `access`.
pub fn serve(
    listener: tokio::net::TcpListener,
    app: amend_studio::App,
    access: amend_studio::Access,
) -> Server {
    let address = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(amend_studio::serve_with(listener, app, access, async {
        let _ = stopped.await;
    }));
    Server {
        address,
        stop: Some(stop),
        task: Some(task),
    }
}

/// One HTTP/1.1 request on a fresh connection to `to` (the `Host` the server's address), with
/// the access code as a bearer token if given: the status and the JSON body (Null if none).
pub async fn send(
    to: std::net::SocketAddr,
    method: &str,
    path: &str,
    body: Option<serde_json::Value>,
    bearer: Option<&str>,
) -> (u16, serde_json::Value) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut stream = tokio::net::TcpStream::connect(to).await.unwrap();
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    let mut head = format!("{method} {path} HTTP/1.1\r\nHost: {to}\r\nConnection: close\r\n");
    if let Some(token) = bearer {
        head.push_str(&format!("Authorization: Bearer {token}\r\n"));
    }
    if method == "POST" {
        head.push_str(&format!(
            "Content-Type: application/json\r\nContent-Length: {}\r\n",
            body.len()
        ));
    }
    head.push_str("\r\n");
    stream.write_all(head.as_bytes()).await.unwrap();
    let _ = stream.write_all(body.as_bytes()).await;
    let mut bytes = Vec::new();
    let _ = stream.read_to_end(&mut bytes).await;
    let text = String::from_utf8_lossy(&bytes);
    let (head, body) = text.split_once("\r\n\r\n").expect("an HTTP answer");
    let status = head
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .expect("a status");
    let body = if head
        .to_ascii_lowercase()
        .contains("transfer-encoding: chunked")
    {
        dechunk(body)
    } else {
        body.to_string()
    };
    let value = if body.trim().is_empty() {
        serde_json::Value::Null
    } else {
        serde_json::from_str(&body).unwrap_or_else(|_| panic!("not JSON from {path}: {body}"))
    };
    (status, value)
}

/// A body sent with `Transfer-Encoding: chunked`, its chunks joined.
pub fn dechunk(body: &str) -> String {
    let mut rest = body;
    let mut out = String::new();
    while let Some((size, after)) = rest.split_once("\r\n") {
        let size = usize::from_str_radix(size.trim(), 16).unwrap_or(0);
        if size == 0 {
            break;
        }
        out.push_str(&after[..size]);
        rest = &after[size + 2..];
    }
    out
}

/// The app for `dir`'s `study.sqlite` under the protocol `protocol` (TOML).
pub fn app(
    dir: &tempfile::TempDir,
    protocol: &str,
) -> Result<amend_studio::App, amend_studio::StudioError> {
    amend_studio::App::new(amend_studio::StudioConfig {
        protocol: amend_studio::Protocol::from_toml_str(protocol, "test protocol").unwrap(),
        protocol_dir: None,
        explore_scene: None,
        db: dir.path().join("study.sqlite"),
    })
}

/// A new session's token.
pub fn token_of(view: &serde_json::Value) -> String {
    view["token"].as_str().unwrap().to_string()
}

impl Server {
    /// A loopback studio on `dir`'s `study.sqlite` under `protocol`, as `amend studio` serves
    /// it by default.
    pub async fn start(dir: &tempfile::TempDir, protocol: &str) -> Server {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let address = listener.local_addr().unwrap();
        let access = amend_studio::Access::for_address(address, None).unwrap();
        serve(listener, app(dir, protocol).unwrap(), access)
    }

    /// One request: the status and the JSON body.
    pub async fn call(
        &self,
        method: &str,
        path: &str,
        body: Option<serde_json::Value>,
    ) -> (u16, serde_json::Value) {
        send(self.address, method, path, body, None).await
    }

    /// A request that must succeed: its JSON answer.
    pub async fn ok(
        &self,
        method: &str,
        path: &str,
        body: Option<serde_json::Value>,
    ) -> serde_json::Value {
        let (status, value) = self.call(method, path, body).await;
        assert!(
            (200..300).contains(&status),
            "{method} {path}: {status} {value}"
        );
        value
    }

    /// A request that must be refused with `status`, its message containing `needle`.
    pub async fn refused(
        &self,
        method: &str,
        path: &str,
        body: Option<serde_json::Value>,
        status: u16,
        needle: &str,
    ) -> String {
        let (got, value) = self.call(method, path, body).await;
        let message = value["error"].as_str().unwrap_or_default().to_string();
        assert_eq!(got, status, "{method} {path}: {value}");
        assert!(message.contains(needle), "{message:?} lacks {needle:?}");
        message
    }

    /// A new study participant's session (201): its view.
    pub async fn enrol(&self, participant: &str) -> serde_json::Value {
        let (status, view) = self
            .call(
                "POST",
                "/api/sessions",
                Some(serde_json::json!({"mode": "study", "participant": participant})),
            )
            .await;
        assert_eq!(status, 201, "{participant}: {view}");
        view
    }
}
