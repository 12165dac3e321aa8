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

/// A studio in this process, serving a temporary directory's `study.sqlite` on a loopback
/// socket until dropped; requests go over a real socket, one connection each.
pub struct Server {
    address: std::net::SocketAddr,
    _stop: tokio::sync::oneshot::Sender<()>,
    task: tokio::task::JoinHandle<Result<(), amend_studio::StudioError>>,
}

impl Drop for Server {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl Server {
    /// Serves `dir`'s `study.sqlite` under the protocol `protocol` (TOML).
    pub async fn start(dir: &tempfile::TempDir, protocol: &str) -> Server {
        let app = amend_studio::App::new(amend_studio::StudioConfig {
            protocol: amend_studio::Protocol::from_toml_str(protocol, "test protocol").unwrap(),
            protocol_dir: None,
            explore_scene: None,
            db: dir.path().join("study.sqlite"),
        })
        .unwrap();
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let address = listener.local_addr().unwrap();
        let access = amend_studio::Access::for_address(address, None).unwrap();
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let task = tokio::spawn(amend_studio::serve_with(listener, app, access, async {
            let _ = stopped.await;
        }));
        Server {
            address,
            _stop: stop,
            task,
        }
    }

    /// One request on a fresh connection: the status and the JSON body.
    pub async fn call(
        &self,
        method: &str,
        path: &str,
        body: Option<serde_json::Value>,
    ) -> (u16, serde_json::Value) {
        use tokio::io::{AsyncReadExt, AsyncWriteExt};
        let mut stream = tokio::net::TcpStream::connect(self.address).await.unwrap();
        let body = body.map(|b| b.to_string()).unwrap_or_default();
        let head = format!(
            "{method} {path} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
            self.address,
            body.len()
        );
        stream.write_all(head.as_bytes()).await.unwrap();
        stream.write_all(body.as_bytes()).await.unwrap();
        let mut bytes = Vec::new();
        stream.read_to_end(&mut bytes).await.unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let (head, body) = text.split_once("\r\n\r\n").expect("an HTTP answer");
        assert!(
            !head.to_ascii_lowercase().contains("chunked"),
            "a JSON answer has its length: {head}"
        );
        let status = head.split(' ').nth(1).unwrap().parse().unwrap();
        let value = if body.trim().is_empty() {
            serde_json::Value::Null
        } else {
            serde_json::from_str(body).unwrap()
        };
        (status, value)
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

    /// A new study participant's session token.
    pub async fn enrol(&self, participant: &str) -> String {
        let view = self
            .ok(
                "POST",
                "/api/sessions",
                Some(serde_json::json!({"mode": "study", "participant": participant})),
            )
            .await;
        view["token"].as_str().unwrap().to_string()
    }
}
